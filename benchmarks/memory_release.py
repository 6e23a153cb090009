"""Peak memory per stage with and without handing freed heap memory back to the
system (core/allocator.py), side by side in one run of this script.

    .venv/bin/python benchmarks/memory_release.py [CASE.toml] [--np 2]

Runs the case (default cases/scaling_3d/punch3d_0086k.toml, about a minute each)
twice on NP ranks, once with core.allocator's releases disabled, and prints
every rank's peak resident memory at the end of each stage (--metrics
peak_after_stage_mb) the assembly's stage times and the wall time.
"""

import argparse
import json
import os
import subprocess
import sys
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PYTHON = os.path.join(ROOT, ".venv", "bin", "python")
MPIEXEC = os.path.join(ROOT, ".venv", "bin", "mpiexec")

# the solver's command line, optionally with the release made a no-op
LAUNCH = """
import sys
import mpi4py.MPI
from rpim_par.core import allocator
if sys.argv.pop(1) == "off":
    allocator.release_free_heap = lambda: False
    allocator.release_tail = lambda array, start: False
from rpim_par.__main__ import main
sys.exit(main(sys.argv[1:]))
"""


def run(case, nranks, release, workdir):
    metrics = os.path.join(workdir, f"metrics_{release}.json")
    cmd = [MPIEXEC, "-n", str(nranks), PYTHON, "-c", LAUNCH, release, case, "--quiet",
           "--output", os.path.join(workdir, release), "--metrics", metrics]
    subprocess.run(cmd, check=True, cwd=ROOT, stdout=subprocess.DEVNULL)
    with open(metrics) as f:
        return json.load(f)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("case", nargs="?", default=os.path.join(ROOT, "cases", "scaling_3d", "punch3d_0086k.toml"))
    ap.add_argument("--np", type=int, default=2)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as workdir:
        results = {release: run(args.case, args.np, release, workdir) for release in ("off", "on")}
    stages = list(results["on"]["peak_after_stage_mb"])
    print(f"{'stage':<22s}" + "".join(f"{'release ' + r + ' (MB per rank)':>34s}" for r in results))
    for s in stages:
        print(f"{s:<22s}" + "".join(f"{' / '.join(f'{v:,.0f}' for v in m['peak_after_stage_mb'][s]):>34s}"
                                     for m in results.values()))
    for s in ("shape_functions", "local_matrices", "assembly"):
        print(f"{s + ' (s)':<22s}" + "".join(f"{m['timings'][s]:>34.2f}" for m in results.values()))
    print(f"{'wall (s)':<22s}" + "".join(f"{m['wall_seconds']:>34.1f}" for m in results.values()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
