"""STREAM-like memory bandwidth of R concurrent ranks (run by postprocess/scaling.py).

    .venv/bin/mpiexec -n 2 .venv/bin/python postprocess/stream.py [--doubles N] [--repeat 10]

Each rank owns three arrays a, b, c of N doubles (default 2**25 = 256 MiB each) and
times two kernels; before every repetition all ranks meet at a barrier, so they run
at the same time, and the repetition's time is that of the slowest rank. The best of
the repetitions counts. Bytes are those numpy moves, summed over ranks:

  copy   np.copyto(a, b)                       read b, write a:                16 N
  triad  np.multiply(c, s, out=a)              read c, write a
         np.add(a, b, out=a)                   read a, read b, write a:        40 N

(numpy has no fused triad; STREAM's own triad counts 24 N.) Write-allocate traffic
(the cache reading a line before overwriting it) is not counted, as in STREAM, so the
figures are lower bounds of the DRAM traffic. Rank 0 prints one JSON object.
"""

import argparse
import glob
import json
import time

import numpy as np
from mpi4py import MPI


def last_level_cache_bytes():
    """Size of the largest CPU cache reported by Linux (bytes), or None."""
    sizes = []
    for path in glob.glob("/sys/devices/system/cpu/cpu0/cache/index*/size"):
        text = open(path).read().strip()
        scale = {"K": 2**10, "M": 2**20, "G": 2**30}.get(text[-1], 1)
        sizes.append(int(text.rstrip("KMG")) * scale)
    return max(sizes) if sizes else None


def best_time(comm, kernel, repeat):
    """Best over `repeat` of the slowest rank's time of kernel(), ranks started together."""
    best = float("inf")
    for _ in range(repeat):
        comm.Barrier()
        t0 = time.perf_counter()
        kernel()
        t = comm.allreduce(time.perf_counter() - t0, op=MPI.MAX)
        best = min(best, t)
    return best


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--doubles", type=int, default=2**25, help="array length (default 2**25)")
    ap.add_argument("--repeat", type=int, default=10)
    args = ap.parse_args()
    comm = MPI.COMM_WORLD
    n, s = args.doubles, 3.0
    a, b, c = np.full(n, 0.0), np.full(n, 1.0), np.full(n, 2.0)  # touch every page now

    def triad():
        np.multiply(c, s, out=a)
        np.add(a, b, out=a)

    t_copy = best_time(comm, lambda: np.copyto(a, b), args.repeat)
    t_triad = best_time(comm, triad, args.repeat)
    ranks = comm.size
    if comm.rank == 0:
        llc = last_level_cache_bytes()
        print(json.dumps({
            "ranks": ranks, "doubles_per_array": n, "bytes_per_array": 8 * n, "repeat": args.repeat,
            "last_level_cache_bytes": llc,
            "arrays_at_least_4x_cache": None if llc is None else 8 * n >= 4 * llc,
            "copy_bytes": 16 * n * ranks, "copy_seconds": t_copy, "copy_gbps": 16 * n * ranks / t_copy / 1e9,
            "triad_bytes": 40 * n * ranks, "triad_seconds": t_triad,
            "triad_gbps": 40 * n * ranks / t_triad / 1e9,
        }))


if __name__ == "__main__":
    main()
