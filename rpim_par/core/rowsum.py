"""Summing chunk contributions into the rows a rank owns (pure numpy/scipy).

A rank integrates its own cells (or Gauss points) in chunks.  Each chunk yields a
small sparse matrix B^T (W D) B; its rows that this rank owns are kept as COO
pieces (local row, global column, value), the few rows owned by another rank
(cells at the partition interface) are set aside as ghost triplets, to be sent to
their owner (parallel.linalg).  At the end the pieces are summed into one CSR
matrix of the owned rows: about the size of the assembled matrix, because chunks
of Hilbert-ordered cells are compact and overlap only at their edges.
"""

import numpy as np
import scipy.sparse as sp


def distinct(values, workspace):
    """Sorted distinct entries of the non-negative int array `values` and the
    position of each entry among them, in O(len(values)) plus a sort of the
    distinct ones; workspace: int64 scratch array longer than values.max()
    (contents irrelevant, overwritten).  np.unique sorts all of `values`: on the
    chunk strain operators, 30x more entries than distinct ones."""
    n = len(values)
    workspace[values] = np.arange(n)
    first = values[workspace[values] == np.arange(n)]  # one representative each
    first.sort()
    workspace[first] = np.arange(len(first))
    return first, workspace[values]


def weighted_tangent(weights, D):
    """Block-diagonal CSR (k npoints, k npoints) of w_p D_p: D (k, k) the same at every
    point, or (npoints, k, k) one per point (a nonlinear law's consistent tangent)."""
    if np.ndim(D) == 2:
        return sp.kron(sp.diags(weights), sp.csr_matrix(D), format="csr")
    npts, k, _ = D.shape
    blocks = weights[:, None, None] * D
    return sp.bsr_matrix((blocks, np.arange(npts), np.arange(npts + 1)), shape=(k * npts, k * npts)).tocsr()


def compressed_product(b, weights, D, ndof, workspace=None):
    """B^T (W (x) D) B of a chunk, computed on the chunk's own columns only.

    b: CSR strain operator (k npoints, ndof + 1), column ndof a dummy for padding
    (or any CSR rows, e.g. volumetric rows with D = [[1]]); weights: (npoints,); D: (k, k)
    or per point (npoints, k, k); workspace: optional int64 scratch (ndof + 1,)
    for `distinct`.  Returns COO arrays (rows, cols, vals) in global DOF numbering
    (int64, int64, float64), duplicates already summed.  The product never
    touches an array of size ndof, so a chunk costs what its cells cost, whatever
    the problem size."""
    if workspace is None:
        workspace = np.empty(ndof + 1, dtype=np.int64)
    cols, local = distinct(b.indices, workspace)
    small = sp.csr_matrix((b.data, local.astype(np.int32), b.indptr), shape=(b.shape[0], len(cols)))
    wd = weighted_tangent(weights, D)
    k = (small.T.tocsr() @ (wd @ small)).tocoo()
    rows, cols_k = cols[k.row], cols[k.col]
    real = (rows < ndof) & (cols_k < ndof)  # drop the dummy row/column
    return rows[real].astype(np.int64), cols_k[real].astype(np.int64), k.data[real]


class OwnedRows:
    """Accumulates COO contributions for the DOF rows [lo, hi) of this rank."""

    def __init__(self, lo, hi, ndof):
        self.lo, self.hi, self.ndof = lo, hi, ndof
        self.workspace = np.empty(ndof + 1, dtype=np.int64)  # for compressed_product
        self._own = []
        self._ghost = []

    def add(self, rows, cols, vals):
        """Add global COO contributions (rows anywhere; duplicates allowed)."""
        mine = (rows >= self.lo) & (rows < self.hi)
        self._own.append(((rows[mine] - self.lo).astype(np.int32), cols[mine].astype(np.int32), vals[mine]))
        if not np.all(mine):
            self._ghost.append((rows[~mine], cols[~mine], vals[~mine]))

    def ghosts(self):
        """(rows, cols, vals) of the contributions to rows of other ranks."""
        return _concat(self._ghost)

    def owned_csr(self, extra=None):
        """CSR (hi - lo, ndof) of the owned rows, duplicates summed, columns sorted;
        `extra` = (rows, cols, vals) in global rows (e.g. received ghosts) is added.
        Frees the pieces."""
        if extra is not None and len(extra[0]):
            r, c, v = extra
            self._own.append(((r - self.lo).astype(np.int32), c.astype(np.int32), v))
        rows, cols, vals = _concat(self._own)
        self._own = []
        m = sp.coo_matrix((vals, (rows, cols)), shape=(self.hi - self.lo, self.ndof)).tocsr()
        m.sum_duplicates()  # (tocsr has summed and sorted: no-ops, kept as the contract)
        m.sort_indices()
        return m


def _concat(parts):
    if not parts:
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64), np.zeros(0)
    return tuple(np.concatenate(x) for x in zip(*parts))
