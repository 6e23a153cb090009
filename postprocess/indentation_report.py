"""Report of an indentation run: outline and field PNGs and a Markdown table.

    .venv/bin/python postprocess/indentation_report.py output/indentation/indentation.h5 \
        [--convergence postprocess/results/indentation_convergence.csv] [--out DIR]

Writes to DIR (default: <run dir>/report):
  outline.png  undeformed and deformed outline of the full section (mirrored about the axis)
  field.png    von Mises stress on the deformed full section
  report.md    punch force next to the paper's simulated 2.45 N, the measured 2.71 N and
               Sneddon's half-space value, plus the node-convergence table if given
"""

import argparse
import csv
import os

import h5py
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import matplotlib.tri as mtri  # noqa: E402
import numpy as np  # noqa: E402

PAPER_SIMULATED_N = 2.45
MEASURED_N = 2.71


def sneddon_force(a, E, delta, nu):
    """Rigid flat punch on an elastic half-space: F = 2 a E delta / (1 - nu^2)."""
    return 2.0 * a * E * delta / (1.0 - nu * nu)


def outline(coords):
    """Boundary node ids of the section without the axis: bottom, outer side, top."""
    r, z = coords[:, 0], coords[:, 1]
    tol = 1e-9 * np.ptp(coords)
    bottom = np.flatnonzero(np.abs(z - z.min()) < tol)
    right = np.flatnonzero(np.abs(r - r.max()) < tol)
    top = np.flatnonzero(np.abs(z - z.max()) < tol)
    left = np.flatnonzero(np.abs(r - r.min()) < tol)
    del left  # the axis: the two mirrored halves meet there
    return np.concatenate([bottom[np.argsort(r[bottom])], right[np.argsort(z[right])],
                           top[np.argsort(-r[top])]])


def read_run(path):
    with h5py.File(path, "r") as f:
        run = {
            "coords": np.array(f["nodes/coordinates"]),
            "u": np.array(f["fields/displacement"]),
            "von_mises": np.array(f["fields/von_mises"]),
            "attrs": dict(f["results"].attrs),
        }
    return run


def plot_outline(run, path):
    c, u = run["coords"], run["u"]
    ids = outline(c)
    fig, ax = plt.subplots(figsize=(6, 6))
    for sign in (1.0, -1.0):
        m = np.array([sign, 1.0])
        ax.plot(*(c[ids] * m).T, color="0.6", lw=1, label="undeformed" if sign > 0 else None)
        ax.plot(*((c[ids] + u[ids]) * m).T, color="C0", lw=1.5, label="deformed" if sign > 0 else None)
    ax.set_aspect("equal")
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("z (mm)")
    ax.set_title("Outline of the section (mirrored about the axis)")
    ax.legend(loc="lower center")
    fig.savefig(path, dpi=120, bbox_inches="tight")
    plt.close(fig)


def plot_field(run, path):
    c, u, vm = run["coords"], run["u"], run["von_mises"] * 1e3  # MPa -> kPa
    tri = mtri.Triangulation(c[:, 0], c[:, 1]).triangles
    d = c + u
    fig, ax = plt.subplots(figsize=(6.5, 6))
    levels = np.linspace(0.0, np.percentile(vm, 99), 30)
    for sign in (1.0, -1.0):
        t = mtri.Triangulation(sign * d[:, 0], d[:, 1], tri)
        cs = ax.tricontourf(t, vm, levels=levels, cmap="viridis", extend="max")
    fig.colorbar(cs, ax=ax, label="von Mises stress (kPa), clipped at the 99th percentile")
    ax.set_aspect("equal")
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("z (mm)")
    ax.set_title("Deformed section, von Mises stress")
    fig.savefig(path, dpi=120, bbox_inches="tight")
    plt.close(fig)


def table(run, convergence_rows, a=5.0, delta=10.0):
    attrs = run["attrs"]
    force = -float(attrs["reaction_contact"][1])
    E = float(attrs["E"]) if "E" in attrs else 6.96e-3
    nu = float(attrs["nu"]) if "nu" in attrs else 0.4999
    snd = sneddon_force(a, E, delta, nu)
    lines = [
        f"# Indentation report: {attrs['case']}",
        "",
        f"{int(attrs['n_nodes'])} nodes, {int(attrs['n_ranks'])} rank(s), "
        f"solver {attrs['ksp_type']} + {attrs['pc_type']}, {int(attrs['iterations'])} iterations.",
        "",
        "| quantity | force (N) | this run / it |",
        "| --- | ---: | ---: |",
        f"| this run (punch force) | {force:.4f} | 1 |",
        f"| paper, simulated (RPIM) | {PAPER_SIMULATED_N:.2f} | {force / PAPER_SIMULATED_N:.3f} |",
        f"| paper, measured | {MEASURED_N:.2f} | {force / MEASURED_N:.3f} |",
        f"| Sneddon, half-space, nu = {nu:g} | {snd:.4f} | {force / snd:.3f} |",
        "",
    ]
    if convergence_rows:
        lines += ["## Node convergence of the punch force", "",
                  "| nodes | nu | force (N) | Sneddon (N) | iterations | wall (s) |",
                  "| ---: | ---: | ---: | ---: | ---: | ---: |"]
        for row in convergence_rows:
            n_nu = float(row["nu"])
            lines.append(f"| {row['nodes']} | {n_nu:g} | {float(row['force_N']):.4f} | "
                         f"{sneddon_force(a, E, delta, n_nu):.4f} | {row['iterations']} | {row['wall_s']} |")
        lines.append("")
    return "\n".join(lines)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("run", help="HDF5 result file of an indentation run")
    ap.add_argument("--convergence", help="CSV from postprocess/indentation_convergence.py")
    ap.add_argument("--out", help="output directory (default: <run dir>/report)")
    args = ap.parse_args(argv)
    run = read_run(args.run)
    out = args.out or os.path.join(os.path.dirname(os.path.abspath(args.run)), "report")
    os.makedirs(out, exist_ok=True)
    rows = []
    if args.convergence:
        with open(args.convergence) as f:
            rows = list(csv.DictReader(f))
    plot_outline(run, os.path.join(out, "outline.png"))
    plot_field(run, os.path.join(out, "field.png"))
    with open(os.path.join(out, "report.md"), "w") as f:
        f.write(table(run, rows))
    for name in ("outline.png", "field.png", "report.md"):
        print(f"wrote {os.path.join(out, name)}")


if __name__ == "__main__":
    main()
