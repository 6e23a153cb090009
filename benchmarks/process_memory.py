"""Where a rank's resident memory is, at the end of every stage of a run: resident
(VmRSS), anonymous (heap and arrays: RssAnon) and file-backed (library code and
data: RssFile) pages, malloc's view of its heap (in use, free, in mmapped blocks:
mallinfo2, glibc), and whether numba (its compiler) is loaded.  For issue #14: what
a process holds whatever the problem, e.g. numba's share (the same case with
RPIM_PAR_KERNEL=numba and =numpy), and what stays in the heap after a stage.

    RPIM_PAR_KERNEL=numba .venv/bin/mpiexec -n 8 .venv/bin/python benchmarks/process_memory.py \\
        cases/scaling/indentation_0012k.toml --quiet --output /tmp/out [--ranks-shown 3]

All arguments but --ranks-shown go to `python -m rpim_par`; rank 0 prints the first
--ranks-shown ranks' tables (MB) at the end.  Linux with glibc only.
"""

import atexit
import ctypes
import runpy
import sys

from mpi4py import MPI

from rpim_par.parallel import comm


class _MallInfo2(ctypes.Structure):
    _fields_ = [(name, ctypes.c_size_t) for name in
                ("arena", "ordblks", "smblks", "hblks", "hblkhd", "usmblks", "fsmblks", "uordblks", "fordblks",
                 "keepcost")]


_LIBC = ctypes.CDLL("libc.so.6")
_LIBC.mallinfo2.restype = _MallInfo2
ROWS = []  # (stage, {column: MB or bool}) of this rank


def snapshot():
    """{column: value} of this process now (MB; numba: loaded or not)."""
    row = {}
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith(("VmRSS:", "RssAnon:", "RssFile:")):
                key, value = line.split(":")
                row[key] = int(value.split()[0]) // 1024
    info = _LIBC.mallinfo2()
    row.update(heap_used=info.uordblks >> 20, heap_free=info.fordblks >> 20, mmapped=info.hblkhd >> 20,
               numba="numba" in sys.modules)
    return row


def _noting(exit_stage):
    def __exit__(self, *exc):
        ROWS.append((self.name, snapshot()))
        return exit_stage(self, *exc)
    return __exit__


def _print_tables(shown):
    gathered = MPI.COMM_WORLD.gather(ROWS, root=0)
    if MPI.COMM_WORLD.rank != 0:
        return
    for rank, rows in enumerate(gathered[:shown]):
        if not rows:
            continue
        columns = list(rows[0][1])
        print(f"rank {rank}  {'stage':<20s}" + "".join(f"{c:>10s}" for c in columns))
        for stage, row in rows:
            print(f"{'':8s}{stage:<20s}" + "".join(f"{str(row[c]):>10s}" for c in columns))


def main():
    args = sys.argv[1:]
    shown = 3
    if "--ranks-shown" in args:
        i = args.index("--ranks-shown")
        shown = int(args[i + 1])
        del args[i:i + 2]
    comm.Stage.__exit__ = _noting(comm.Stage.__exit__)
    atexit.register(_print_tables, shown)  # before MPI's own exit handler (registered earlier)
    sys.argv = ["rpim_par"] + args
    runpy.run_module("rpim_par", run_name="__main__")


if __name__ == "__main__":
    main()
