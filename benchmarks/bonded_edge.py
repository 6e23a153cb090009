"""Why the bonded punch without side-wall contact has no force at 10 mm (issue #11).

Runs cases/indentation_neohookean.toml (bonded face, no contact) and
cases/indentation_neohookean_contact.toml (the same with the side wall) at node
refinement levels (the quadtree's h0 and slope halved together) to a punch travel,
on 2 ranks, and prints per level:

- the travel reached (the last converged load step) and the force every mm;
- the rotation of the free surface's first segment, from the bonded edge node
  (r = 5, z = 80) to the nearest free top node, in the deformed state (degrees from
  the +r direction: 0 flat, 90 lying on the punch's side wall, 180 folded back onto the
  face).  At a singular corner this grows as the spacing shrinks;
- the smallest deformed radius of the free top nodes above the punch face
  (below 5 mm: inside the punch).

    .venv/bin/python benchmarks/bonded_edge.py                          # both cases, 3 levels, 4 mm
    .venv/bin/python benchmarks/bonded_edge.py --cases indentation_neohookean --travel 10 --steps 20 --picture none
    .venv/bin/python benchmarks/bonded_edge.py --cases indentation_neohookean

Results are appended to benchmarks/results/bonded_edge.csv (one row per run); the
deformed top surface near the edge, one panel per case and travel, one line per level,
is drawn in benchmarks/results/bonded_edge.png (the committed picture is of the default
run: --picture none keeps it when another set of runs is made).
"""

import argparse
import os
import subprocess
import sys
import tempfile
import time
import tomllib

import h5py
import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)

from rpim_par.io.case_writer import dumps  # noqa: E402
from results_csv import append_rows  # noqa: E402 (benchmarks/results_csv.py)

RESULTS = os.path.join(ROOT, "benchmarks", "results", "bonded_edge.csv")
PICTURE = os.path.join(ROOT, "benchmarks", "results", "bonded_edge.png")
EDGE = np.array([5.0, 80.0])


def case_data(name, h0, slope, travel, steps):
    with open(os.path.join(ROOT, "cases", name + ".toml"), "rb") as f:
        data = tomllib.load(f)
    data["nodes"]["h0"], data["nodes"]["slope"] = h0, slope
    for bc in data["displacement"]:
        if bc["set"] == "contact":
            bc["uy"] = -travel
    if "contact" in data:
        data["contact"]["travel"] = -travel
    data["nonlinear"]["steps"] = steps
    data["output"] = {"vtk": False}
    return data


def top_surface(h5):
    """Deformed positions (n, 2) of the top face's nodes in the order of their initial
    radius, and those initial radii (n,)."""
    with h5py.File(h5, "r") as f:
        x = np.array(f["nodes/coordinates"])
        u = np.array(f["fields/displacement"])
    top = np.where(np.abs(x[:, 1] - EDGE[1]) < 1e-9)[0]
    top = top[np.argsort(x[top, 0])]
    return (x + u)[top], x[top, 0]


def edge_metrics(p, r0):
    """(rotation of the first free surface segment (degrees), smallest deformed radius of
    the free top nodes above the punch face (mm)) of the top surface p (n, 2), initial
    radii r0 (n,) ascending (top_surface)."""
    edge = int(np.argmin(np.abs(r0 - EDGE[0])))
    free = np.arange(len(r0)) > edge  # the free surface beyond the bonded edge node
    d = p[edge + 1] - p[edge]
    above = free & (p[:, 1] > p[edge, 1])
    r_min = float(p[above, 0].min()) if above.any() else float("nan")
    return float(np.degrees(np.arctan2(d[1], d[0]))), r_min


def run(name, h0, slope, travel, steps, tmp):
    path = os.path.join(tmp, f"{name}_{h0}.toml")
    with open(path, "w") as f:
        f.write(dumps(case_data(name, h0, slope, travel, steps)))
    out = os.path.join(tmp, f"o_{name}_{h0}")
    start = time.perf_counter()
    proc = subprocess.run(["mpiexec", "-n", "2", sys.executable, "-m", "rpim_par", path, "--output", out, "--quiet"],
                          cwd=ROOT, capture_output=True, text=True)
    seconds = time.perf_counter() - start
    h5 = os.path.join(out, name + ".h5")
    if not os.path.exists(h5):
        raise SystemExit(f"{name} h0 {h0}: no output (exit {proc.returncode}): {proc.stderr.strip()}")
    with h5py.File(h5, "r") as f:
        st = f["steps"]
        travel_per_step = -np.array(st["displacement"])
        force = -np.array(st["reaction_contact"])[:, 1]
        if "contact_axial_force" in st:
            force = force - np.array(st["contact_axial_force"])
        n_nodes = len(f["nodes/coordinates"])
        newton = int(np.sum(st["newton_iterations"]))
    surface, r0 = top_surface(h5)
    rotation, r_min = edge_metrics(surface, r0)
    per_mm = {mm: float(np.interp(mm, travel_per_step, force)) for mm in range(1, int(travel_per_step[-1]) + 1)}
    return {"case": name, "h0": h0, "slope": slope, "nodes": n_nodes, "travel_asked": travel,
            "travel_reached": float(travel_per_step[-1]), "exit": proc.returncode, "newton": newton,
            "steps": len(force), "rotation_deg": rotation, "r_min_above_face": r_min,
            "force_at_reached": float(force[-1]), "seconds": seconds,
            "force_per_mm": " ".join(f"{per_mm[k]:.4f}" for k in sorted(per_mm))}, surface


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--cases", nargs="+", default=["indentation_neohookean", "indentation_neohookean_contact"])
    ap.add_argument("--levels", nargs="+", default=["0.5 0.1", "0.25 0.05", "0.125 0.025"],
                    help="'h0 slope' pairs (mm, -)")
    ap.add_argument("--travel", type=float, default=4.0, help="punch travel (mm)")
    ap.add_argument("--steps", type=int, default=8, help="load steps")
    ap.add_argument("--picture", default=PICTURE, help="PNG of the surfaces ('none': no picture)")
    args = ap.parse_args()
    rows, surfaces = [], []
    with tempfile.TemporaryDirectory() as tmp:
        for name in args.cases:
            for level in args.levels:
                h0, slope = (float(v) for v in level.split())
                row, surface = run(name, h0, slope, args.travel, args.steps, tmp)
                rows.append(row)
                surfaces.append((row, surface))
                print(f"{name} h0 {h0}: {row['nodes']} nodes, reached {row['travel_reached']:.3f} of "
                      f"{args.travel} mm (exit {row['exit']}), force {row['force_at_reached']:.4f} N, "
                      f"first surface segment at {row['rotation_deg']:.1f} deg, smallest radius above the face "
                      f"{row['r_min_above_face']:.3f} mm, Newton {row['newton']}, {row['seconds']:.0f} s; "
                      f"force per mm {row['force_per_mm']}", flush=True)
    append_rows(RESULTS, rows)
    print("appended to", os.path.relpath(RESULTS, ROOT))
    if args.picture != "none":
        draw(surfaces, args.picture)


def draw(surfaces, path):
    """The deformed top surface near the punch edge of each run (see the docstring)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    panels = sorted({(row["case"], row["travel_reached"]) for row, _ in surfaces},
                    key=lambda p: ("contact" in p[0], -p[1]))
    fig, axes = plt.subplots(1, len(panels), figsize=(4.2 * len(panels), 4.2), squeeze=False)
    for ax, (name, travel) in zip(axes[0], panels):
        for row, p in surfaces:
            if (row["case"], row["travel_reached"]) == (name, travel):
                ax.plot(p[:, 0], p[:, 1], ".-", ms=3, lw=1,
                        label=f"{row['nodes']:,} nodes: {row['rotation_deg']:.0f} deg")
        face = EDGE[1] - travel
        ax.fill([0.0, EDGE[0], EDGE[0], 0.0], [face, face, EDGE[1] + 1.0, EDGE[1] + 1.0], color="0.85",
                zorder=0, label="punch")
        ax.set_xlim(3.0, 9.0)
        ax.set_ylim(face - 1.5, EDGE[1] + 0.5)
        ax.set_aspect("equal")
        wall = "with the side wall" if "contact" in name else "no side wall"
        ax.set_title(f"{wall}, {travel:.2f} mm")
        ax.set_xlabel("r (mm)")
        ax.legend(fontsize=7, loc="upper right")
    axes[0][0].set_ylabel("z (mm)")
    fig.suptitle("Top surface at the bonded punch edge (first segment's rotation in the legend)")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    print("drew", path)


if __name__ == "__main__":
    main()
