"""Local (one rank's) assembly of the Galerkin stiffness and load, in pure numpy.

Global DOF numbering: node k (in the case's order) has DOFs 2*order[k] + c, c in {0, 1},
where `order` is the solver's node numbering (the partition order).  Triplets are
produced in chunks of quadrature points, so the per-point local matrices of only
one chunk exist at a time; each chunk's triplets are summed before they are kept.
"""

import time

import numpy as np
import scipy.sparse as sp

from . import elasticity, smoothing
from .shape import shape_functions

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


def local_dofs(index, order):
    """(npoints, 2n) global DOFs of each point's support, -1 for padding."""
    node = np.where(index >= 0, order[np.where(index >= 0, index, 0)], -1)
    dofs = np.empty(index.shape + (2,), dtype=np.int64)
    dofs[..., 0] = 2 * node
    dofs[..., 1] = 2 * node + 1
    dofs[node < 0] = -1
    return dofs.reshape(index.shape[0], -1)


def _triplets(k, ndof):
    """COO arrays of the (ndof + 1)^2 product k without the dummy row/column."""
    k = k[:ndof, :ndof].tocoo()
    return k.row.astype(np.int64), k.col.astype(np.int64), k.data


def weighted_product(b, weights, D):
    """B^T (W (x) D) B for a sparse strain operator B (3 npoints, ncols) and weights (npoints,)."""
    wd = sp.kron(sp.diags(weights), sp.csr_matrix(D), format="csr")
    return (b.T.tocsr() @ (wd @ b)).tocsr()


def gauss_strain_operator(grad, dofs, ndof):
    """Sparse B (3 npoints, ndof + 1) from shape-function gradients; padded support
    entries go to the dummy column `ndof`, dropped after the product."""
    b = elasticity.strain_matrix(grad)  # (npts, 3, 2n)
    npts, _, width = b.shape
    cols = np.where(dofs >= 0, dofs, ndof)
    cols = np.broadcast_to(cols[:, None, :], b.shape).ravel()
    indptr = np.arange(0, 3 * npts * width + 1, width)
    return sp.csr_matrix((b.ravel(), cols, indptr), shape=(3 * npts, ndof + 1))


def _collect(parts):
    if not parts:
        empty = np.zeros(0, dtype=np.int64)
        return empty, empty, np.zeros(0)
    return tuple(np.concatenate(x) for x in zip(*parts))


def stiffness_triplets(nodes, quad, supports, basis, degree, D, order, budget=CHUNK_BUDGET):
    """COO triplets (rows, cols, vals) of K = sum_q w_q B_q^T D B_q over the Gauss
    points of `quad`, plus timings {'shape_functions', 'assembly'} in s.

    Each chunk is summed as the sparse product B^T (W D) B of its global strain
    operator (scipy's compiled SpGEMM accumulates duplicates without sorting), so
    no per-point local matrix is ever stored; chunks overlap only at their edges, so
    the kept triplets are about the size of the assembled matrix."""
    ndof = 2 * len(nodes)
    parts = []
    t_shape = t_asm = 0.0
    for sl in chunks(supports.count, budget):
        sup = supports.subset(sl)
        t0 = time.perf_counter()
        sf = shape_functions(quad.points[sl], nodes, sup, basis, degree)
        t1 = time.perf_counter()
        b = gauss_strain_operator(sf.grad, local_dofs(sup.index, order), ndof)
        parts.append(_triplets(weighted_product(b, quad.weights[sl], D), ndof))
        t_shape += t1 - t0
        t_asm += time.perf_counter() - t1
    return _collect(parts), {"shape_functions": t_shape, "assembly": t_asm}


def smoothed_strain_operator(grid, cells, edge_order, nodes, find, basis, degree, order):
    """Sparse smoothed-strain operator B~ (3 ncells, ndof + 1) of the smoothing cells
    `cells` (ids in `grid`): row 3c + k holds strain component k of cell c.
    `find(points)` returns the supports of edge points.  Returns (B~, seconds in
    support search and shape functions)."""
    ndof = 2 * len(nodes)
    edge_ids, normals = smoothing.cell_edges(grid, cells)
    unique, inverse = np.unique(edge_ids, return_inverse=True)
    inverse = inverse.reshape(edge_ids.shape)
    pts, wts = smoothing.edge_points(grid, unique, edge_order)
    flat = pts.reshape(-1, 2)
    t0 = time.perf_counter()
    sup = find(flat)
    sf = shape_functions(flat, nodes, sup, basis, degree)
    t_shape = time.perf_counter() - t0
    width = sup.index.shape[1]
    phi = sf.phi.reshape(len(unique), edge_order, width)
    dofs = local_dofs(sup.index, order).reshape(len(unique), edge_order, width, 2)
    # per cell, edge, Gauss point: weight / area times the outward normal
    ncell = len(cells)
    w = wts[inverse] / grid.area  # (ncell, 4, g)
    p = phi[inverse]  # (ncell, 4, g, n)
    d = dofs[inverse]  # (ncell, 4, g, n, 2)
    nx = normals[None, :, None, None, 0]
    ny = normals[None, :, None, None, 1]
    wp = w[..., None] * p
    base = 3 * np.arange(ncell)[:, None, None, None]
    rows = np.stack(np.broadcast_arrays(base, base + 1, base + 2, base + 2), axis=0)
    cols = np.stack([d[..., 0], d[..., 1], d[..., 0], d[..., 1]], axis=0)
    vals = np.stack(np.broadcast_arrays(wp * nx, wp * ny, wp * ny, wp * nx), axis=0)
    rows = np.broadcast_to(rows, cols.shape)
    keep = (cols >= 0) & (vals != 0.0)
    b = sp.coo_matrix((vals[keep], (rows[keep], cols[keep])), shape=(3 * ncell, ndof + 1)).tocsr()
    return b, t_shape


def smoothed_stiffness_triplets(grid, cells, edge_order, nodes, find, basis, degree, D, order,
                                budget=CHUNK_BUDGET, support_size=16):
    """COO triplets of K = sum_c A_c B~_c^T D B~_c over the smoothing cells `cells`,
    in chunks of cells, plus timings {'shape_functions', 'assembly'} in s."""
    ndof = 2 * len(nodes)
    per_cell = 4 * edge_order * support_size**2
    step = max(1, budget // per_cell)
    parts = []
    t_shape = t_asm = 0.0
    for start in range(0, len(cells), step):
        t0 = time.perf_counter()
        b, ts = smoothed_strain_operator(grid, cells[start:start + step], edge_order, nodes,
                                         find, basis, degree, order)
        weights = np.full(b.shape[0] // 3, grid.area)
        parts.append(_triplets(weighted_product(b, weights, D), ndof))
        t_shape += ts
        t_asm += time.perf_counter() - t0 - ts
    return _collect(parts), {"shape_functions": t_shape, "assembly": t_asm}


def load_vector(nodes, quad, supports, basis, degree, traction, order):
    """Nodal load f (2N,) in solver DOF numbering from tractions (npoints, 2) at line
    quadrature points: f_i = sum_q w_q phi_i(x_q) t(x_q)."""
    ndof = 2 * len(nodes)
    f = np.zeros(ndof)
    if len(quad) == 0:
        return f
    sf = shape_functions(quad.points, nodes, supports, basis, degree)
    dofs = local_dofs(supports.index, order).reshape(len(quad), -1, 2)
    contrib = sf.phi[:, :, None] * (quad.weights[:, None] * traction)[:, None, :]
    keep = dofs >= 0
    f += np.bincount(dofs[keep], weights=contrib[keep], minlength=ndof)
    return f
