"""Peak memory and time of one case under glibc malloc settings, side by side
(README "Memory per rank"; core/allocator.compact_heap is the default of the command
line).  Each setting is an environment for every rank; the rounds interleave the
settings so that the machine's load falls on all of them alike.

    .venv/bin/python benchmarks/heap_settings.py CASE.toml [--ranks 2] [--rounds 2]

Settings: "glibc" (RPIM_PAR_HEAP=glibc: glibc's adaptive thresholds), "mmap 1M"
(the mmap threshold alone fixed at 1 MB, the trim threshold glibc's 128 kB),
"compact" (the default: core/allocator.MMAP_THRESHOLD and TRIM_THRESHOLD),
"compact, no THP" (numpy's arrays without transparent huge pages), and the compact
thresholds with other trim thresholds.  Prints per run the ranks' peaks (MB),
their sum, the wall time and the seconds of the main stages."""

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)
from rpim_par.core.allocator import MMAP_THRESHOLD  # noqa: E402

SETTINGS = {
    "glibc": {"RPIM_PAR_HEAP": "glibc"},
    "mmap 1M": {"MALLOC_MMAP_THRESHOLD_": str(MMAP_THRESHOLD)},
    "compact": {},
    "compact, no THP": {"NUMPY_MADVISE_HUGEPAGE": "0"},
    "compact, trim 8M": {"MALLOC_MMAP_THRESHOLD_": str(MMAP_THRESHOLD), "MALLOC_TRIM_THRESHOLD_": str(8 << 20)},
    "compact, trim 128M": {"MALLOC_MMAP_THRESHOLD_": str(MMAP_THRESHOLD), "MALLOC_TRIM_THRESHOLD_": str(128 << 20)},
}
STAGES = ("partition", "shape_functions", "assembly", "solver_setup", "solve")


def run(case, ranks, env_extra):
    """The --metrics of one run of `case` on `ranks` ranks, env_extra set on every rank."""
    mpiexec = os.path.join(os.path.dirname(sys.executable), "mpiexec")
    env_args = [a for k, v in env_extra.items() for a in ("-env", k, v)]
    folder = tempfile.mkdtemp(prefix="rpim_heap_")
    metrics = os.path.join(folder, "metrics.json")
    try:
        subprocess.run([mpiexec, "-n", str(ranks), *env_args, sys.executable, "-m", "rpim_par", case, "--quiet",
                        "--output", os.path.join(folder, "out"), "--metrics", metrics], check=True, cwd=ROOT)
        with open(metrics) as f:
            return json.load(f)
    finally:
        shutil.rmtree(folder, ignore_errors=True)  # the result files and the metrics: read above


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("case")
    ap.add_argument("--ranks", type=int, default=2)
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--settings", nargs="+", default=list(SETTINGS), choices=list(SETTINGS))
    args = ap.parse_args()
    print(f"{args.case}, {args.ranks} rank(s); peaks MB per rank, their sum; seconds: wall, " + ", ".join(STAGES))
    for r in range(args.rounds):
        for name in args.settings:
            m = run(args.case, args.ranks, SETTINGS[name])
            peaks = m["peak_rss_mb"]
            stages = " ".join(f"{m['timings'].get(s, float('nan')):.2f}" for s in STAGES)
            print(f"round {r + 1}  {name:20s} peaks {' '.join(f'{p:,.0f}' for p in peaks)}  sum {sum(peaks):,.0f}  "
                  f"wall {m['wall_seconds']:.1f}  stages {stages}  iterations {m['iterations']}  "
                  f"MatMult {m['matvec']['gbytes_per_second']:.1f} GB/s", flush=True)


if __name__ == "__main__":
    main()
