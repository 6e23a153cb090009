"""Local (one rank's) assembly of the Galerkin stiffness and load, in pure numpy.

Global DOF numbering: node k (in the case's order) has DOFs 2*order[k] + c, c in {0, 1},
where `order` is the solver's node numbering (the partition order).  Triplets are
produced in chunks of quadrature points, so the per-point local matrices of only
one chunk exist at a time; each chunk's triplets are summed before they are kept.
"""

import time
from contextlib import nullcontext

import numpy as np
import scipy.sparse as sp

from . import elasticity, smoothing, volumetric
from .rowsum import OwnedRows, compressed_product
from .shape import shape_functions

# Budget of one chunk, in sum over its points of (support size)^2: bounds the memory
# of the batched moment matrices (about 5 arrays of this many doubles).
CHUNK_BUDGET = 1 << 22


def _event(events, name):
    """events(name) (e.g. a PETSc log event), or a no-op without `events`."""
    return nullcontext() if events is None else events(name)


def chunks(counts, budget=CHUNK_BUDGET):
    """Consecutive slices of points whose sum of counts^2 stays within `budget`."""
    cost = np.cumsum(np.asarray(counts, dtype=np.int64) ** 2)
    start = 0
    while start < len(cost):
        base = cost[start - 1] if start else 0
        stop = max(int(np.searchsorted(cost, base + budget, side="right")), start + 1)
        yield slice(start, stop)
        start = stop


def local_dofs(index, order):
    """(npoints, 2n) global DOFs of each point's support, -1 for padding."""
    node = np.where(index >= 0, order[np.where(index >= 0, index, 0)], -1)
    dofs = np.empty(index.shape + (2,), dtype=np.int64)
    dofs[..., 0] = 2 * node
    dofs[..., 1] = 2 * node + 1
    dofs[node < 0] = -1
    return dofs.reshape(index.shape[0], -1)


def gauss_strain_operator(grad, dofs, ndof, phi=None, r=None):
    """Sparse B (k npoints, ndof + 1) from shape functions (k = 3 plane, 4 with r:
    axisymmetric); padded support entries go to the dummy column `ndof`, dropped
    after the product."""
    b = elasticity.strain_matrix(grad, phi, r)  # (npts, k, 2n)
    npts, k, width = b.shape
    cols = np.where(dofs >= 0, dofs, ndof)
    cols = np.broadcast_to(cols[:, None, :], b.shape).ravel()
    indptr = np.arange(0, k * npts * width + 1, width)
    return sp.csr_matrix((b.ravel(), cols, indptr), shape=(k * npts, ndof + 1))


class _Accumulator:
    """Sums chunk contributions B^T (W D) B into the rows this rank owns
    (core.rowsum.OwnedRows); with a volumetric split, the deviatoric part per point
    and the volumetric rows per group (core.volumetric)."""

    def __init__(self, ndof, D, rows, vol=None, ngroups=0, condense=None):
        self.ndof, self.D, self.vol, self.ngroups = ndof, D, vol, ngroups
        self.owned = OwnedRows(rows[0], rows[1], ndof)
        # cell bulk modulus whose volumetric energy is condensed into the matrix (default: all)
        self.condense = (vol.kappa_cells if vol is not None else 0.0) if condense is None else condense
        self.rows = None
        self.weights = np.zeros(ngroups)

    def add(self, b, w, groups=None, point_rows=None):
        """b: strain operator (k npoints, ncols); w: weights; groups: group of each
        point; point_rows: int w div u per point (npoints, ncols), else w m^T B."""
        D = self.D if self.vol is None else self.vol.D_points
        self.owned.add(*compressed_product(b, w, D, self.ndof, self.owned.workspace))
        if self.vol is None:
            return
        if point_rows is None:
            rows = volumetric.group_rows(b, w, self.vol.m, groups, self.ngroups)
        else:
            rows = volumetric.sum_by_group(point_rows, groups, self.ngroups)
        self.rows = rows if self.rows is None else self.rows + rows
        self.weights += volumetric.group_weights(w, groups, self.ngroups)

    def result(self):
        """(OwnedRows, volumetric rows b_V (ngroups, ndof) or None, W_V)."""
        if self.vol is None or self.rows is None:
            return self.owned, None, self.weights
        if self.condense > 0:  # add b^T kappa_c W^-1 b; the rest goes into the mixed system
            used = self.weights > 0
            scale = np.where(used, self.condense / np.where(used, self.weights, 1.0), 0.0)
            self.owned.add(*compressed_product(self.rows, scale, np.ones((1, 1)), self.ndof,
                                               self.owned.workspace))
        return self.owned, self.rows[:, :self.ndof].tocsr(), self.weights


def stiffness_rows(nodes, quad, supports, basis, degree, D, order, rows, budget=CHUNK_BUDGET,
                   axisymmetric=False, vol=None, groups=None, ngroups=0, condense=None, events=None):
    """K = sum_q w_q B_q^T D B_q over the Gauss points of `quad` (weights times 2 pi r
    in axisymmetry, so that K is the stiffness of the whole ring), summed into the
    DOF rows [rows[0], rows[1]) of this rank.  Returns (core.rowsum.OwnedRows,
    stats {'shape_functions', 'assembly': seconds, 'evaluations': points}, and with
    a volumetric split `vol` (groups: volumetric cell of each point, 0..ngroups-1)
    the rows b_V and weights of the projected formulation (core.volumetric), else
    (None, zeros)).

    Each chunk is summed as the sparse product B^T (W D) B on its own columns
    (core.rowsum.compressed_product), so no per-point local matrix is ever stored;
    with the points in Hilbert order the chunks are compact and overlap only at
    their edges, so the kept triplets are about the size of the assembled rows.
    events(name), if given, wraps the shape-function and local-matrix work (for
    PETSc's -log_view)."""
    ndof = 2 * len(nodes)
    acc = _Accumulator(ndof, D, rows, vol, ngroups, condense)
    t_shape = t_asm = 0.0
    for sl in chunks(supports.count, budget):
        sup = supports.subset(sl)
        t0 = time.perf_counter()
        with _event(events, "RPIM shape functions"):
            sf = shape_functions(quad.points[sl], nodes, sup, basis, degree)
        t1 = time.perf_counter()
        w = quad.weights[sl]
        if axisymmetric:
            r = quad.points[sl, 0]
            b = gauss_strain_operator(sf.grad, local_dofs(sup.index, order), ndof, sf.phi, r)
            w = w * 2.0 * np.pi * r
        else:
            b = gauss_strain_operator(sf.grad, local_dofs(sup.index, order), ndof)
        with _event(events, "RPIM local matrices"):
            acc.add(b, w, None if groups is None else groups[sl])
        t_shape += t1 - t0
        t_asm += time.perf_counter() - t1
    t0 = time.perf_counter()
    owned, vol_rows, weights = acc.result()
    t_asm += time.perf_counter() - t0
    stats = {"shape_functions": t_shape, "assembly": t_asm, "evaluations": len(quad)}
    return owned, stats, (vol_rows, weights)


def smoothed_strain_operator(cells, chosen, edge_order, nodes, find, basis, degree, order,
                             axisymmetric=False, volumetric_rows=False, events=None):
    """Sparse smoothed-strain operator B~ (k nchosen, ndof + 1) of the smoothing cells
    `chosen` (sorted ids in `cells`, a core.smoothing.SmoothingCells): row k c + i
    holds strain component i of the c-th chosen cell.  In axisymmetry (k = 4) the
    in-plane components are smoothed as in 2D and the hoop strain u_r / r is taken
    at the cell centre.  `find(points)` returns supports.  Returns (B~, seconds in
    support search and shape functions), and with volumetric_rows the rows
    int_{boundary} 2 pi r (u . n) dGamma (nchosen, ndof + 1) as a third item: by the
    divergence theorem, int_cell 2 pi r div u dA exactly, also in axisymmetry where
    the cell-centre hoop strain of B~ is only approximate.  The last item is the
    number of points where shape functions were evaluated."""
    ndof = 2 * len(nodes)
    k = 4 if axisymmetric else 3
    shear = k - 1
    inc = cells.incidences(chosen)
    local_cell = np.searchsorted(chosen, cells.inc_cell[inc])
    segs, seg_of_inc = np.unique(cells.inc_seg[inc], return_inverse=True)
    pts, wts = smoothing.segment_points(cells, segs, edge_order)
    t0 = time.perf_counter()
    flat = pts.reshape(-1, 2)
    with _event(events, "RPIM shape functions"):
        sup = find(flat)
        sf = shape_functions(flat, nodes, sup, basis, degree)
    t_shape = time.perf_counter() - t0
    width = sup.index.shape[1]
    phi = sf.phi.reshape(len(segs), edge_order, width)[seg_of_inc]  # (ninc, g, n)
    dofs = local_dofs(sup.index, order).reshape(len(segs), edge_order, width, 2)[seg_of_inc]
    w = wts[seg_of_inc] / cells.areas[chosen][local_cell][:, None]  # (ninc, g)
    nx = cells.inc_normal[inc, 0][:, None, None]
    ny = cells.inc_normal[inc, 1][:, None, None]
    wp = w[..., None] * phi
    base = (k * local_cell)[:, None, None]
    rows = np.stack(np.broadcast_arrays(base, base + 1, base + shear, base + shear), axis=0)
    cols = np.stack([dofs[..., 0], dofs[..., 1], dofs[..., 0], dofs[..., 1]], axis=0)
    vals = np.stack(np.broadcast_arrays(wp * nx, wp * ny, wp * ny, wp * nx), axis=0)
    rows = np.broadcast_to(rows, cols.shape)
    keep = (cols >= 0) & (vals != 0.0)
    rows, cols, vals = [rows[keep]], [cols[keep]], [vals[keep]]
    if axisymmetric:  # hoop strain at the cell centres
        centres = cells.centres[chosen]
        t0 = time.perf_counter()
        with _event(events, "RPIM shape functions"):
            csup = find(centres)
            csf = shape_functions(centres, nodes, csup, basis, degree)
        t_shape += time.perf_counter() - t0
        cd = local_dofs(csup.index, order)[:, 0::2]  # u_r DOFs
        hoop = csf.phi / centres[:, 0:1]
        crow = np.broadcast_to((k * np.arange(len(chosen)) + 2)[:, None], cd.shape)
        ok = cd >= 0
        rows.append(crow[ok])
        cols.append(cd[ok])
        vals.append(hoop[ok])
    b = sp.coo_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                      shape=(k * len(chosen), ndof + 1)).tocsr()
    n_eval = len(flat) + (len(chosen) if axisymmetric else 0)
    if not volumetric_rows:
        return b, t_shape, n_eval
    r_w = (2.0 * np.pi * pts[..., 0] * wts)[seg_of_inc] if axisymmetric else wts[seg_of_inc]  # (ninc, g)
    vr = r_w[..., None] * phi
    vrows = np.broadcast_to(local_cell[:, None, None], phi.shape)
    vcols = np.stack([dofs[..., 0], dofs[..., 1]], axis=0)
    vvals = np.stack([vr * nx, vr * ny], axis=0)
    vrows = np.broadcast_to(vrows, vcols.shape)
    ok = (vcols >= 0) & (vvals != 0.0)
    bv = sp.coo_matrix((vvals[ok], (vrows[ok], vcols[ok])), shape=(len(chosen), ndof + 1)).tocsr()
    return b, t_shape, bv, n_eval


def smoothed_stiffness_rows(cells, chosen, edge_order, nodes, find, basis, degree, D, order, rows,
                            budget=CHUNK_BUDGET, support_size=16, axisymmetric=False,
                            vol=None, groups=None, ngroups=0, condense=None, events=None):
    """K = sum_c A_c B~_c^T D B~_c over the smoothing cells `chosen` (A_c times
    2 pi r_c in axisymmetry; best in Hilbert order), in chunks of cells, summed into
    the DOF rows [rows[0], rows[1]); returns what stiffness_rows returns (groups:
    volumetric cell of each chosen cell)."""
    ndof = 2 * len(nodes)
    per_cell = 4 * edge_order * support_size**2
    step = max(1, budget // per_cell)
    acc = _Accumulator(ndof, D, rows, vol, ngroups, condense)
    t_shape = t_asm = 0.0
    n_eval = 0
    for start in range(0, len(chosen), step):
        t0 = time.perf_counter()
        sort = np.argsort(chosen[start:start + step])  # chunk in Hilbert order, cells sorted within
        chunk = chosen[start:start + step][sort]
        out = smoothed_strain_operator(cells, chunk, edge_order, nodes, find, basis, degree, order,
                                       axisymmetric, volumetric_rows=vol is not None, events=events)
        b, ts = out[0], out[1]
        n_eval += out[-1]
        weights = cells.areas[chunk]
        if axisymmetric:
            weights = weights * 2.0 * np.pi * cells.centres[chunk, 0]
        with _event(events, "RPIM local matrices"):
            acc.add(b, weights, None if groups is None else groups[start:start + step][sort],
                    out[2] if vol is not None else None)
        t_shape += ts
        t_asm += time.perf_counter() - t0 - ts
    t0 = time.perf_counter()
    owned, vol_rows, weights = acc.result()
    t_asm += time.perf_counter() - t0
    stats = {"shape_functions": t_shape, "assembly": t_asm, "evaluations": n_eval}
    return owned, stats, (vol_rows, weights)


def load_vector(nodes, quad, supports, basis, degree, traction, order, axisymmetric=False):
    """Nodal load f (2N,) in solver DOF numbering from tractions (npoints, 2) at line
    quadrature points: f_i = sum_q w_q phi_i(x_q) t(x_q) (w_q times 2 pi r_q in
    axisymmetry, so that f holds total forces)."""
    ndof = 2 * len(nodes)
    f = np.zeros(ndof)
    if len(quad) == 0:
        return f
    sf = shape_functions(quad.points, nodes, supports, basis, degree)
    dofs = local_dofs(supports.index, order).reshape(len(quad), -1, 2)
    w = quad.weights * (2.0 * np.pi * quad.points[:, 0] if axisymmetric else 1.0)
    contrib = sf.phi[:, :, None] * (w[:, None] * traction)[:, None, :]
    keep = dofs >= 0
    f += np.bincount(dofs[keep], weights=contrib[keep], minlength=ndof)
    return f
