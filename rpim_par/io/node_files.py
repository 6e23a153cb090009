"""Node files: CSV (two or three numeric columns, an optional header line) or an HDF5
dataset, read as float64 coordinates (N, dim); an HDF5 dataset also by a range of
rows (each rank its share)."""

import numpy as np


def read_csv(path, dim=2):
    """Nodes (N, dim) from a CSV file with at least `dim` numeric columns."""
    with open(path) as f:
        first = f.readline()
    try:
        [float(v) for v in first.replace(";", ",").split(",")[:dim]]
        skip = 0
    except ValueError:
        skip = 1
    data = np.loadtxt(path, delimiter=",", skiprows=skip, ndmin=2)
    return data[:, :dim].astype(float)


def read_hdf5(path, dataset, dim=2, rows=None):
    """Nodes (N, dim) from an HDF5 dataset of shape (N, >= dim); rows (lo, hi): only
    its rows lo..hi-1, read as such (a rank's share)."""
    import h5py

    with h5py.File(path, "r") as f:
        data = f[dataset]
        if data.ndim != 2:
            raise ValueError(f"dataset {dataset!r} has shape {data.shape}, not (N, {dim})")
        part = data[...] if rows is None else data[rows[0]:rows[1]]
        return np.asarray(part, dtype=float)[:, :dim]


def hdf5_rows(path, dataset):
    """The number of rows (nodes) of an HDF5 dataset."""
    import h5py

    with h5py.File(path, "r") as f:
        return int(f[dataset].shape[0])


def read_nodes(path, dataset="nodes", dim=2):
    """Nodes (N, dim) from a .csv file or, for any other suffix, an HDF5 file."""
    if path.endswith(".csv"):
        return read_csv(path, dim)
    return read_hdf5(path, dataset, dim)
