"""Local (one rank's) assembly of the Galerkin stiffness, internal force and load, in
pure numpy.

Global DOF numbering: node k (in the case's order) has DOFs dim * order[k] + c,
0 <= c < dim, where `order` is the solver's node numbering (the partition order).
Integration points or smoothing cells are processed in chunks, so the strain
operator of only one chunk exists at a time; each chunk's product B^T (W C) B, with
C the material tangent (one (k, k) matrix or one per point), is summed before it is
kept (core.rowsum).
"""

import time

import numpy as np

from . import volumetric
from .rowsum import OwnedRows, compressed_product
from .strain_operators import event, gauss_strain_operator, smoothed_strain_operator

# Budget of one chunk, in sum over its points of (support size)^2: bounds the memory
# of the batched moment matrices (about 5 arrays of this many doubles).
CHUNK_BUDGET = 1 << 22


def chunks(counts, budget=CHUNK_BUDGET):
    """Consecutive slices of points whose sum of counts^2 stays within `budget`."""
    cost = np.cumsum(np.asarray(counts, dtype=np.int64) ** 2)
    start = 0
    while start < len(cost):
        base = cost[start - 1] if start else 0
        stop = max(int(np.searchsorted(cost, base + budget, side="right")), start + 1)
        yield slice(start, stop)
        start = stop


class _Accumulator:
    """Sums chunk contributions B^T (W C) B into the rows this rank owns
    (core.rowsum.OwnedRows); with a volumetric split, the deviatoric part per point
    and the volumetric rows per group (core.volumetric)."""

    def __init__(self, ndof, tangent, rows, vol=None, ngroups=0, condense=None):
        self.ndof, self.vol, self.ngroups = ndof, vol, ngroups
        self.tangent = tangent if vol is None else vol.D_points
        self.owned = OwnedRows(rows[0], rows[1], ndof)
        # cell bulk modulus whose volumetric energy is condensed into the matrix (default: all)
        self.condense = (vol.kappa_cells if vol is not None else 0.0) if condense is None else condense
        self.rows = None
        self.weights = np.zeros(ngroups)

    def add(self, b, w, groups=None, point_rows=None, tangent=None):
        """b: strain operator (k npoints, ncols); w: weights; groups: group of each
        point; point_rows: int w div u per point (npoints, ncols), else w m^T B;
        tangent: this chunk's per-point tangents (npoints, k, k), else the constant one."""
        C = self.tangent if tangent is None else tangent
        self.owned.add(*compressed_product(b, w, C, self.ndof, self.owned.workspace))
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


def stiffness_rows(disc, quad, supports, tangent, rows, budget=CHUNK_BUDGET,
                   vol=None, groups=None, ngroups=0, condense=None, events=None):
    """K = sum_q w_q B_q^T C_q B_q over the Gauss points of `quad` (weights times the
    kinematics' ring weight, 2 pi r in axisymmetry), summed into the DOF rows
    [rows[0], rows[1]) of this rank; tangent C (k, k), or (npoints, k, k) in the
    order of `quad`.  Returns (core.rowsum.OwnedRows, stats {'shape_functions',
    'assembly': seconds, 'evaluations': points}, and with a volumetric split `vol`
    (groups: volumetric cell of each point, 0..ngroups-1) the rows b_V and weights of
    the projected formulation (core.volumetric), else (None, zeros)).  events(name),
    if given, wraps the shape-function and local-matrix work (PETSc's -log_view)."""
    kin = disc.kin
    per_point = np.ndim(tangent) == 3
    if per_point and vol is not None:
        raise ValueError("per-point tangents with the projected volumetric split are not implemented")
    acc = _Accumulator(disc.ndof, None if per_point else tangent, rows, vol, ngroups, condense)
    t_shape = t_asm = 0.0
    for sl in chunks(supports.count, budget):
        sup = supports.subset(sl)
        t0 = time.perf_counter()
        with event(events, "RPIM shape functions"):
            sf = disc.shape_functions(quad.points[sl], sup)
        t1 = time.perf_counter()
        x = quad.points[sl]
        w = quad.weights[sl] * kin.ring_weight(x)
        b = gauss_strain_operator(kin, sf.grad, disc.local_dofs(sup.index), disc.ndof, sf.phi, x[:, 0])
        with event(events, "RPIM local matrices"):
            acc.add(b, w, None if groups is None else groups[sl], tangent=tangent[sl] if per_point else None)
        t_shape += t1 - t0
        t_asm += time.perf_counter() - t1
    t0 = time.perf_counter()
    owned, vol_rows, weights = acc.result()
    t_asm += time.perf_counter() - t0
    stats = {"shape_functions": t_shape, "assembly": t_asm, "evaluations": len(quad)}
    return owned, stats, (vol_rows, weights)


def smoothed_stiffness_rows(disc, cells, chosen, edge_order, tangent, rows, budget=CHUNK_BUDGET,
                            support_size=16, vol=None, groups=None, ngroups=0, condense=None, events=None):
    """K = sum_c A_c B~_c^T C B~_c over the smoothing cells `chosen` (A_c times the
    ring weight at the cell centre; best in Hilbert order), in chunks of cells, summed
    into the DOF rows [rows[0], rows[1]); returns what stiffness_rows returns (groups:
    volumetric cell of each chosen cell)."""
    per_cell = 2 * disc.dim * edge_order * support_size**2
    step = max(1, budget // per_cell)
    acc = _Accumulator(disc.ndof, tangent, rows, vol, ngroups, condense)
    t_shape = t_asm = 0.0
    n_eval = 0
    for start in range(0, len(chosen), step):
        t0 = time.perf_counter()
        sort = np.argsort(chosen[start:start + step])  # chunk in Hilbert order, cells sorted within
        chunk = chosen[start:start + step][sort]
        out = smoothed_strain_operator(disc, cells, chunk, edge_order, volumetric_rows=vol is not None,
                                       events=events)
        b, ts = out[0], out[1]
        n_eval += out[-1]
        weights = cells.areas[chunk] * disc.kin.ring_weight(cells.centres[chunk])
        with event(events, "RPIM local matrices"):
            acc.add(b, weights, None if groups is None else groups[start:start + step][sort],
                    out[2] if vol is not None else None)
        t_shape += ts
        t_asm += time.perf_counter() - t0 - ts
    t0 = time.perf_counter()
    owned, vol_rows, weights = acc.result()
    t_asm += time.perf_counter() - t0
    stats = {"shape_functions": t_shape, "assembly": t_asm, "evaluations": n_eval}
    return owned, stats, (vol_rows, weights)


def internal_force(b, weights, stress, ndof):
    """Internal force of a chunk, f = B^T (W sigma) (ndof,): b the chunk's strain
    operator (k npoints, ndof + 1), weights (npoints,), stress (npoints, k) at its points
    (the residual of a nonlinear law is f_int - f_ext)."""
    f = b.T @ (weights[:, None] * stress).ravel()
    return np.asarray(f).ravel()[:ndof]


def load_vector(disc, quad, supports, traction):
    """Nodal load f (ndof,) in solver DOF numbering from tractions (npoints, dim) at
    boundary quadrature points: f_i = sum_q w_q phi_i(x_q) t(x_q) (w_q times the ring
    weight, so that f holds total forces)."""
    f = np.zeros(disc.ndof)
    if len(quad) == 0:
        return f
    sf = disc.shape_functions(quad.points, supports)
    dofs = disc.local_dofs(supports.index).reshape(len(quad), -1, disc.dim)
    w = quad.weights * disc.kin.ring_weight(quad.points)
    contrib = sf.phi[:, :, None] * (w[:, None] * traction)[:, None, :]
    keep = dofs >= 0
    f += np.bincount(dofs[keep], weights=contrib[keep], minlength=disc.ndof)
    return f
