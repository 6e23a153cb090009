"""The key numbers of the shipped cases to 10 digits, on 1 and 2 ranks: the "results
unchanged" check of a restructuring.  Run it before and after, and compare:

    .venv/bin/python benchmarks/reference_numbers.py > before.txt
    ... change the code ...
    .venv/bin/python benchmarks/reference_numbers.py > after.txt
    diff before.txt after.txt

Each case runs through the CLI (`mpiexec -n R python -m rpim_par CASE --quiet`) into a
temporary directory and the numbers are read back from its HDF5 file: the punch
forces of the indentation cases, the tip deflection of the cantilever, the radial
displacement of the Lame cylinder's inner face, the reactions of the flat punch.
"""

import argparse
import os
import subprocess
import sys
import tempfile

import h5py
import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
MPIEXEC = os.path.join(os.path.dirname(sys.executable), "mpiexec")

# case -> what to print: ("reaction", set, component) or ("max_abs_displacement", component)
NUMBERS = {
    "indentation": [("reaction", "contact", 1)],
    "indentation_projected": [("reaction", "contact", 1)],
    "cantilever": [("min_displacement", 1)],
    "lame": [("max_displacement", 0)],
    "flat_punch": [("reaction", "contact", 1), ("reaction", "bottom", 1)],
}


def run(case, nranks, out):
    """Run one case through the CLI; returns the path of its HDF5 file."""
    path = os.path.join(ROOT, "cases", f"{case}.toml")
    env = dict(os.environ, OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1")
    cmd = [MPIEXEC, "-n", str(nranks), sys.executable, "-m", "rpim_par", path, "--quiet", "--output", out]
    proc = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT, env=env)
    if proc.returncode != 0:
        sys.exit(f"{case} on {nranks} ranks failed:\n{proc.stderr}")
    (h5,) = [f for f in os.listdir(out) if f.endswith(".h5")]
    return os.path.join(out, h5)


def numbers(h5path, wanted):
    """The values of `wanted` (see NUMBERS) from a result file."""
    with h5py.File(h5path, "r") as f:
        u = np.array(f["fields/displacement"])
        attrs = dict(f["results"].attrs)
    out = []
    for what in wanted:
        if what[0] == "reaction":
            out.append((f"reaction_{what[1]}[{what[2]}] (N)", float(attrs[f"reaction_{what[1]}"][what[2]])))
        elif what[0] == "min_displacement":
            out.append((f"min u[{what[1]}]", float(u[:, what[1]].min())))
        else:
            out.append((f"max u[{what[1]}]", float(u[:, what[1]].max())))
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", nargs="+", default=list(NUMBERS), choices=list(NUMBERS))
    ap.add_argument("--ranks", nargs="+", type=int, default=[1, 2])
    args = ap.parse_args()
    for case in args.cases:
        for n in args.ranks:
            with tempfile.TemporaryDirectory() as out:
                for label, value in numbers(run(case, n, out), NUMBERS[case]):
                    print(f"{case:24s} ranks={n}  {label:28s} {value: .10e}", flush=True)


if __name__ == "__main__":
    main()
