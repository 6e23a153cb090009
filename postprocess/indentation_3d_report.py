"""Pictures of the 3D indentation (cases/indentation_3d.toml) from its HDF5 output.

    .venv/bin/python postprocess/indentation_3d_report.py output/indentation_3d/indentation_3d.h5 \
        --axisymmetric output/indentation_projected/indentation_projected.h5 \
        --out postprocess/results/indentation_3d

writes <out>/indentation_3d.png:
  left, middle: von Mises stress on the deformed symmetry planes y = 0 (the x-z plane
    through the punch axis, the section of the 80 mm width the paper scanned) and
    x = 0 (the y-z plane, the 70 mm depth), nodes of the plane triangulated in 2D;
  right: the deformed outline of the top face in the plane y = 0 (and x = 0), next to
    the axisymmetric model's top surface (r = x) when --axisymmetric is given, with
    the largest vertical difference between the 3D and axisymmetric outlines.
and prints the full block's punch force (reaction_full_contact, else 4 x the quarter's).
Only matplotlib and h5py: no display and no VTK needed.
"""

import argparse
import os

import h5py
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import matplotlib.tri as mtri  # noqa: E402
import numpy as np  # noqa: E402


def read(path):
    """(coordinates, displacement, von Mises, results attrs) of a result file."""
    with h5py.File(path, "r") as f:
        return (np.array(f["nodes/coordinates"]), np.array(f["fields/displacement"]),
                np.array(f["fields/von_mises"]), dict(f["results"].attrs))


def plane(x, axis, value, tol):
    """Ids of the nodes on the plane x[:, axis] = value."""
    return np.flatnonzero(np.abs(x[:, axis] - value) <= tol)


def top_outline(x, u, axis_across, top, tol):
    """(horizontal coordinate, deformed height) of the top-face nodes on the symmetry
    plane normal to axis_across (= 0), sorted, deformed positions."""
    ids = np.flatnonzero((np.abs(x[:, axis_across]) <= tol) & (np.abs(x[:, -1] - top) <= tol))
    along = 1 - axis_across
    p = x[ids] + u[ids]
    order = np.argsort(p[:, along])
    return p[order, along], p[order, -1]


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("h5")
    ap.add_argument("--axisymmetric", help="HDF5 of an axisymmetric run of the same indentation, for the outline")
    ap.add_argument("--out", default=os.path.join("postprocess", "results", "indentation_3d"))
    args = ap.parse_args()
    x, u, vm, attrs = read(args.h5)
    if x.shape[1] != 3:
        raise SystemExit(f"{args.h5}: not a 3D result (coordinates have {x.shape[1]} columns)")
    full = attrs.get("reaction_full_contact")
    force = -float(full[-1]) if full is not None else -4.0 * float(attrs["reaction_contact"][-1])
    print(f"{attrs['case']}: {int(attrs['n_nodes'])} nodes, full-block punch force {force:.4f} N "
          f"(the quarter's {-float(attrs['reaction_contact'][-1]):.4f} N)")
    tol = 1e-6 * float(np.ptp(x, axis=0).max())
    top = float(x[:, -1].max())
    os.makedirs(args.out, exist_ok=True)
    fig, axes = plt.subplots(1, 3, figsize=(15, 5.2))
    vmax = float(np.percentile(vm, 99.5))
    for ax, (axis, label) in zip(axes[:2], ((1, "y = 0 (x-z plane)"), (0, "x = 0 (y-z plane)"))):
        ids = plane(x, axis, 0.0, tol)
        keep = [a for a in range(3) if a != axis]
        p = x[ids][:, keep] + u[ids][:, keep]
        tri = mtri.Triangulation(*(x[ids][:, keep].T))  # triangles of the reference plane, drawn deformed
        tri = mtri.Triangulation(p[:, 0], p[:, 1], tri.triangles)
        cs = ax.tripcolor(tri, np.minimum(vm[ids], vmax), shading="gouraud", cmap="viridis")
        ax.set_aspect("equal")
        ax.set_title(f"von Mises (MPa) on {label}, deformed")
        ax.set_xlabel("xyz"[keep[0]] + " (mm)")
        ax.set_ylabel("z (mm)")
        fig.colorbar(cs, ax=ax, shrink=0.8)
    ax = axes[2]
    for axis_across, style, name in ((1, "-", "3D, y = 0 (across the 80 mm width)"),
                                     (0, "--", "3D, x = 0 (across the 70 mm depth)")):
        h, z = top_outline(x, u, axis_across, top, tol)
        ax.plot(h, z, style, label=name)
    title = "deformed top surface"
    if args.axisymmetric:
        xa, ua, _, aa = read(args.axisymmetric)
        ids = np.flatnonzero(np.abs(xa[:, 1] - xa[:, 1].max()) <= tol)
        p = xa[ids] + ua[ids]
        order = np.argsort(p[:, 0])
        ax.plot(p[order, 0], p[order, 1], ":", lw=2, label=f"axisymmetric ({aa['case']})")
        h, z = top_outline(x, u, 1, top, tol)
        za = np.interp(h, p[order, 0], p[order, 1])
        dev = np.max(np.abs(z - za))
        title += f"\nlargest 3D (y = 0) - axisymmetric difference {dev:.2f} mm"
        print(f"largest vertical difference of the top outline, 3D (y = 0) vs axisymmetric: {dev:.3f} mm")
    ax.set_title(title, fontsize=9)
    ax.set_xlabel("distance from the punch axis (mm)")
    ax.set_ylabel("z (mm)")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    fig.suptitle(f"{attrs['case']}: {int(attrs['n_nodes'])} nodes, nu = {float(attrs['nu'])}, "
                 f"full-block force {force:.3f} N")
    fig.tight_layout()
    png = os.path.join(args.out, f"{attrs['case']}.png")
    fig.savefig(png, dpi=110)
    print("wrote", png)


if __name__ == "__main__":
    main()
