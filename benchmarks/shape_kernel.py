"""Shape functions per second: the numpy path of core.shape against the compiled
kernel (core.shape_kernel), side by side in one run, best of --repeat, one rank.

    .venv/bin/python benchmarks/shape_kernel.py            # the table, and the CSV
    .venv/bin/python benchmarks/shape_kernel.py --variants # also: how the kernel is called

Multiquadric (the paper's alpha_c = 2, q = 1.03), linear polynomial.  Support sets:
2D on a jittered 241 x 121 grid, at the 4 x 4 Gauss points of 60 x 30 cells: the
'radius' rule at alpha_s = 1.5 (9-19 nodes), 12 'nearest' nodes (the scaling cases),
and the 'radius' rule at alpha_s = 2.5 (the default of the case files: ~40 nodes);
3D on a jittered 31^3 grid at random points, 'radius' at alpha_s = 1.7 (~25 nodes;
numba only: the numpy path is 2D).  The two timings of a set alternate, so drift of
a shared machine hits both.  Rows go to benchmarks/results/shape_kernel.csv, where
they replace earlier rows of the same set.

--variants also times the kernel called as the numpy path batches (per support size
in blocks of core.shape.BLOCK points) and on points in their given order (lanes then
hold only runs of equal support size), to see whether grouping and BLOCK matter.
"""

import argparse
import csv
import os
import platform
import time

import numpy as np
from scipy.spatial import cKDTree

from rpim_par.core import nodes as gen
from rpim_par.core import shape
from rpim_par.core.geometry import Rectangle
from rpim_par.core.quadrature import cell_quadrature
from rpim_par.core.rbf import make_basis
from rpim_par.core.support import find_supports

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CSV = os.path.join(ROOT, "benchmarks", "results", "shape_kernel.csv")
FIELDS = ["set", "dim", "rule", "points", "mean_nodes", "numpy_points_per_s", "numba_points_per_s",
          "speedup", "repeat", "cpu", "date"]


def sets_2d():
    """(name, points, nodes, supports) of the 2D sets."""
    rect = Rectangle(0.0, 2.0, 0.0, 1.0)
    nodes = gen.jittered(rect, (241, 121), 0.3, seed=1)
    tree = cKDTree(nodes)
    points = cell_quadrature(rect, (60, 30), 4).points  # 28,800 points
    yield "2d_radius_1.5", points, nodes, find_supports(tree, points, "radius", 9, alpha_s=1.5)
    yield "2d_nearest_12", points, nodes, find_supports(tree, points, "nearest", 12)
    few = points[::4]  # the numpy path needs ~1 s per 10,000 points here
    yield "2d_radius_2.5", few, nodes, find_supports(tree, few, "radius", 9, alpha_s=2.5)


def set_3d():
    axis = np.linspace(0.0, 1.0, 31)
    grid = np.stack(np.meshgrid(axis, axis, axis, indexing="ij"), axis=-1).reshape(-1, 3)
    rng = np.random.default_rng(3)
    nodes = grid + rng.uniform(-0.3, 0.3, grid.shape) / 30
    points = rng.uniform(0.05, 0.95, (20000, 3))
    return "3d_radius_1.7", points, nodes, find_supports(cKDTree(nodes), points, "radius", 12, alpha_s=1.7)


def cpu_name():
    """The CPU model (Linux), else the machine type."""
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.machine()


def rate(run, npoints, repeat):
    """Best points/s of `repeat` calls of run()."""
    best = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        run()
        best = min(best, time.perf_counter() - t0)
    return npoints / best


def kernel_as_numpy_batches(points, nodes, sup, basis):
    """The kernel called per support size in blocks of BLOCK points (as the numpy path)."""
    compiled = shape._compiled_kernel()
    phi = np.zeros(sup.index.shape)
    grad = np.zeros(sup.index.shape + (points.shape[1],))
    for n in np.unique(sup.count):
        same = np.flatnonzero(sup.count == n)
        for start in range(0, len(same), shape.BLOCK):
            rows = same[start:start + shape.BLOCK]
            sub = type(sup)(np.ascontiguousarray(sup.index[rows, :n]), sup.count[rows], sup.radius[rows], sup.dc[rows])
            p, g = np.zeros((len(rows), n)), np.zeros((len(rows), n, points.shape[1]))
            if shape._with_kernel(compiled, points[rows], nodes, sub, basis, "linear", p, g) is not None:
                raise RuntimeError("untrusted support in the benchmark")
            phi[rows, :n] = p
            grad[rows, :n] = g


def kernel_unsorted(points, nodes, sup, basis):
    """One kernel call with the points in their given order (no grouping by size)."""
    compiled = shape._compiled_kernel()
    phi = np.zeros(sup.index.shape)
    grad = np.zeros(sup.index.shape + (points.shape[1],))
    status = np.zeros(len(points), dtype=np.int8)
    code, p1, p2 = compiled.basis_parameters(basis)
    compiled.shape_kernel(points, nodes, sup.index, sup.count, np.arange(len(points)), sup.dc, code, p1, p2,
                          compiled.DEGREE_CODES["linear"], shape.RESIDUAL_TOLERANCE, shape.UNITY_TOLERANCE,
                          shape.COINCIDENT_TOLERANCE, shape.PHI_LIMIT, phi, grad, status)


def with_path(choice, function, *args):
    os.environ[shape.KERNEL_VARIABLE] = choice
    return function(*args)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--variants", action="store_true", help="also time the ways of calling the kernel")
    args = ap.parse_args()
    basis = make_basis("multiquadric")
    rows = []
    header = f"{'set':16s} {'points':>7s} {'nodes':>6s} {'numpy pts/s':>12s} {'numba pts/s':>12s} {'speedup':>8s}"
    if args.variants:
        header += f" {'numba per size+BLOCK':>21s} {'numba unsorted':>15s}"
    print(header)
    for name, points, nodes, sup in [*sets_2d(), set_3d()]:
        dim = points.shape[1]
        call = (points, nodes, sup, basis, "linear")
        with_path("numba", shape.shape_functions, *call)  # compile, or load the cache
        numpy_rate = numba_rate = 0.0
        for _ in range(args.repeat):  # alternate the two paths
            if dim == 2:
                numpy_rate = max(numpy_rate, rate(lambda: with_path("numpy", shape.shape_functions, *call), len(points), 1))
            numba_rate = max(numba_rate, rate(lambda: with_path("numba", shape.shape_functions, *call), len(points), 1))
        line = (f"{name:16s} {len(points):7d} {sup.count.mean():6.1f} {numpy_rate if dim == 2 else float('nan'):12.0f} "
                f"{numba_rate:12.0f} {numba_rate / numpy_rate if dim == 2 else float('nan'):8.1f}")
        if args.variants:
            batched = rate(lambda: with_path("numba", kernel_as_numpy_batches, points, nodes, sup, basis), len(points), args.repeat)
            unsorted = rate(lambda: with_path("numba", kernel_unsorted, points, nodes, sup, basis), len(points), args.repeat)
            line += f" {batched:21.0f} {unsorted:15.0f}"
        print(line, flush=True)
        rows.append({
            "set": name, "dim": dim, "rule": "nearest" if "nearest" in name else "radius", "points": len(points),
            "mean_nodes": round(float(sup.count.mean()), 2),
            "numpy_points_per_s": round(numpy_rate) if dim == 2 else "",
            "numba_points_per_s": round(numba_rate),
            "speedup": round(numba_rate / numpy_rate, 2) if dim == 2 else "",
            "repeat": args.repeat, "cpu": cpu_name(),
            "date": time.strftime("%Y-%m-%d"),
        })
    os.environ.pop(shape.KERNEL_VARIABLE, None)
    kept = []
    if os.path.exists(CSV):
        with open(CSV, newline="") as f:
            names = {r["set"] for r in rows}
            kept = [r for r in csv.DictReader(f) if r["set"] not in names]
    os.makedirs(os.path.dirname(CSV), exist_ok=True)
    with open(CSV, "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=FIELDS)
        writer.writeheader()
        writer.writerows(kept + rows)
    print(f"wrote {os.path.relpath(CSV, ROOT)}")


if __name__ == "__main__":
    main()
