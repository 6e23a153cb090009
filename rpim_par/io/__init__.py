"""Input and output: case files, VTK, HDF5, console reporting."""
