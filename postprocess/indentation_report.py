"""Report of an indentation run: outline and field PNGs and a Markdown table.

    .venv/bin/python postprocess/indentation_report.py output/indentation/indentation.h5 \
        [--compare output/indentation_projected/indentation_projected.h5] \
        [--convergence A.csv B.csv ...] [--out DIR]

Writes to DIR (default: <run dir>/report):
  outline.png      undeformed and deformed outline of the full section (mirrored about the
                   axis), of each run
  field.png        von Mises stress and mean stress on the deformed full section, one
                   column per run (side by side with --compare)
  convergence.png  punch force against the node count, one line per CSV series, with
                   Sneddon, the paper's 2.45 N and the measured 2.71 N
  report.md        punch force next to those references, and the convergence tables
finite-strain runs (HDF5 with /steps) also get:
  force_displacement.csv  punch displacement (mm) and force (N) per load step, per run
  force_displacement.png  the curves, with the linear model's line (a run without steps
                   among the runs), the paper's 2.45 N and the measured 2.71 N at 10 mm
  and in report.md the force every 1 mm and the largest outline deviation between a
  finite-strain and a linear run on the same nodes (the paper: 1.71 mm)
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
        stress = np.array(f["fields/stress"])
        run = {
            "coords": np.array(f["nodes/coordinates"]),
            "u": np.array(f["fields/displacement"]),
            "von_mises": np.array(f["fields/von_mises"]),
            "mean_stress": stress[:, :3].mean(axis=1),  # (rr + zz + tt) / 3
            "attrs": dict(f["results"].attrs),
        }
        if "nodes/sets/contact" in f:  # the punch travel of the run (mm)
            run["depth"] = -float(np.mean(run["u"][np.array(f["nodes/sets/contact"]), 1]))
        if "steps" in f:
            run["steps_d"] = -np.array(f["steps/displacement"])  # punch travel (mm), positive down
            run["steps_f"] = -np.array(f["steps/reaction_contact"])[:, 1]
            run["steps_its"] = np.array(f["steps/newton_iterations"])
            if "steps/contact_axial_force" in f:  # the punch force = bonded face + contact (edge and wall)
                run["steps_f_contact"] = -np.array(f["steps/contact_axial_force"])
                run["steps_radial_contact"] = np.array(f["steps/contact_radial_force"])
                run["steps_f"] = run["steps_f"] + run["steps_f_contact"]
    a = run["attrs"]
    law = "neo-Hookean, " if a.get("law") == "neo_hookean" else ""
    run["label"] = f"{a['case']} ({law}{a.get('formulation', 'displacement')}, {int(a['n_nodes'])} nodes)"
    return run


def plot_force_displacement(runs, path, csv_path, delta=10.0):
    """Force against punch travel of the finite-strain runs; linear runs as lines."""
    fig, ax = plt.subplots(figsize=(7, 4.5))
    rows = []
    for k, run in enumerate(runs):
        if "steps_d" in run:
            d, f = np.concatenate([[0.0], run["steps_d"]]), np.concatenate([[0.0], run["steps_f"]])
            ax.plot(d, f, "o-", ms=3, color=f"C{k}", label=run["label"])
            rows += [(run["label"], di, fi) for di, fi in zip(d, f)]
        else:
            f10 = -float(run["attrs"]["reaction_contact"][1])
            ax.plot([0.0, delta], [0.0, f10], "--", color=f"C{k}", label=f"{run['label']}, linear")
    ax.plot([delta], [PAPER_SIMULATED_N], "ks", label=f"paper, RPIM {PAPER_SIMULATED_N} N")
    ax.plot([delta], [MEASURED_N], "k^", label=f"paper, measured {MEASURED_N} N")
    ax.set_xlabel("punch displacement (mm)")
    ax.set_ylabel("punch force (N)")
    ax.legend(fontsize=7, loc="upper left")
    fig.savefig(path, dpi=120, bbox_inches="tight")
    plt.close(fig)
    with open(csv_path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["run", "displacement_mm", "force_N"])
        w.writerows((r, f"{d:.6g}", f"{f:.8g}") for r, d, f in rows)


def outline_deviation(a, b):
    """Largest distance (mm) between the deformed outlines of a finite-strain run a and a
    linear run b on the same nodes, b scaled to a's punch travel (linear: proportional)."""
    if a["coords"].shape != b["coords"].shape or not np.allclose(a["coords"], b["coords"]):
        return None
    ids = outline(a["coords"])
    scale = a.get("depth", 1.0) / b.get("depth", 1.0)
    return float(np.max(np.linalg.norm(a["u"][ids] - scale * b["u"][ids], axis=1)))


def finite_strain_table(runs):
    """Markdown: the force every 1 mm of each finite-strain run and the outline deviations."""
    lines = []
    for run in runs:
        if "steps_d" not in run:
            continue
        contact = run.get("steps_f_contact")
        lines += [f"## Force against punch displacement: {run['label']}", ""]
        if contact is None:
            lines += ["| displacement (mm) | force (N) | Newton iterations since the last row |", "| ---: | ---: | ---: |"]
        else:  # the contact's axial share (the rounded edge) and its radial ring force (edge and side wall)
            lines += ["| displacement (mm) | force (N) | of it through contact (N) | radial contact force (N) | "
                      "Newton iterations since the last row |", "| ---: | ---: | ---: | ---: | ---: |"]
        its = run["attrs"].get("newton_iterations", "")
        done = 0  # Newton iterations of the steps since the last row
        for k, (d, f) in enumerate(zip(run["steps_d"], run["steps_f"])):
            done += int(run["steps_its"][k])
            if abs(d - round(d)) < 1e-9:
                share = 0.0 if contact is None or abs(contact[k]) < 5e-5 else contact[k]
                extra = "" if contact is None else f" {share:.4f} | {run['steps_radial_contact'][k]:.4f} |"
                lines.append(f"| {d:.0f} | {f:.4f} |{extra} {done} |")
                done = 0
        lines += [f"| total Newton iterations | |{'' if contact is None else ' | |'} {its} |", ""]
        for other in runs:
            if "steps_d" not in other:
                dev = outline_deviation(run, other)
                if dev is not None:
                    lines += [f"Largest outline deviation from {other['label']} (scaled to the same "
                              f"punch travel, {run.get('depth', 0.0):.2f} mm): {dev:.2f} mm "
                              "(the paper, RPIM against the measured outline: 1.71 mm).", ""]
    return "\n".join(lines)


def plot_outline(runs, path):
    fig, ax = plt.subplots(figsize=(6, 6))
    for k, run in enumerate(runs):
        c, u = run["coords"], run["u"]
        ids = outline(c)
        for sign in (1.0, -1.0):
            m = np.array([sign, 1.0])
            if k == 0:
                ax.plot(*(c[ids] * m).T, color="0.6", lw=1, label="undeformed" if sign > 0 else None)
            ax.plot(*((c[ids] + u[ids]) * m).T, color=f"C{k}", lw=1.5, ls="-" if k == 0 else "--",
                    label=run["label"] if sign > 0 else None)
    ax.set_aspect("equal")
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("z (mm)")
    ax.set_title("Outline of the section (mirrored about the axis)")
    ax.legend(loc="lower center", fontsize=8)
    fig.savefig(path, dpi=120, bbox_inches="tight")
    plt.close(fig)


def plot_field(runs, path):
    """One column per run: von Mises (top) and mean stress (bottom), in kPa."""
    fig, axes = plt.subplots(2, len(runs), figsize=(6.5 * len(runs), 11), squeeze=False)
    vm_top = max(np.nanpercentile(r["von_mises"], 99) for r in runs) * 1e3
    for k, run in enumerate(runs):
        ms_lo, ms_hi = np.nanpercentile(run["mean_stress"] * 1e3, [1, 99])  # own range per run
        c, u = run["coords"], run["u"]
        tri = mtri.Triangulation(c[:, 0], c[:, 1]).triangles
        d = c + u
        for row, (values, levels, cmap, label) in enumerate((
                (run["von_mises"] * 1e3, np.linspace(0.0, vm_top, 30), "viridis", "von Mises stress (kPa)"),
                (run["mean_stress"] * 1e3, np.linspace(ms_lo, ms_hi, 30), "coolwarm", "mean stress (kPa)"))):
            ax = axes[row, k]
            bad = ~np.isfinite(values)  # e.g. nodes where the nodal F of a finite-strain run inverted
            mask = bad[tri].any(axis=1)
            for sign in (1.0, -1.0):
                t = mtri.Triangulation(sign * d[:, 0], d[:, 1], tri, mask=mask)
                cs = ax.tricontourf(t, np.where(bad, 0.0, values), levels=levels, cmap=cmap, extend="both")
            fig.colorbar(cs, ax=ax, label=label + ", 1-99% range")
            ax.set_aspect("equal")
            ax.set_title(run["label"], fontsize=9)
    fig.savefig(path, dpi=100, bbox_inches="tight")
    plt.close(fig)


def plot_convergence(series, path, snd):
    fig, ax = plt.subplots(figsize=(7, 4.5))
    for k, (label, rows) in enumerate(series.items()):
        for nu in sorted({float(r["nu"]) for r in rows}):
            sel = [r for r in rows if float(r["nu"]) == nu]
            n = [int(r["nodes"]) for r in sel]
            f = [float(r["force_N"]) for r in sel]
            ax.semilogx(n, f, "o-", color=f"C{k}", alpha=1.0 if nu > 0.45 else 0.5, label=f"{label}, nu = {nu:g}")
    for value, text, style in ((snd, "Sneddon, half-space", ":"), (PAPER_SIMULATED_N, "paper, RPIM", "--"),
                               (MEASURED_N, "paper, measured", "-.")):
        ax.axhline(value, color="k", ls=style, lw=0.8)
        ax.text(ax.get_xlim()[0], value, f" {text} {value:.3g} N", va="bottom", fontsize=8)
    ax.set_xlabel("nodes")
    ax.set_ylabel("punch force (N)")
    ax.legend(fontsize=7, loc="center right")
    fig.savefig(path, dpi=120, bbox_inches="tight")
    plt.close(fig)


def implied_modulus(runs, forces, delta):
    """Markdown lines: for each run that reached the punch travel delta, the Young's modulus
    that would give the measured force there.  At a fixed nu the force is proportional to
    E (linear and neo-Hookean alike, prescribed displacements; tests/test_finite_strain.py),
    so it is E * MEASURED_N / F."""
    lines = []
    for r, f in zip(runs, forces):
        a_ = r["attrs"]
        if "E" not in a_ or abs(r.get("depth", 0.0) - delta) > 1e-6 or f <= 0.0:
            continue
        E, nu = float(a_["E"]), float(a_["nu"])
        implied = E * MEASURED_N / f
        lines.append(f"{r['label']}: the measured {MEASURED_N} N at {delta:g} mm needs E = {1e3 * implied:.1f} kPa "
                     f"(shear modulus {1e3 * implied / (2.0 * (1.0 + nu)):.2f} kPa) at nu = {nu:g}, against the "
                     f"case's {1e3 * E:.2f} kPa: the force is proportional to E at a fixed nu.")
    return lines + [""] if lines else []


def table(runs, series, a=5.0, delta=10.0):
    attrs = runs[0]["attrs"]
    E = float(attrs["E"]) if "E" in attrs else 6.96e-3
    nu = float(attrs["nu"]) if "nu" in attrs else 0.4999
    snd = sneddon_force(a, E, delta, nu)
    lines = [f"# Indentation report: {', '.join(r['label'] for r in runs)}", ""]
    lines += ["| quantity | force (N) |" + "".join(f" {r['label']} / it |" for r in runs),
              "| --- | ---: |" + " ---: |" * len(runs)]
    forces = [float(r["steps_f"][-1]) if "steps_f_contact" in r else -float(r["attrs"]["reaction_contact"][1])
              for r in runs]  # with contact: the bonded face's and the contact's share of the last step
    for r, f in zip(runs, forces):
        a_ = r["attrs"]
        lines.append(f"| {r['label']}: punch force ({a_['ksp_type']} + {a_['pc_type']}, "
                     f"{int(a_['iterations'])} iterations) | {f:.4f} |" + " |" * len(runs))
    for value, text in ((PAPER_SIMULATED_N, "paper, simulated (RPIM)"), (MEASURED_N, "paper, measured"),
                        (snd, f"Sneddon, half-space, nu = {nu:g}")):
        lines.append(f"| {text} | {value:.4f} |" + "".join(f" {f / value:.3f} |" for f in forces))
    lines.append("")
    lines += implied_modulus(runs, forces, delta)
    for label, rows in series.items():
        lines += [f"## Node convergence of the punch force: {label}", "",
                  "| nodes | nu | force (N) | Sneddon (N) | iterations | wall (s) |",
                  "| ---: | ---: | ---: | ---: | ---: | ---: |"]
        for row in rows:
            n_nu = float(row["nu"])
            lines.append(f"| {row['nodes']} | {n_nu:g} | {float(row['force_N']):.4f} | "
                         f"{sneddon_force(a, E, delta, n_nu):.4f} | {row['iterations']} | {row['wall_s']} |")
        lines.append("")
    return "\n".join(lines), snd


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("run", help="HDF5 result file of an indentation run")
    ap.add_argument("--compare", nargs="*", default=[], help="more runs to show side by side")
    ap.add_argument("--convergence", nargs="*", default=[], help="CSVs from postprocess/indentation_convergence.py")
    ap.add_argument("--out", help="output directory (default: <run dir>/report)")
    args = ap.parse_args(argv)
    runs = [read_run(p) for p in [args.run] + args.compare]
    out = args.out or os.path.join(os.path.dirname(os.path.abspath(args.run)), "report")
    os.makedirs(out, exist_ok=True)
    series = {}
    for path in args.convergence:
        with open(path) as f:
            rows = list(csv.DictReader(f))
        label = rows[0].get("run") or os.path.basename(path) if rows else os.path.basename(path)
        series[label] = rows
    text, snd = table(runs, series)
    names = ["outline.png", "field.png", "report.md"]
    plot_outline(runs, os.path.join(out, "outline.png"))
    plot_field(runs, os.path.join(out, "field.png"))
    if series:
        plot_convergence(series, os.path.join(out, "convergence.png"), snd)
        names.append("convergence.png")
    if any("steps_d" in r for r in runs):
        plot_force_displacement(runs, os.path.join(out, "force_displacement.png"),
                                os.path.join(out, "force_displacement.csv"))
        names += ["force_displacement.png", "force_displacement.csv"]
        text += "\n" + finite_strain_table(runs)
    with open(os.path.join(out, "report.md"), "w") as f:
        f.write(text)
    for name in names:
        print(f"wrote {os.path.join(out, name)}")


if __name__ == "__main__":
    main()
