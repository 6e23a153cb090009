"""Accuracy per node and per second (issue #13): the jittered Timoshenko cantilever
(`cases/cantilever.toml`, 697 / 2,673 / 10,465 nodes) under each integration scheme,
radial-basis shape parameter, support rule and size; relative nodal errors of the
displacement and the stress against the exact solution, and the time of the solve
pipeline (the driver's stages summed: support search, shape functions, assembly,
solve, stress recovery; imports and process start-up excluded, they do not depend on
the settings).  Then the punch force of the locking-free indentation case
(`cases/indentation_projected.toml`, 3,125 nodes) under the candidate defaults,
against the converged 0.9004 N of postprocess/results/indentation_projected_convergence.csv.

    .venv/bin/python benchmarks/accuracy_study.py               # everything (~15 min)
    .venv/bin/python benchmarks/accuracy_study.py --only family # one group of rows
    .venv/bin/python benchmarks/accuracy_study.py --plot-only
    .venv/bin/python benchmarks/accuracy_study.py --wall       # the shipped case, 2,673 nodes, 2 ranks

Runs are serial, in this process, on one rank (OMP/BLAS threads 1, the compiled
kernels throughout unless RPIM_PAR_KERNEL says otherwise), one after the other so
that they share the machine's state; the background cells are aligned with
the node grid (one cell per nodal spacing unless a variant says otherwise).  Results:
benchmarks/results/accuracy_study.csv and accuracy_study.png.
"""

import argparse
import copy
import csv
import os
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)
os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
# one kernel for every run (by default the kernels start part-way through a process,
# core/shape.py KERNEL_AFTER_POINTS, which would time some runs on each path)
USER_KERNEL = os.environ.get("RPIM_PAR_KERNEL")  # --wall runs the shipped default unless this is set
os.environ.setdefault("RPIM_PAR_KERNEL", "numba")

import tomllib  # noqa: E402

import numpy as np  # noqa: E402

from rpim_par.io.case_writer import dumps, variant  # noqa: E402

RESULTS = os.path.join(ROOT, "benchmarks", "results")
CSV = os.path.join(RESULTS, "accuracy_study.csv")
GRIDS = {697: (41, 17), 2673: (81, 33), 10465: (161, 65)}
FORCE_CONVERGED = 0.9004202432  # N, 179,681 nodes (postprocess/results/indentation_projected_convergence.csv)
# The serial Fortran 90 RPIM program measured in issue #13 (Gauss 4 x 4, MQ a_c = 1,
# radius 3 d_c; 2,673 nodes: 24.5 s): a reference point on the plot.
FORTRAN = {"nodes": 2673, "seconds": 24.5, "error_displacement": 9.7e-5, "error_stress": 1.5e-2}

# scheme families: dotted case changes (the cells are set per grid by `cells_per_spacing`)
PAPER_GAUSS = {"quadrature.scheme": "gauss", "quadrature.order": 4, "quadrature.subcells": None}
SMOOTHED = {"quadrature.scheme": "smoothed", "quadrature.edge_order": 2}
CONSISTENT = {"quadrature.scheme": "consistent_gauss", "quadrature.edge_order": 2}


def families():
    """(group, label, changes, cells per nodal spacing, node counts) of every run."""
    all_n = sorted(GRIDS)
    runs = [
        # the schemes at their settings, under refinement (the convergence families)
        ("family", "gauss 4x4, a_c 1, radius 3 (issue #13's)", {**PAPER_GAUSS, "rpim.alpha_c": 1.0, "rpim.alpha_s": 3.0},
         1, all_n),
        ("family", "gauss 4x4", PAPER_GAUSS, 1, all_n),
        ("family", "smoothed 2x2 (old default)", {**SMOOTHED, "quadrature.subcells": 2}, 1, all_n),
        ("family", "smoothed 1x1", {**SMOOTHED, "quadrature.subcells": 1}, 1, all_n),
        ("family", "consistent gauss 1x1", {**CONSISTENT, "quadrature.order": 1, "quadrature.subcells": 1}, 1, all_n),
        ("family", "consistent gauss 2x2", {**CONSISTENT, "quadrature.order": 2, "quadrature.subcells": 1}, 1, all_n),
        ("candidates", "consistent gauss 2x2, nearest 20", {**CONSISTENT, "quadrature.order": 2, "quadrature.subcells": 1,
                                                            "rpim.support": "nearest", "rpim.n_support": 20}, 1, all_n),
        ("candidates", "consistent gauss 2x2, radius 2", {**CONSISTENT, "quadrature.order": 2, "quadrature.subcells": 1,
                                                          "rpim.alpha_s": 2.0}, 1, all_n),
        ("family", "consistent gauss 2x2, cells 2h", {**CONSISTENT, "quadrature.order": 2, "quadrature.subcells": 1}, 2,
         all_n),
        ("family", "consistent gauss 3x3, cells 2h", {**CONSISTENT, "quadrature.order": 3, "quadrature.subcells": 1}, 2,
         all_n),
        ("family", "consistent gauss 3x3, cells 3h", {**CONSISTENT, "quadrature.order": 3, "quadrature.subcells": 1}, 3,
         all_n),
    ]
    base = {**CONSISTENT, "quadrature.order": 2, "quadrature.subcells": 1}
    for a_c in (0.5, 1.0, 2.0, 3.0, 4.0):
        runs.append(("basis", f"consistent gauss 2x2, MQ a_c {a_c:g}, q 1.03", {**base, "rpim.alpha_c": a_c}, 1, [2673]))
    for q in (0.5, 0.98, 1.5, 2.5):
        runs.append(("basis", f"consistent gauss 2x2, MQ a_c 2, q {q:g}", {**base, "rpim.q": q}, 1, [2673]))
    for a_s in (2.0, 3.0, 3.5):
        runs.append(("support", f"consistent gauss 2x2, radius {a_s:g}", {**base, "rpim.alpha_s": a_s}, 1, [2673]))
    for n in (9, 12, 16):
        runs.append(("support", f"consistent gauss 2x2, nearest {n}", {**base, "rpim.support": "nearest",
                                                                        "rpim.n_support": n}, 1, [2673]))
    for a_s in (2.0, 3.0):
        runs.append(("support", f"smoothed 1x1, radius {a_s:g}", {**SMOOTHED, "quadrature.subcells": 1,
                                                                  "rpim.alpha_s": a_s}, 1, [2673]))
    runs.append(("support", "smoothed 1x1, nearest 12", {**SMOOTHED, "quadrature.subcells": 1, "rpim.support": "nearest",
                                                         "rpim.n_support": 12}, 1, [2673]))
    for order in (2, 4, 8):
        runs.append(("gauss", f"gauss {order}x{order}", {**PAPER_GAUSS, "quadrature.order": order}, 1, [2673]))
    runs.append(("gauss", "gauss 4x4, cells h/2", PAPER_GAUSS, 0.5, [2673]))
    for rule, size in (("radius", 1.75), ("radius", 2.0), ("nearest", 16), ("nearest", 20), ("nearest", 25)):
        for a_c in (1.0, 1.5, 2.0):
            key = {"rpim.alpha_s": size} if rule == "radius" else {"rpim.support": "nearest", "rpim.n_support": size}
            runs.append(("tune", f"consistent gauss 2x2, {rule} {size:g}, a_c {a_c:g}", {**base, **key, "rpim.alpha_c": a_c},
                         1, [2673]))
    for edge in (1, 3):
        runs.append(("edges", f"consistent gauss 2x2, edge order {edge}", {**base, "quadrature.edge_order": edge}, 1,
                     [2673]))
    return runs


def cantilever(nodes, changes, per_spacing):
    """The cantilever case dict on the node grid of `nodes` with the changes."""
    with open(os.path.join(ROOT, "cases", "cantilever.toml"), "rb") as f:
        data = tomllib.load(f)
    nx, ny = GRIDS[nodes]
    cells = [max(1, round((nx - 1) / per_spacing)), max(1, round((ny - 1) / per_spacing))]
    return variant(data, **{"nodes.n": [nx, ny], "quadrature": {"cells": cells, "edge_order": 2}, "output.vtk": False,
                            **copy.deepcopy(BASE_RPIM), **changes})


# every run starts from these (the case file's own settings may change; the study's rows must not)
BASE_RPIM = {"rpim": {"basis": "multiquadric", "alpha_c": 2.0, "q": 1.03, "polynomial": "linear", "support": "radius",
                      "alpha_s": 2.5, "n_support": 9},
             "solver": {"ksp_type": "cg", "pc_type": "gamg", "rtol": 1e-12}}


def run_case(data, workdir):
    """Run a case dict in this process; returns (results dict, pipeline seconds)."""
    from rpim_par import driver
    from rpim_par.io.case import load_case
    from rpim_par.parallel import solver

    path = os.path.join(workdir, "case.toml")
    with open(path, "w") as f:
        f.write(dumps(data))
    case = load_case(path)
    solver.configure_options(case.solver, mixed=case.formulation.solve == "mixed")
    t0 = time.perf_counter()
    res = driver.run(case, output_dir=os.path.join(workdir, "out"))
    return res, time.perf_counter() - t0


DEFAULT = "consistent gauss 2x2, radius 2"  # the settings of cases/cantilever.toml
FIELDS = ["group", "label", "case", "nodes", "quadrature_points", "evaluation_points", "nonzeros", "iterations",
          "seconds", "error_displacement", "error_stress", "force", "force_error"]


def study(only, out_csv):
    from rpim_par.parallel.petsc import init

    init()
    rows = []
    with tempfile.TemporaryDirectory() as work:
        for group, label, changes, per_spacing, counts in families():
            if only and group not in only:
                continue
            for n in counts:
                res, seconds = run_case(cantilever(n, changes, per_spacing), work)
                rows.append(_row(group, label, "cantilever", res, seconds))
                _show(rows[-1])
        if not only or "indentation" in only:
            for label, changes in indentation_variants():
                res, seconds = run_case(_indentation(changes), work)
                row = _row("indentation", label, "indentation_projected", res, seconds)
                row["force"] = -float(res["reactions"]["contact"][1])
                row["force_error"] = abs(row["force"] - FORCE_CONVERGED) / FORCE_CONVERGED
                rows.append(row)
                _show(rows[-1])
    old = [r for r in _read(out_csv) if only and r["group"] not in only]
    with open(out_csv, "w", newline="") as f:
        w = csv.DictWriter(f, FIELDS)
        w.writeheader()
        w.writerows(old + rows)
    print("wrote", out_csv)


def indentation_variants():
    """The locking-free indentation case under the schemes (its own cells: smoothing
    cells refined to the local spacing)."""
    return [
        ("smoothed, refine_to 1 (the case)", {}),
        ("smoothed, refine_to 0.5", {"quadrature.refine_to": 0.5, "quadrature.edge_order": 1}),
        ("consistent gauss 2x2, refine_to 1", {"quadrature.scheme": "consistent_gauss", "quadrature.order": 2}),
        ("consistent gauss 2x2, refine_to 1, edge order 2", {"quadrature.scheme": "consistent_gauss",
                                                             "quadrature.order": 2, "quadrature.edge_order": 2}),
        ("consistent gauss 3x3, refine_to 2", {"quadrature.scheme": "consistent_gauss", "quadrature.order": 3,
                                               "quadrature.refine_to": 2.0, "formulation.refine_to": 2.0}),
    ]


def _indentation(changes):
    with open(os.path.join(ROOT, "cases", "indentation_projected.toml"), "rb") as f:
        data = tomllib.load(f)
    return variant(data, **{"output.vtk": False, **changes})


def _row(group, label, case, res, seconds):
    return {"group": group, "label": label, "case": case, "nodes": res["n_nodes"],
            "quadrature_points": res.get("n_quadrature_points", ""), "evaluation_points": res.get("n_evaluation_points", ""),
            "nonzeros": res.get("nonzeros", ""), "iterations": res.get("iterations", ""), "seconds": f"{seconds:.3f}",
            "error_displacement": res.get("error_displacement", ""), "error_stress": res.get("error_stress", ""),
            "force": "", "force_error": ""}


def _show(r):
    err = (f"u {float(r['error_displacement']):.2e}  stress {float(r['error_stress']):.2e}"
           if r["error_displacement"] != "" else f"force {r['force']:.6f} N (error {r['force_error']:.2e})")
    print(f"{r['label'][:52]:52s} {r['nodes']:>7}  {err}  {float(r['seconds']):7.2f} s", flush=True)


def _read(path):
    if not os.path.exists(path):
        return []
    with open(path) as f:
        return list(csv.DictReader(f))


def rates(rows):
    """{family label: displacement rate between the smallest and the largest node count}."""
    out = {}
    for label in dict.fromkeys(r["label"] for r in rows if r["group"] in ("family", "candidates")):
        pts = sorted((int(r["nodes"]), float(r["error_displacement"])) for r in rows if r["label"] == label)
        if len(pts) >= 2:
            (n0, e0), (n1, e1) = pts[0], pts[-1]
            out[label] = -np.log(e1 / e0) / np.log(np.sqrt(n1 / n0))
    return out


def plot(rows, png):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(13, 5.2))
    rate = rates(rows)
    for ax, key, name in ((axes[0], "error_displacement", "displacement"), (axes[1], "error_stress", "stress")):
        labels = list(dict.fromkeys(r["label"] for r in rows if r["group"] in ("family", "candidates")))
        colours = plt.get_cmap("tab20")(np.linspace(0, 1, max(len(labels), 2)))
        for i, label in enumerate(labels):
            pts = sorted((float(r["seconds"]), float(r[key]), int(r["nodes"])) for r in rows if r["label"] == label)
            t, e, _ = zip(*pts)
            style = "--" if label.startswith("gauss") else ("-." if label.startswith("smoothed") else "-")
            ax.loglog(t, e, style, marker="os^vD"[i % 5], color=colours[i],
                      lw=2.5 if label == DEFAULT else 1.2, label=f"{label} (rate {rate.get(label, float('nan')):.2f})"
                      if key == "error_displacement" else label)
        others = [r for r in rows if r["group"] in ("basis", "support", "gauss", "edges", "tune")]
        if others:
            ax.loglog([float(r["seconds"]) for r in others], [float(r[key]) for r in others], "x", color="grey",
                      label="one-factor variants at 2,673 nodes")
        ax.loglog([FORTRAN["seconds"]], [FORTRAN[key]], "k*", markersize=14,
                  label="serial Fortran 90 RPIM, Gauss 4x4, 2,673 nodes (issue #13)")
        target = 1.5e-4 if key == "error_displacement" else 5e-3
        ax.axhline(target, color="red", lw=0.8, ls=":")
        ax.text(ax.get_xlim()[0] * 1.1, target * 1.1, f"target {target:g} at 2,673 nodes", color="red", fontsize=8)
        ax.set_xlabel("solve pipeline time, 1 rank (s)")
        ax.set_ylabel(f"relative nodal {name} error")
        ax.set_title(f"jittered cantilever: {name} error against time (697, 2,673, 10,465 nodes)", fontsize=10)
        ax.grid(True, which="both", alpha=0.3)
    axes[0].legend(fontsize=7)
    axes[1].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(png, dpi=120)
    print("wrote", png)


def wall_time(repeats=3):
    """The issue's whole-process target: `cases/cantilever.toml` on 2,673 nodes (81 x 33,
    cells scaled with it) through `mpiexec -n 2 python -m rpim_par`, best of `repeats`
    (start-up, imports, output included)."""
    import subprocess

    with open(os.path.join(ROOT, "cases", "cantilever.toml"), "rb") as f:
        data = tomllib.load(f)
    data = variant(data, **{"nodes.n": [81, 33], "quadrature.cells": [80, 32]})
    mpiexec = os.path.join(os.path.dirname(sys.executable), "mpiexec")
    best, text = None, ""
    with tempfile.TemporaryDirectory() as work:
        path = os.path.join(work, "cantilever_2673.toml")
        with open(path, "w") as f:
            f.write(dumps(data))
        for _ in range(repeats):
            t0 = time.perf_counter()
            env = {k: v for k, v in os.environ.items() if k != "RPIM_PAR_KERNEL"}
            if USER_KERNEL is not None:
                env["RPIM_PAR_KERNEL"] = USER_KERNEL
            proc = subprocess.run([mpiexec, "-n", "2", sys.executable, "-m", "rpim_par", path, "--output",
                                   os.path.join(work, "out")], capture_output=True, text=True, cwd=ROOT, env=env)
            seconds = time.perf_counter() - t0
            if proc.returncode:
                sys.exit(proc.stderr)
            if best is None or seconds < best:
                best, text = seconds, proc.stdout
    print(text)
    print(f"whole process, 2 ranks, 2,673 nodes: best of {repeats} {best:.2f} s "
          f"({FORTRAN['seconds'] / best:.1f}x faster than the Fortran code's {FORTRAN['seconds']} s)")


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--only", nargs="*", help="groups to (re)run: family candidates basis support tune gauss edges indentation")
    ap.add_argument("--plot-only", action="store_true")
    ap.add_argument("--wall", action="store_true", help="only the whole-process time of the shipped cantilever "
                    "case on 2,673 nodes, 2 ranks")
    args = ap.parse_args()
    if args.wall:
        return wall_time()
    os.makedirs(RESULTS, exist_ok=True)
    if not args.plot_only:
        study(set(args.only or []), CSV)
    rows = _read(CSV)
    for label, r in rates(rows).items():
        print(f"rate {r:5.2f}  {label}")
    plot(rows, CSV.replace(".csv", ".png"))


if __name__ == "__main__":
    main()
