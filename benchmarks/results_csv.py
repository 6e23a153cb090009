"""Append rows (dicts with the same keys) to a benchmark's results CSV, writing the
header when the file is new: the benchmarks' shared way of keeping their figures."""

import csv
import os


def append_rows(path, rows):
    """Append `rows` (a non-empty list of dicts) to the CSV file `path`."""
    new = not os.path.exists(path)
    with open(path, "a", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        if new:
            w.writeheader()
        w.writerows(rows)
