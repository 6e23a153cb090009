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

import scipy.sparse as sp

from . import volumetric
from .cell_blocks import CellBlocks
from .rowsum import OwnedRows
from .strain_operators import event


class _Accumulator:
    """Sums chunk contributions B^T (W C) B into the rows this rank owns
    (core.rowsum.OwnedRows); with a volumetric split, the deviatoric part per point
    and the volumetric rows per group (core.volumetric)."""

    def __init__(self, ndof, tangent, rows, vol=None, ngroups=0, condense=None, dim=2):
        self.ndof, self.vol, self.ngroups, self.dim = ndof, vol, ngroups, dim
        self.tangent = tangent if vol is None else vol.D_points
        self.owned = OwnedRows(rows[0], rows[1], ndof, dim)
        # cell bulk modulus whose volumetric energy is condensed into the matrix (default: all)
        self.condense = (vol.kappa_cells if vol is not None else 0.0) if condense is None else condense
        self._rows = []  # per chunk: volumetric rows (COO), summed once in result()
        self.weights = np.zeros(ngroups)

    def add(self, b, w, groups=None, point_rows=None, tangent=None):
        """b: strain operator (k npoints, ncols); w: weights; groups: group of each
        point; point_rows: int w div u per point (npoints, ncols), else w m^T B;
        tangent: this chunk's per-point tangents (npoints, k, k), else the constant one."""
        C = self.tangent if tangent is None else tangent
        self.owned.add_product(b, w, C)
        if self.vol is None:
            return
        if point_rows is None:
            b = b.tocsr() if isinstance(b, CellBlocks) else b
            rows = volumetric.group_rows(b, w, self.vol.m, groups, self.ngroups)
        else:
            rows = volumetric.sum_by_group(point_rows, groups, self.ngroups)
        self._rows.append(rows.tocoo())
        self.weights += volumetric.group_weights(w, groups, self.ngroups)

    def result(self):
        """(OwnedRows, volumetric rows b_V (ngroups, ndof) or None, W_V)."""
        if self.vol is None or not self._rows:
            return self.owned, None, self.weights
        parts, self._rows = self._rows, []
        rows = sp.csr_matrix((np.concatenate([p.data for p in parts]),
                              (np.concatenate([p.row for p in parts]), np.concatenate([p.col for p in parts]))),
                             shape=parts[0].shape)
        del parts
        if self.condense > 0:  # add b^T kappa_c W^-1 b; the rest goes into the mixed system
            used = self.weights > 0
            scale = np.where(used, self.condense / np.where(used, self.weights, 1.0), 0.0)
            budget = VOLUMETRIC_PRODUCT_BUDGET if self.dim == 3 else np.inf
            for a, b in product_slices(rows.indptr, budget):
                self.owned.add_product(rows[a:b], scale[a:b], np.ones((1, 1)))
        return self.owned, rows[:, :self.ndof].tocsr(), self.weights


# In 3D the condensed volumetric product b^T kappa_c W^-1 b over all cells is formed
# in slices of cells whose products hold at most this many entries before their
# duplicates are summed (the sum of the squared row lengths).  In 2D one product at
# once keeps its duplicates out of the pieces (50,002 nodes, 2 ranks: peak 460 MB per
# rank against 529 MB in slices of 8,000 cells), but a 3D cell's row is 10x longer
# and the work arrays of one product grew with the whole rank: the 3D block
# (cases/indentation_3d.toml at 10,174 nodes, 2 ranks, rank 0) peaked at 1,270 MB at
# once (564 MB before that product), 997 MB in slices of this budget.
VOLUMETRIC_PRODUCT_BUDGET = 8_000_000


def product_slices(indptr, budget):
    """[(first row, end row)] of consecutive slices of a CSR matrix (row starts
    `indptr`) whose products B^T B have at most `budget` entries before summing
    (a row longer than that is a slice of its own)."""
    cost = np.cumsum(np.diff(indptr).astype(np.float64) ** 2)
    bounds, start, base = [], 0, 0.0
    n = len(cost)
    while start < n:
        end = int(np.searchsorted(cost, base + budget, side="right"))
        end = max(end, start + 1)
        bounds.append((start, end))
        base = cost[end - 1]
        start = end
    return bounds


def stiffness_rows(disc, chunks, tangent, rows, vol=None, groups=None, ngroups=0, condense=None,
                   events=None):
    """K = sum_q w_q B_q^T C_q B_q over the chunks of an integration (core.integration:
    integration.chunks(disc, ...) or a cached list of them), summed into the DOF rows
    [rows[0], rows[1]) of this rank; tangent C (k, k), or (nunits, k, k) one per unit of
    the rank's integration.  Returns (core.rowsum.OwnedRows, stats {'shape_functions',
    'assembly': seconds, 'evaluations': points}, and with a volumetric split `vol`
    (groups: volumetric cell of each unit, 0..ngroups-1) the rows b_V and weights of
    the projected formulation (core.volumetric), else (None, zeros)).  events(name),
    if given, wraps the local-matrix work (PETSc's -log_view)."""
    per_point = np.ndim(tangent) == 3
    if per_point and vol is not None:
        raise ValueError("per-point tangents with the projected volumetric split are not implemented")
    acc = _Accumulator(disc.ndof, None if per_point else tangent, rows, vol, ngroups, condense, disc.dim)
    stats = {"shape_functions": 0.0, "assembly": 0.0, "evaluations": 0}
    t_end = time.perf_counter()
    for ch in chunks:
        t0 = time.perf_counter()  # time before this: producing the chunk (not cached)
        with event(events, "RPIM local matrices"):
            acc.add(ch.b, ch.weights, None if groups is None else groups[ch.units], ch.volume_rows,
                    tangent[ch.units] if per_point else None)
        t1 = time.perf_counter()
        stats["shape_functions"] += ch.seconds
        stats["assembly"] += (t0 - t_end - ch.seconds) + (t1 - t0)
        stats["evaluations"] += ch.evaluations
        t_end = t1
    t0 = time.perf_counter()
    owned, vol_rows, weights = acc.result()
    stats["assembly"] += time.perf_counter() - t0
    return owned, stats, (vol_rows, weights)


def cache_chunks(disc, integration, events=None, gradient=False, volume_rows=False):
    """The list of an integration's chunks, to be reused by every assembly of a
    nonlinear loop (strain operators kept instead of shape functions recomputed);
    gradient: displacement-gradient operators (finite strain, core.finite_strain);
    volume_rows: also the smoothing cells' exact volume rows (core.integration.Chunk)."""
    integration.prepare(disc)
    return list(integration.chunks(disc, events=events, gradient=gradient, volume_rows=volume_rows))


def chunk_bytes(chunks):
    """Memory held by cached chunks (bytes): the CSR arrays of their strain operators."""
    return sum(ch.b.data.nbytes + ch.b.indices.nbytes + ch.b.indptr.nbytes + ch.weights.nbytes for ch in chunks)


def tangent_and_residual(disc, chunks, law, u, rows, states=None):
    """Consistent tangent rows and internal force of `law` at the displacement u (ndof,)
    in solver numbering (the DOFs of every support the chunks touch must be set):
    per chunk, eps = B u, (sigma, C, state) = law.evaluate(eps, state),
    K += B^T (W C) B, f_int += B^T (W sigma).  Returns (core.rowsum.OwnedRows,
    f_int (ndof,) of this rank's units, the new states (list per chunk))."""
    acc = _Accumulator(disc.ndof, None, rows, dim=disc.dim)
    f = np.zeros(disc.ndof)
    u1 = np.append(u, 0.0)  # the dummy column
    k = disc.kin.n_strain
    new_states = []
    for i, ch in enumerate(chunks):
        eps = (ch.b @ u1).reshape(-1, k)
        stress, tangent, state = law.evaluate(eps, None if states is None else states[i])
        if np.ndim(tangent) == 2:
            tangent = np.broadcast_to(tangent, (len(eps), k, k))
        acc.add(ch.b, ch.weights, tangent=tangent)
        f += internal_force(ch.b, ch.weights, stress, disc.ndof)
        new_states.append(state)
    return acc.result()[0], f, new_states


def internal_force(b, weights, stress, ndof):
    """Internal force of a chunk, f = B^T (W sigma) (ndof,): b the chunk's strain
    operator (k npoints, ndof + 1), weights (npoints,), stress (npoints, k) at its points
    (the residual of a nonlinear law is f_int - f_ext)."""
    f = b.T @ (weights[:, None] * stress).ravel()
    return np.asarray(f).ravel()[:ndof]


def load_entries(disc, quad, supports, traction):
    """The nodal load f_i = sum_q w_q phi_i(x_q) t(x_q) from tractions (npoints, dim) at
    boundary quadrature points (w_q times the ring weight, so that f holds total
    forces), as (dofs (m,) sorted solver DOFs that the points' supports touch, values
    (m,)): no array of all DOFs."""
    if len(quad) == 0:
        return np.zeros(0, dtype=np.int64), np.zeros(0)
    sf = disc.shape_functions(quad.points, supports)
    dofs = disc.local_dofs(supports.index).reshape(len(quad), -1, disc.dim)
    w = quad.weights * disc.kin.ring_weight(quad.points)
    contrib = sf.phi[:, :, None] * (w[:, None] * traction)[:, None, :]
    keep = dofs >= 0
    return summed_entries(dofs[keep], contrib[keep])


def summed_entries(indices, values):
    """(the distinct indices, sorted; the sum of the values of each), summed in the
    order given."""
    distinct, inverse = np.unique(np.asarray(indices, dtype=np.int64), return_inverse=True)
    return distinct, np.bincount(inverse, weights=values, minlength=len(distinct))


def load_vector(disc, quad, supports, traction):
    """Nodal load f (ndof,) in solver DOF numbering (load_entries, as one dense vector)."""
    f = np.zeros(disc.ndof)
    dofs, values = load_entries(disc, quad, supports, traction)
    f[dofs] += values
    return f
