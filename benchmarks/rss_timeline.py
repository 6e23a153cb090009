"""Rank 0's resident memory against PETSc's events: where in a run (GAMG's set-up, the
solve, ...) the memory grows (README "Memory per rank").

    .venv/bin/mpiexec -n 8 .venv/bin/python benchmarks/rss_timeline.py CASE.toml [--min-seconds 0.05] [rpim_par options]

Rank 0 starts a sampler process that reads its resident size every 2 ms, and the run
writes PETSc's event trace (-log_trace). A marker event, begun and ended at a known
time, aligns the two clocks. Printed: for every event of rank 0 inside PCSetUp (and
KSPSolve) longer than --min-seconds, nested as they ran, its resident size before,
its largest and after; then the run's peak and the events open at that moment.
"""

import argparse
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time

import mpi4py.MPI as MPI

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)
from rpim_par import __main__ as cli  # noqa: E402
from rpim_par.parallel import petsc as petsc_layer  # noqa: E402

SAMPLER = """
import sys, time
pid, out = int(sys.argv[1]), open(sys.argv[2], "w")
while True:
    try:
        with open(f"/proc/{pid}/statm") as f:
            rss = int(f.read().split()[1]) * 4096 / 2**20
    except OSError:
        break
    out.write(f"{time.time()} {rss}\\n")
    time.sleep(0.002)
"""
MARKER = "RPIM timeline marker"
LINE = re.compile(r"(\s*)\[0\] ([0-9.e+-]+) Event (begin|end):\s+(.+?)\s*$")


def marked_init(init, stamp):
    """petsc_layer.init that, the first time, ends a marker event at time `stamp[0]`."""
    def init_and_mark(args=None):
        PETSc = init(args)
        if not stamp:
            event = PETSc.Log.Event(MARKER)
            event.begin()
            stamp.append(time.time())
            event.end()
        return PETSc
    return init_and_mark


def events_of(trace):
    """[(depth, trace time, "begin" | "end", name)] of rank 0's trace file."""
    out = []
    with open(trace) as f:
        for line in f:
            m = LINE.match(line)
            if m:
                out.append((len(m.group(1)), float(m.group(2)), m.group(3), m.group(4)))
    return out


def report(samples, events, stamp, min_seconds):
    import numpy as np

    s = np.loadtxt(samples, ndmin=2)
    marker = next(t for _, t, kind, name in events if name == MARKER and kind == "end")
    t, rss = s[:, 0] - stamp + marker, s[:, 1]  # on the trace's clock

    def at(x):  # the last sample at or before x
        i = np.searchsorted(t, x, side="right") - 1
        return rss[max(i, 0)]

    windows = [(a, b) for a, b in _spans(events) if b[3] in ("PCSetUp", "KSPSolve") and a[0] == 0]
    for (d0, t0, _, name0), (_, t1, _, _) in windows:
        print(f"{name0} {t0:.2f}-{t1:.2f} s (trace clock): resident {at(t0):.0f} MB before, "
              f"{rss[(t >= t0) & (t <= t1)].max(initial=at(t0)):.0f} largest, {at(t1):.0f} after")
        for (depth, a, _, name), (_, b, _, _) in _spans(events):
            if t0 <= a and b <= t1 and b - a >= min_seconds and depth > 0:
                top = rss[(t >= a) & (t <= b)].max(initial=at(a))
                print(f"  {'  ' * depth}{name:24s} {a:7.2f}-{b:7.2f} s  before {at(a):5.0f}  largest "
                      f"{top:5.0f} (+{top - at(a):4.0f})  after {at(b):5.0f}")
    k = int(rss.argmax())
    open_now = [name for (_, a, _, name), (_, b, _, _) in _spans(events) if a <= t[k] <= b]
    print(f"peak {rss[k]:.0f} MB at {t[k]:.2f} s, inside: {' > '.join(open_now) or '(no PETSc event)'}")


def _spans(events):
    """[(begin, end)] event pairs, in the order they began."""
    stack, spans = [], []
    for e in events:
        if e[2] == "begin":
            stack.append(e)
        else:
            for i in range(len(stack) - 1, -1, -1):
                if stack[i][3] == e[3]:
                    spans.append((stack.pop(i), e))
                    break
    return sorted(spans, key=lambda s: s[0][1])


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--min-seconds", type=float, default=0.05, help="the shortest event shown")
    args, argv = ap.parse_known_args()  # the rest goes to rpim_par (case, options, PETSc options)
    min_seconds = args.min_seconds
    comm = MPI.COMM_WORLD
    folder = comm.bcast(tempfile.mkdtemp(prefix="rpim_timeline_") if comm.rank == 0 else None)
    samples, trace = os.path.join(folder, "rss.txt"), os.path.join(folder, "trace")
    stamp = []
    petsc_layer.init = marked_init(petsc_layer.init, stamp)
    sampler = None
    if comm.rank == 0:
        sampler = subprocess.Popen([sys.executable, "-c", SAMPLER, str(os.getpid()), samples])
    code = cli.main(argv + ["--quiet", "--output", os.path.join(folder, "out"), "-log_trace", trace])
    comm.Barrier()
    if comm.rank == 0:
        sampler.kill()
        sampler.wait()
        shutil.rmtree(os.path.join(folder, "out"), ignore_errors=True)  # the result files: not needed here
        report(samples, events_of(trace + ".0"), stamp[0], min_seconds)
        print(f"(samples and traces in {folder})")
    return code


if __name__ == "__main__":
    sys.exit(main())
