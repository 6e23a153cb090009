"""Pure numpy/scipy kernels: no MPI, no PETSc."""
