"""The memory a run needs, estimated from its case before anything is allocated
(rpim_par/__main__.py refuses a case that cannot fit).

Model: bytes = BYTES_PER_NONZERO * nonzeros, nonzeros = nodes * dim^2 *
COUPLING * support, `support` the typical number of nodes per support.  Both
constants come from the 10^6-node scaling run (README, "Scaling study";
cases/scaling/indentation_1000k.toml, 8-node supports, 2 ranks): 999,767 nodes,
157 M matrix nonzeros, 7.75 GiB peak memory over both ranks, i.e. about 53 bytes per
nonzero (matrix, GAMG hierarchy, assembly buffers and Python all in) and 8.3 kB per
node.  On the 697-node cantilever (radius supports of about 41 nodes) the model
gives about 800 nonzeros per node against 577 measured: an over-estimate, as it should be.
3D couples more nodes per support node (COUPLING_3D, measured on the octree block;
COUPLING_3D_DISPLACEMENT without volumetric cells) and has its own bytes per
nonzero (BYTES_PER_NONZERO_3D, from the 10^6-DOF 3D run), and an octree's nodes are
counted from its leaves (OCTREE_SURFACE_NODES).
"""

import math
import os

import numpy as np

from .kinematics import kinematics
from .octree import graded_leaves

GIB = 2.0**30
BYTES_PER_NONZERO = 7.75 * GIB / 157e6  # bytes per matrix nonzero, whole run (~53)
COUPLING = 157e6 / (2**2 * 999_767 * 8)  # coupled nodes per support node (~4.9; measured in 2D)
# 3D, projected formulation, condensed solve: b^T W^-1 b couples every node of a
# volumetric cell's supports with every other, a coupling that grows with the octree's
# depth: 17.2 at 10,174 nodes of cases/indentation_3d.toml refined (25.2 M nonzeros),
# 24.3 at 136,071 (h0, slope, h_max over 5; 1,165 nonzeros per DOF row), measured with
# the mixed solve when it condensed 2 shear moduli of the cell bulk modulus (the same
# sparsity); that run (2 ranks) peaked at 23.26 GiB over both ranks, ~52 bytes per
# nonzero, an upper bound for the condensed solve (no fieldsplit copy, no FGMRES)
COUPLING_3D_CONDENSED = 1165 * 3 / (3**2 * 16)
BYTES_PER_NONZERO_3D_CONDENSED = 23.26 * GIB / (1165 * 3 * 136_071)
# 3D mixed solve (parallel/mixed.py, nothing condensed), cases/indentation_3d.toml
# refined: the coupling grows with the octree's depth (504 nonzeros per DOF row at
# 71,403 nodes, 696 at 136,071, 853 at 231,354: the largest is taken); the bytes per
# nonzero of the default solver settings from the 136,071-node run, 284.0 M nonzeros,
# peak 6,361 + 6,424 MiB (~47 bytes: the assembly's row pieces and CSR rows, the
# matrix, fieldsplit's copy of its displacement block and the smoothed-aggregation
# hierarchy on it, FGMRES's 200 Krylov vectors).  The 231,354-node run did not fit with
# them (killed at 11.9 GB per rank, and at 12.2 GB with the sliced assembly of
# 2026-12-20; estimated 26.6 GiB) and took 19.45 GiB with
# unsmoothed aggregation on the displacement block (~35 bytes per nonzero)
COUPLING_3D_MIXED = 853 * 3 / (3**2 * 16)
BYTES_PER_NONZERO_3D_MIXED = (6_361 + 6_424) * 2**20 / 284.0e6
# displacement-only: cases/scaling_3d/punch3d_1000k.toml (2 ranks, consistent Gauss,
# nearest 16): 361,793 nodes, 763.6 M nonzeros, 19.82 GiB peak over both ranks: ~28
# bytes per nonzero all in (the matrix's 12, the assembly's row pieces and CSR
# copies, GAMG, Python and numba), coupling ~14.7 (10.4 at 27,901 nodes)
COUPLING_3D_DISPLACEMENT = 763.6e6 / (3**2 * 361_793 * 16)
BYTES_PER_NONZERO_3D = 19.82 * GIB / 763.6e6
# nodes of octree.graded_nodes per leaf cell: 1 + (the corners on the surface of the
# leaves' union) ~ 1 + OCTREE_SURFACE_NODES / leaves^(1/3).  Measured (leaves, nodes):
# the block family (1,134, 1,622), (8,456, 10,174), (65,009, 71,403), the 3D scaling
# family (132, 273), (594, 968), (3,562, 4,723), (23,855, 27,901), (338,906, 361,793):
# the constant 3.95-5.44; the largest taken (an over-estimate of 0-12%)
OCTREE_SURFACE_NODES = 5.5
RADIUS_NODES = 6.5  # nodes per support of the 'radius' rule, per alpha_s^2 (see support_size)
QUADTREE_NODES = 2.2  # nodes of nodes.quadtree per unit of the integral of dA / h^2 (_quadtree_nodes)
DIRECTIONS = 720  # polar directions of that integral


def estimate(case):
    """(nodes, bytes) the case needs, or None for node files (not estimated)."""
    nodes = node_count(case.nodes, case.geometry)
    if nodes is None:
        return None
    f = case.formulation
    solve = "displacement" if f.type == "displacement" else f.solve
    return nodes, run_bytes(nodes, support_size(case.rpim), kinematics(case.model).dim, solve)


def run_bytes(nodes, support, dim=2, solve="displacement"):
    """Estimated peak memory (bytes, all ranks together) of a run on `nodes` nodes
    with `support` nodes per support; solve: 'displacement', or the projected
    formulation's 'condensed' (3D: its volumetric cells couple more nodes) or 'mixed'."""
    if dim == 2:
        return BYTES_PER_NONZERO * nodes * dim**2 * COUPLING * support
    if solve == "condensed":
        return BYTES_PER_NONZERO_3D_CONDENSED * nodes * dim**2 * COUPLING_3D_CONDENSED * support
    if solve == "mixed":
        return BYTES_PER_NONZERO_3D_MIXED * nodes * dim**2 * COUPLING_3D_MIXED * support
    return BYTES_PER_NONZERO_3D * nodes * dim**2 * COUPLING_3D_DISPLACEMENT * support


def support_size(rpim):
    """Typical nodes per support: n_support for 'nearest'; for 'radius' at least
    n_support and about RADIUS_NODES * alpha_s^2 (median at points between the nodes of
    grid, jittered and quadtree node sets: 15, 41, 80 at alpha_s = 1.5, 2.5, 3.5)."""
    if rpim.support == "nearest":
        return rpim.n_support
    return max(rpim.n_support, RADIUS_NODES * rpim.alpha_s**2)


def machine_bytes():
    """Physical memory of this machine (bytes)."""
    return os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")


def node_count(spec, rect):
    """Nodes (float) the generator of the NodesSpec `spec` makes on the box `rect`,
    from its parameters alone (an octree: from its leaf cells); None for a node file."""
    if spec.generator in ("grid", "jittered", "graded"):
        return float(math.prod(spec.n))
    if spec.generator == "octree":
        leaves = graded_leaves(rect, spec.h0[0], spec.slope, spec.focus, spec.h_max)
        n_leaves = sum(len(lo) for lo, _ in leaves)
        return n_leaves * (1.0 + OCTREE_SURFACE_NODES / n_leaves ** (1.0 / 3.0))
    if spec.generator == "expanding":
        sides = (("left", "right"), ("bottom", "top"))
        lengths = (rect.x1 - rect.x0, rect.y1 - rect.y0)
        return math.prod(_expanding_axis(L, h, f, g, any(s in spec.toward for s in ends))
                         for L, h, f, g, ends in zip(lengths, spec.h0, spec.fine, spec.growth, sides))
    if spec.generator == "quadtree":
        return _quadtree_nodes(spec, rect)
    return None


def _expanding_axis(length, h0, fine, growth, graded):
    """Nodes of nodes.expanding_axis: spacing h0 over `fine`, then h0 growth^k (k = 1, 2, ...)."""
    if not graded:
        return max(2.0, round(length / h0) + 1.0)
    fine = min(fine, length)
    rest = length - fine
    grown = rest / h0 if growth == 1.0 else math.log1p(rest * (growth - 1.0) / (h0 * growth)) / math.log(growth)
    return fine / h0 + grown + 1.0


def _quadtree_nodes(spec, rect):
    """Nodes of nodes.quadtree: QUADTREE_NODES times the integral of dA / h(x)^2 over the
    rectangle, h = min(h0 + slope d(x), h_top) with d the distance to the nearest focus
    and h_top the top cell size.  The integral is taken in polar coordinates about each
    focus over its Voronoi cell (DIRECTIONS directions; the radial part exactly), so a
    tiny h0 costs nothing.  QUADTREE_NODES = 2.2 is the ratio generated / integral on the
    scaling family (2.15-2.28 from 12,505 to 999,767 nodes); other quadtrees measured
    1.1-1.7 times the estimate (leaf sizes are the top size over powers of 2, so a
    nearly uniform spacing lands anywhere in (h/2, h]: up to 4x the nodes of 1/h^2)."""
    lx, ly = rect.x1 - rect.x0, rect.y1 - rect.y0
    h0 = max(spec.h0[0], 1e-9 * max(lx, ly))  # nodes.quadtree merges nodes closer than that
    slope = spec.slope
    h_top = min(lx, ly) if spec.h_max is None else min(spec.h_max, lx, ly)
    foci = np.unique(np.asarray(spec.focus, dtype=float).reshape(-1, 2), axis=0)
    theta = (np.arange(DIRECTIONS) + 0.5) * (2.0 * np.pi / DIRECTIONS)  # no axis-parallel ray
    e = np.column_stack([np.cos(theta), np.sin(theta)])
    lo, hi = np.array([rect.x0, rect.y0]), np.array([rect.x1, rect.y1])
    total = 0.0
    for f in foci:
        t1, t2 = (lo - f) / e, (hi - f) / e  # where the ray f + r e crosses each side
        r_in = np.maximum(np.minimum(t1, t2).max(axis=1), 0.0)
        r_out = np.maximum(t1, t2).min(axis=1)
        for g in foci:  # stay in the Voronoi cell of f: r (e . v) <= |v|^2 / 2, v = g - f
            v = g - f
            ev = e @ v
            r_out = np.minimum(r_out, np.divide(v @ v, 2.0 * ev, out=np.full_like(ev, np.inf), where=ev > 0))
        r_out = np.maximum(r_out, r_in)
        radial = _radial(r_out, h0, slope, h_top) - _radial(r_in, h0, slope, h_top)
        total += radial.sum() * (2.0 * np.pi / DIRECTIONS)
    return QUADTREE_NODES * total


def _radial(R, h0, slope, cap):
    """Integral of r dr / min(h0 + slope r, cap)^2 from 0 to R (elementwise, R >= 0)."""
    if slope > 0:
        r_cap = max((cap - h0) / slope, 0.0)
    else:
        r_cap = np.inf if h0 < cap else 0.0
    a = np.minimum(R, r_cap)  # the graded part [0, a], then the capped part [a, R]
    if slope > 0:  # (log(1 + x) - x / (1 + x)) / slope^2 with x = slope a / h0; its series for small x
        x = slope * a / h0
        graded = np.where(x < 1e-4, a**2 / (2.0 * h0**2) * (1.0 - 4.0 * x / 3.0),
                          (np.log1p(x) - x / (1.0 + x)) / slope**2)
    else:
        graded = a**2 / (2.0 * h0**2)
    return graded + np.maximum(R**2 - r_cap**2, 0.0) / (2.0 * cap**2)
