"""GAMG's set-up memory per rank under a few PETSc settings (issue #14): for each
setting, one run of a case on R ranks with --metrics, and per rank the resident
memory the solver set-up adds (resident after `solver_setup` minus after
`boundary_conditions`), the peak, the iterations, the set-up and solve times and the
force on the contact set.  Run from the repository root after `make setup`:

    .venv/bin/python benchmarks/gamg_memory.py [--case CASE.toml] [--ranks 8] [--only NAME ...]

More ranks than cores measure memory and iterations, not time.  Results are printed
and appended to benchmarks/results/gamg_memory.csv.
"""

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

from results_csv import append_rows

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
RESULTS = os.path.join(ROOT, "benchmarks", "results", "gamg_memory.csv")

SETTINGS = {  # name: extra command-line options (the defaults: parallel/options.py)
    "default": [],
    "low_memory_filter": ["-rpim_pc_gamg_low_memory_threshold_filter", "true"],
    "mis2_aggressive": ["-rpim_pc_gamg_aggressive_square_graph", "false"],
    "square_graph": ["-rpim_pc_gamg_aggressive_square_graph", "true"],
    "mixed_mis2": ["-rpim_fieldsplit_u_pc_gamg_aggressive_square_graph", "false"],  # (mixed u-p cases)
    "mixed_square_graph": ["-rpim_fieldsplit_u_pc_gamg_aggressive_square_graph", "true"],
    "no_aggressive": ["-rpim_pc_gamg_aggressive_coarsening", "0"],
    "process_eq_limit_1000": ["-rpim_pc_gamg_process_eq_limit", "1000"],
    "repartition": ["-rpim_pc_gamg_repartition", "true"],
    "keep_products": ["-mat_product_clear", "false"],
}


def run(case, ranks, options, work):
    """--metrics of one run (dict), its wall time (s)."""
    metrics = os.path.join(work, "metrics.json")
    mpiexec = os.path.join(os.path.dirname(sys.executable), "mpiexec")
    cmd = [mpiexec, "-n", str(ranks), sys.executable, "-m", "rpim_par", case, "--quiet",
           "--output", os.path.join(work, "out"), "--metrics", metrics, *options]
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)
    if proc.returncode:
        raise RuntimeError(f"{' '.join(options) or 'default'}: exit {proc.returncode}\n{proc.stderr[-2000:]}")
    with open(metrics) as f:
        return json.load(f), time.perf_counter() - t0


def summary(name, m, wall):
    """One CSV row of a run's figures."""
    resident = m["resident_after_stage_mb"]  # {stage: [MB per rank]}
    before, after = resident["boundary_conditions"], resident["solver_setup"]
    growth = [a - b for a, b in zip(after, before)]
    force = m["reactions"].get("contact", [0.0, 0.0])
    return {"setting": name, "case": m["case"], "ranks": m["n_ranks"], "nodes": m["n_nodes"],
            "setup_growth_max_mb": round(max(growth), 1), "setup_growth_sum_mb": round(sum(growth), 1),
            "peak_max_mb": round(max(m["peak_rss_mb"]), 1), "peak_sum_mb": round(sum(m["peak_rss_mb"]), 1),
            "iterations": m["iterations"], "setup_s": round(m["timings"]["solver_setup"], 2),
            "solve_s": round(m["timings"]["solve"], 2), "wall_s": round(wall, 1), "force": force[-1]}


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--case", default="cases/scaling/indentation_0200k.toml")
    ap.add_argument("--ranks", type=int, default=8)
    ap.add_argument("--only", nargs="+", choices=sorted(SETTINGS), help="run only these settings")
    args = ap.parse_args()
    rows = []
    with tempfile.TemporaryDirectory() as work:
        for name in args.only or SETTINGS:
            try:
                m, wall = run(args.case, args.ranks, SETTINGS[name], work)
            except RuntimeError as e:
                print(e)
                continue
            row = summary(name, m, wall)
            rows.append(row)
            print(", ".join(f"{k} {v}" for k, v in row.items()), flush=True)
    if rows:
        append_rows(RESULTS, rows)
        print("appended to", RESULTS)


if __name__ == "__main__":
    main()
