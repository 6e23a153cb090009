"""Node-convergence study of the punch force of cases/indentation.toml (or another
indentation case, e.g. cases/indentation_3d.toml).

Runs the case at refinement levels k on NP ranks and writes a CSV: nodes, k, nu,
force_N, iterations, wall_s, and from the run's --metrics the matrix nonzeros, the
solve's seconds (set-up included) and each rank's peak memory (MiB).  Graded tensor
grids ("graded", "jittered", "grid"): (20k+1) x (32k+1) nodes and background cells
11k x 21k, the paper's 11 x 21 at k = 1.  Quadtree / octree nodes: the spacing field h0 + slope d (and its cap h_max)
divided by k (about k^2 / k^3 times the nodes; the smoothing and volumetric cells
follow the spacing); k may be fractional there.  The force is the contact set's
reaction along the vertical axis, of the full body when the case has a
symmetry_factor (reaction_full_contact).

    .venv/bin/python postprocess/indentation_convergence.py --levels 1 2 4 9 --np 2 \
        --out postprocess/results/indentation_convergence.csv

--set KEY=VALUE changes the case (dotted key, TOML value), e.g.
    --case cases/indentation_projected.toml --set 'formulation={type="displacement"}'
"""

import argparse
import csv
import json
import os
import subprocess
import sys
import tempfile
import time
import tomllib

import h5py

from rpim_par.io.case_writer import dumps, variant

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--case", default=os.path.join(ROOT, "cases", "indentation.toml"))
    ap.add_argument("--levels", type=float, nargs="+", default=[1, 2, 4, 9])
    ap.add_argument("--nu", type=float, nargs="+", default=[0.4999])
    ap.add_argument("--np", type=int, default=2)
    ap.add_argument("--out", default=os.path.join(ROOT, "postprocess", "results", "indentation_convergence.csv"))
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    ap.add_argument("--label", help="the 'run' column (default: the case file and --set items)")
    ap.add_argument("--skip-memory-check", action="store_true", help="passed on to every run")
    args = ap.parse_args()
    with open(args.case, "rb") as f:
        base = tomllib.load(f)
    for item in args.set:
        key, value = item.split("=", 1)
        base = variant(base, **{key: tomllib.loads(f"v = {value}")["v"]})
    label = args.label or os.path.basename(args.case) + "".join(f" {s}" for s in args.set)
    os.makedirs(os.path.dirname(os.path.abspath(args.out)), exist_ok=True)
    rows = []
    mpiexec = os.path.join(os.path.dirname(sys.executable), "mpiexec")
    for nu in args.nu:
        for k in args.levels:
            if base["nodes"]["generator"] in ("quadtree", "octree"):
                refine = {"nodes.h0": base["nodes"]["h0"] / k, "nodes.slope": base["nodes"]["slope"] / k}
                if "h_max" in base["nodes"]:
                    refine["nodes.h_max"] = base["nodes"]["h_max"] / k
            else:
                k = int(k)
                refine = {"nodes.n": [20 * k + 1, 32 * k + 1], "quadrature.cells": [11 * k, 21 * k]}
            with tempfile.TemporaryDirectory() as d:
                data = variant(base, **refine, **{"material.nu": nu, "output.vtk": False, "output.directory": d})
                path = os.path.join(d, "case.toml")
                with open(path, "w") as f:
                    f.write(dumps(data))
                t0 = time.time()
                metrics_path = os.path.join(d, "metrics.json")
                proc = subprocess.run([mpiexec, "-n", str(args.np), sys.executable, "-m", "rpim_par", path, "--quiet",
                                       "--metrics", metrics_path] + ["--skip-memory-check"] * args.skip_memory_check,
                                      capture_output=True, text=True)
                wall = time.time() - t0
                if proc.returncode:
                    print(f"k = {k}, nu = {nu}: failed: {proc.stderr.strip()}", flush=True)
                    continue
                with h5py.File(os.path.join(d, f"{data['name']}.h5")) as h5:
                    a = h5["results"].attrs
                    reaction = a["reaction_full_contact"] if "reaction_full_contact" in a else a["reaction_contact"]
                    row = {"nodes": int(a["n_nodes"]), "k": k, "nu": nu, "force_N": -float(reaction[-1]),
                           "iterations": int(a["iterations"]), "wall_s": round(wall, 1), "run": label}
                with open(metrics_path) as f:
                    m = json.load(f)
                row.update(nonzeros=m["nonzeros"], solve_s=round(m["timings"]["solver_setup"] + m["timings"]["solve"], 1),
                           peak_rank_mb="/".join(str(round(x)) for x in m["peak_rss_mb"]))
            rows.append(row)
            print(row, flush=True)
    with open(args.out, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=["nodes", "k", "nu", "force_N", "iterations", "wall_s", "nonzeros", "solve_s",
                                          "peak_rank_mb", "run"])
        w.writeheader()
        w.writerows(rows)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
