"""Hilbert keys of 10^6 random lattice points, whole arrays against blocks of
core/ordering.KEY_BLOCK points (best of 3, seconds), and the keys equal.  Run it under
the malloc settings to compare, e.g. (the command line's, core/allocator.compact_heap):

    .venv/bin/python benchmarks/hilbert_keys.py
    MALLOC_MMAP_THRESHOLD_=1048576 MALLOC_TRIM_THRESHOLD_=33554432 .venv/bin/python benchmarks/hilbert_keys.py
"""

import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
from rpim_par.core import ordering  # noqa: E402


def best(q, block, repeat=3):
    ordering.KEY_BLOCK, keep = block, ordering.KEY_BLOCK
    try:
        times = []
        for _ in range(repeat):
            t = time.perf_counter()
            keys = ordering.lattice_hilbert_keys(q)
            times.append(time.perf_counter() - t)
        return min(times), keys
    finally:
        ordering.KEY_BLOCK = keep


def main(n=10**6):
    rng = np.random.default_rng(0)
    for dim in (2, 3):
        q = rng.integers(0, 1 << ordering.bits_per_axis(dim), size=(n, dim))
        whole, k_whole = best(q, n)
        blocks, k_blocks = best(q, ordering.KEY_BLOCK)
        print(f"{dim}D, {n:,} points: whole {whole:.3f} s, blocks of {ordering.KEY_BLOCK:,} {blocks:.3f} s, "
              f"keys equal: {np.array_equal(k_whole, k_blocks)}")


if __name__ == "__main__":
    main()
