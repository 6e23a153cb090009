"""Local (one rank's) assembly of the Galerkin stiffness and load, in pure numpy.

Global DOF numbering: node k (in the case's order) has DOFs 2*order[k] + c, c in {0, 1},
where `order` is the solver's node numbering (the partition order).  Triplets are
produced in chunks of quadrature points, so the per-point local matrices of only
one chunk exist at a time; each chunk's triplets are summed before they are kept.
"""

import time

import numpy as np
import scipy.sparse as sp

from . import elasticity
from .shape import shape_functions

DEFAULT_CHUNK = 4096


def local_dofs(index, order):
    """(npoints, 2n) global DOFs of each point's support, -1 for padding."""
    node = np.where(index >= 0, order[np.where(index >= 0, index, 0)], -1)
    dofs = np.empty(index.shape + (2,), dtype=np.int64)
    dofs[..., 0] = 2 * node
    dofs[..., 1] = 2 * node + 1
    dofs[node < 0] = -1
    return dofs.reshape(index.shape[0], -1)


def stiffness_triplets(nodes, quad, supports, basis, degree, D, order, chunk=DEFAULT_CHUNK):
    """COO triplets (rows, cols, vals) of sum_q w_q B^T D B over the points of `quad`,
    duplicates summed within each chunk, plus timings {'shape_functions', 'assembly'} in s."""
    ndof = 2 * len(nodes)
    rows, cols, vals = [], [], []
    t_shape = t_asm = 0.0
    for start in range(0, len(quad), chunk):
        sl = slice(start, min(start + chunk, len(quad)))
        sup = supports.subset(sl)
        t0 = time.perf_counter()
        sf = shape_functions(quad.points[sl], nodes, sup, basis, degree)
        t1 = time.perf_counter()
        kb = elasticity.stiffness_blocks(sf.grad, D, quad.weights[sl])
        dofs = local_dofs(sup.index, order)
        r = np.broadcast_to(dofs[:, :, None], kb.shape)
        c = np.broadcast_to(dofs[:, None, :], kb.shape)
        keep = (r >= 0) & (c >= 0)
        m = sp.coo_matrix((kb[keep], (r[keep], c[keep])), shape=(ndof, ndof)).tocsr()
        m.sum_duplicates()
        coo = m.tocoo()
        rows.append(coo.row.astype(np.int64))
        cols.append(coo.col.astype(np.int64))
        vals.append(coo.data)
        t_shape += t1 - t0
        t_asm += time.perf_counter() - t1
    if not rows:
        empty = np.zeros(0, dtype=np.int64)
        return (empty, empty, np.zeros(0)), {"shape_functions": 0.0, "assembly": 0.0}
    return (np.concatenate(rows), np.concatenate(cols), np.concatenate(vals)), {
        "shape_functions": t_shape,
        "assembly": t_asm,
    }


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
