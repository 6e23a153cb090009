"""What a process spends before its first node: the imports, one fresh interpreter
per measurement, the variants interleaved so that the machine's load hits them alike.

    .venv/bin/python benchmarks/startup.py [--repeats 7]

Prints, per variant, the median and the smallest of the import times (s) measured
inside the interpreter (perf_counter around the import statement, on top of
numpy and scipy.sparse, which every variant imports first), and the modules of
scipy.spatial each variant loads.  The variants: scipy.spatial's public cKDTree,
rpim_par.core.spatial's (its compiled module loaded alone), the package's driver
(all a run imports before its case), PETSc's initialisation through
rpim_par.parallel.petsc.init, and the first call of the shape kernel, just in time
(numba's import, LLVM's start and the cached machine code) and built ahead of time
(core.aot_kernels, by `make setup`).
"""

import argparse
import json
import os
import statistics
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

# one call of a shape kernel module `k` on 8 points of 12-node supports
_CALL = ("import numpy as np; p = np.random.default_rng(0).random((8, 2)); n = np.random.default_rng(1).random((12, 2)); "
         "ix = np.tile(np.arange(12), (8, 1)); c = np.full(8, 12); "
         "k.shape_kernel(p, n, ix, c, np.arange(8), np.full(8, 0.3), 0, 4.0, 1.03, 1, 1e-8, 1e-6, 1e-8, 1e2, "
         "np.zeros((8, 12)), np.zeros((8, 12, 2)), np.zeros(8, np.int8))")
VARIANTS = {
    "scipy.spatial.cKDTree": "from scipy.spatial import cKDTree",
    "rpim_par.core.spatial.cKDTree": "from rpim_par.core.spatial import cKDTree",
    "rpim_par.driver": "import rpim_par.driver",
    "PETSc init": "from rpim_par.parallel.petsc import init; init(['-options_left', '0'])",
    "shape kernel, just in time": "from rpim_par.core import shape_kernel as k; " + _CALL,
    "shape kernel, ahead of time": "from rpim_par.core import aot_kernels; k = aot_kernels.kernels('shape_kernel'); "
                                   + _CALL,
}

PROBE = """
import json, sys, time
import numpy, scipy.sparse
t0 = time.perf_counter()
exec({statement!r})
seconds = time.perf_counter() - t0
spatial = sorted(m for m in sys.modules if m.startswith("scipy.spatial"))
print(json.dumps({{"seconds": seconds, "spatial": spatial}}))
"""


def measure(statement):
    """(seconds, scipy.spatial modules loaded) of `statement` in a fresh interpreter;
    (None, its last error line) where it fails (a checkout without that module)."""
    proc = subprocess.run([sys.executable, "-c", PROBE.format(statement=statement)], cwd=ROOT,
                          capture_output=True, text=True)
    if proc.returncode:
        return None, [proc.stderr.strip().splitlines()[-1]]
    result = json.loads(next(line for line in proc.stdout.splitlines() if line.startswith("{")))
    return result["seconds"], result["spatial"]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=7)
    args = ap.parse_args()
    times = {name: [] for name in VARIANTS}
    modules = {}
    for _ in range(args.repeats):
        for name, statement in VARIANTS.items():
            seconds, modules[name] = measure(statement)
            times[name].append(seconds)
    print(f"{'variant':32s} {'median s':>9s} {'min s':>7s}  scipy.spatial modules loaded")
    for name, values in times.items():
        if None in values:
            print(f"{name:32s} {'fails':>9s}          {modules[name][0]}")
            continue
        loaded = ", ".join(modules[name]) or "none"
        if len(loaded) > 60:
            loaded = f"{len(modules[name])} modules"
        print(f"{name:32s} {statistics.median(values):9.3f} {min(values):7.3f}  {loaded}")


if __name__ == "__main__":
    main()
