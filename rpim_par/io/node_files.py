"""Node files: CSV (two or three numeric columns, an optional header line, blank
lines and # comments ignored) or an HDF5 dataset, read as float64 coordinates
(N, dim); either also by a range of rows (each rank its share: a CSV file is read
through, line by line, keeping only those rows)."""

import numpy as np


def _numeric(text, dim):
    try:
        [float(v) for v in text.replace(";", ",").split(",")[:dim]]
        return True
    except ValueError:
        return False


def _data_lines(path, dim):
    """(line number from 1, text) of each data line of a CSV file: neither blank nor
    a comment, and not the header (a first line that is not numbers)."""
    with open(path) as f:
        for number, line in enumerate(f, start=1):
            text = line.split("#", 1)[0].strip()
            if text and not (number == 1 and not _numeric(text, dim)):
                yield number, text


def csv_rows(path, dim=2):
    """The number of data rows (nodes) of a CSV file."""
    return sum(1 for _ in _data_lines(path, dim))


def read_csv(path, dim=2, rows=None):
    """Nodes (N, dim) from a CSV file with at least `dim` numeric columns; rows
    (lo, hi): only its data rows lo..hi-1."""
    lo, hi = (0, np.inf) if rows is None else rows
    numbers, lines = [], []
    for row, (number, text) in enumerate(_data_lines(path, dim)):
        if row >= hi:
            break
        if row >= lo:
            numbers.append(number)
            lines.append(text)
    if not lines:
        return np.empty((0, dim))
    try:
        data = np.loadtxt(lines, delimiter=",", ndmin=2)
    except ValueError:  # name the file's line
        for number, text in zip(numbers, lines):
            if not _numeric(text, dim) or len(text.split(",")) < dim:
                raise ValueError(f"line {number}: {text!r} is not {dim} numbers") from None
        raise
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
