"""Preconditioners of the mixed u-p system (issue #12), side by side in one run.

    .venv/bin/python benchmarks/mixed_preconditioners.py                       # 12k and 50k nodes
    .venv/bin/python benchmarks/mixed_preconditioners.py --cases cases/scaling_incompressible/indentation_0200k_nu4999.toml \
        --variants inner_gmres_1e-3 upper_vcycle_3
    .venv/bin/python benchmarks/mixed_preconditioners.py --nu 0.3 0.49 0.4999 0.49999 --variants upper_vcycle_3
    .venv/bin/python benchmarks/mixed_preconditioners.py --cases cases/indentation.toml \
        --set 'nodes.n=[41, 65]' --set 'quadrature.cells=[22, 42]' --set 'solver={rtol=1e-10}' \
        --set 'formulation={type="projected", solve="mixed"}' --variants upper_vcycle_3 upper_inner_gmres_1e-6

Every case runs with every variant (PETSc options on the command line, which
override the defaults of parallel/options.py), `mpiexec -n R python -m rpim_par
CASE --quiet --metrics FILE`; --nu runs each case at each Poisson ratio (a
temporary copy of the case file).  Prints and writes (--out, default
benchmarks/results/) mixed_preconditioners.csv: case, nodes, nu, variant, outer
iterations, reason, solver set-up + solve seconds (the GAMG set-up happens in
the solve stage), wall seconds, peak RSS of the largest rank, the punch force.
The machine is shared: compare variants of one run, not runs of different days.
"""

import argparse
import csv
import json
import os
import subprocess
import sys
import tempfile
import tomllib

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)
from rpim_par.io.case_writer import dumps, variant  # noqa: E402

def _variant(fact, sweeps=None, inner=None, *extra):
    """Options of one preconditioner: Schur factorisation `fact`, a GAMG V-cycle with
    `sweeps` Chebyshev sweeps per level on the displacement block (every option given,
    so that a variant does not depend on the defaults of parallel/options.py), or an
    inner GMRES to rtol `inner` around it."""
    opts = ["-rpim_pc_fieldsplit_schur_fact_type", fact, "-rpim_fieldsplit_u_mg_levels_ksp_max_it", str(sweeps or 2)]
    opts += (["-rpim_fieldsplit_u_ksp_type", "gmres", "-rpim_fieldsplit_u_ksp_rtol", str(inner)] if inner else
             ["-rpim_fieldsplit_u_ksp_type", "preonly"])
    return opts + list(extra)


VARIANTS = {
    # the default until issue #12: full Schur factorisation, inner GMRES to 1e-3 (FGMRES outside)
    "inner_gmres_1e-3": _variant("full", 2, 1e-3),
    "full_vcycle_3": _variant("full", 3),
    "upper_vcycle_2": _variant("upper", 2),
    "upper_vcycle_3": _variant("upper", 3),  # the default (parallel/options.py)
    "upper_vcycle_4": _variant("upper", 4),
    "lower_vcycle_3": _variant("lower", 3),
    "diag_vcycle_3": _variant("diag", 3),
    "upper_vcycle_3_gmres": _variant("upper", 3, None, "-rpim_ksp_type", "gmres"),
    "upper_vcycle_3_selfp": _variant("upper", 3, None, "-rpim_pc_fieldsplit_schur_precondition", "selfp"),
    "upper_vcycle_3_threshold_0.2": _variant("upper", 3, None, "-rpim_fieldsplit_u_pc_gamg_threshold", "0.2"),
    # the displacement block's drop threshold (0.05 by default) and MIS-2 on the graph instead of its square
    "upper_vcycle_3_threshold_0.1": _variant("upper", 3, None, "-rpim_fieldsplit_u_pc_gamg_threshold", "0.1"),
    "upper_vcycle_3_threshold_0.02": _variant("upper", 3, None, "-rpim_fieldsplit_u_pc_gamg_threshold", "0.02"),
    "upper_vcycle_3_threshold_0.01": _variant("upper", 3, None, "-rpim_fieldsplit_u_pc_gamg_threshold", "0.01"),
    "upper_vcycle_3_threshold_0.02_mis2": _variant("upper", 3, None, "-rpim_fieldsplit_u_pc_gamg_threshold", "0.02",
                                                   "-rpim_fieldsplit_u_pc_gamg_aggressive_square_graph", "false"),
    "upper_inner_gmres_0.3": _variant("upper", 2, 0.3),
    # the case's own [solver] table (e.g. CG + GAMG on a displacement-only case, with --set)
    "case_solver": [],
    # diagnostic: a nearly exact displacement-block solve shows how good the Schur approximation is
    "upper_inner_gmres_1e-6": _variant("upper", 2, 1e-6),
}
DEFAULT_CASES = ["cases/scaling_incompressible/indentation_0012k_nu4999.toml",
                 "cases/scaling_incompressible/indentation_0050k_nu4999.toml"]
FIELDS = ["case", "nodes", "nu", "variant", "ranks", "outer_iterations", "reason", "solver_seconds", "wall_seconds",
          "peak_rss_mb", "force_n", "exit_code"]


def run(case_file, options, ranks, python, mpiexec, timeout):
    """Metrics dict of one run (or {'exit_code': code} on failure)."""
    with tempfile.TemporaryDirectory() as tmp:
        metrics = os.path.join(tmp, "metrics.json")
        cmd = [mpiexec, "-n", str(ranks), python, "-m", "rpim_par", case_file, "--quiet", "--metrics", metrics,
               "--output", os.path.join(tmp, "out")] + options
        try:
            proc = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=timeout)
        except subprocess.TimeoutExpired:
            return {"exit_code": "timeout"}
        if proc.returncode != 0 or not os.path.exists(metrics):
            sys.stderr.write(proc.stderr[-2000:])
            return {"exit_code": proc.returncode}
        with open(metrics) as f:
            m = json.load(f)
    m["exit_code"] = 0
    return m


def changed_case(case_file, nu, settings, tmpdir):
    """A copy of case_file with [material] nu = nu (unless None) and the dotted-key
    settings {key: value} (the same file when there is nothing to change)."""
    if nu is None and not settings:
        return case_file
    with open(os.path.join(ROOT, case_file), "rb") as f:
        data = tomllib.load(f)
    changes = dict(settings, **({} if nu is None else {"material.nu": nu}))
    path = os.path.join(tmpdir, f"{os.path.basename(case_file)[:-5]}_nu{nu}.toml")
    with open(path, "w") as f:
        f.write(dumps(variant(data, **changes)))
    return path


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--cases", nargs="+", default=DEFAULT_CASES)
    ap.add_argument("--variants", nargs="+", default=list(VARIANTS), choices=list(VARIANTS))
    ap.add_argument("--nu", nargs="+", type=float, default=[None])
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="change the case files: dotted key = TOML value, e.g. 'nodes.n=[41, 65]'")
    ap.add_argument("--ranks", type=int, default=2)
    ap.add_argument("--timeout", type=float, default=1800)
    ap.add_argument("--out", default=os.path.join(ROOT, "benchmarks", "results"))
    ap.add_argument("--python", default=sys.executable)
    ap.add_argument("--mpiexec", default=os.path.join(os.path.dirname(sys.executable), "mpiexec"))
    args = ap.parse_args()
    settings = {}
    for item in args.set:
        key, value = item.split("=", 1)
        settings[key.strip()] = tomllib.loads(f"v = {value}")["v"]
    os.makedirs(args.out, exist_ok=True)
    out_csv = os.path.join(args.out, "mixed_preconditioners.csv")
    new = not os.path.exists(out_csv)
    with open(out_csv, "a", newline="") as f, tempfile.TemporaryDirectory() as tmp:
        writer = csv.DictWriter(f, FIELDS)
        if new:
            writer.writeheader()
        print(" | ".join(FIELDS))
        for case_file in args.cases:
            for nu in args.nu:
                path = changed_case(case_file, nu, settings, tmp)
                with open(os.path.join(ROOT, path), "rb") as cf:
                    nu_value = tomllib.load(cf)["material"]["nu"]
                for name in args.variants:
                    m = run(path, VARIANTS[name], args.ranks, args.python, args.mpiexec, args.timeout)
                    t = m.get("timings", {})
                    row = {"case": os.path.basename(case_file) + "".join(f" {k}" for k in args.set), "nodes": m.get("n_nodes"), "nu": nu_value,
                           "variant": name, "ranks": args.ranks, "outer_iterations": m.get("iterations"),
                           "reason": m.get("converged_reason"),
                           "solver_seconds": round(t.get("solver_setup", 0) + t.get("solve", 0), 3) if t else None,
                           "wall_seconds": round(m["wall_seconds"], 3) if "wall_seconds" in m else None,
                           "peak_rss_mb": round(max(m["peak_rss_mb"])) if "peak_rss_mb" in m else None,
                           "force_n": -m["reactions"]["contact"][1] if "contact" in m.get("reactions", {}) else None,
                           "exit_code": m["exit_code"]}
                    writer.writerow(row)
                    f.flush()
                    print(" | ".join(str(row[k]) for k in FIELDS), flush=True)


if __name__ == "__main__":
    main()
