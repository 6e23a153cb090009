"""Summing chunk contributions into the rows a rank owns.

A rank integrates its own cells (or Gauss points) in chunks.  Each chunk yields a
small sparse matrix B^T (W D) B; its rows that this rank owns are kept as COO
pieces (row, global column, value; the numpy path numbers the rows locally, the
kernels globally), the few rows owned by another rank
(cells at the partition interface) are set aside as ghost triplets, to be sent to
their owner (parallel.linalg).  At the end the pieces are summed into one CSR
matrix of the owned rows: about the size of the assembled matrix, because chunks
of Hilbert-ordered cells are compact and overlap only at their edges.

Two implementations of the products and the final summation: the numpy/scipy code
here (the reference), and the compiled kernels of core.product_kernel (numba), used
for problems large enough that loading them pays (use_kernels); RPIM_PAR_KERNEL=
numpy|numba forces the choice, as for the shape functions (core.shape).  Both give
the same entries to round-off.
"""

import sys

import numpy as np
import scipy.sparse as sp

from . import allocator, kernel_choice
from .cell_blocks import CellBlocks

# 'numba' (the compiled kernels) or 'numpy' (the code here): core.kernel_choice
KERNEL_VARIABLE = kernel_choice.VARIABLE
# By default the kernels are used from this many DOFs on.  Measured, 2 ranks on 2
# cores: loading them costs 0.6 s in a process without numba (import 0.17 s, LLVM
# start 0.33 s, the cached kernels 0.1 s), 0.13 s once numba runs (e.g. the
# shape-function kernel has been loaded); they save ~3 us per DOF of the problem on
# each rank (indentation_0050k, 100,004 DOFs, rank 0 of 2: products, row split and
# summation 0.49-0.59 s with scipy, 0.21-0.30 s with the kernels).
KERNEL_MIN_DOFS_COLD = 200_000
KERNEL_MIN_DOFS_WARM = 40_000
# In 3D the kernels are used at any size: numba is loaded anyway (the 3D shape
# functions need it) and a 3D DOF carries ~10x the products of a 2D one.  Measured
# (bent bar, consistent Gauss 2x2x2, nearest 20, one rank): 624 DOFs 1.30-1.42 s whole
# process with scipy, 1.29-1.34 s with the kernels; 3,675 DOFs 2.96-3.54 s / 2.40-2.77 s;
# 24,843 DOFs products 13.6 s / local matrices 5.0 s.
# Columns are grouped by node in the kernel products (c // 2: the DOFs of a 2D node;
# any power of two gives the same entries). Measured on a chunk of indentation_0050k
# (4,096 cells): groups of 1 column 32.6 ms, 2 (nodes) 13.8 ms, 4 17.4 ms (scipy 35.9 ms).
COLUMN_GROUP = 2
# Dimensions whose products are padded to whole node blocks (kernel_product's
# whole_blocks, a node's DOFs being the kernel's column group: GAMG then builds its
# graph block by block).  Measured, 2 ranks: 2D
# scaling/indentation_0200k +2.2% nonzeros (31.17 -> 31.84 M), GAMG set-up 5.9 ->
# 4.5 s, whole run 20.6 -> 18.1 s, the same force to 1e-13; indentation_1000k 156.1 ->
# 159.6 M nonzeros, set-up 54.9 -> 46.4 s and 48.5 -> 32.6 s in two pairs of runs,
# the same 28 iterations, the same peak (~4.1 GB per rank).  Not in 3D: the octree
# lattices' exact zeros are 8.8% of the padded matrix at punch3d_1000k (763.6 ->
# 830.9 M nonzeros); the set-up fell from 66 to 40 s (MatCreateGraph 37 -> 4.6 s),
# but the ranks' peak rose to 10.8 + 11.2 GB (over the 20 GiB target) and at that
# memory the machine's MatMult took 1.59 s instead of 0.6-0.8 s.  Remeasured with the
# sliced matrix creation (parallel/linalg.matrix_from_csr), back to back on
# 2026-12-20: padded 191.2 s, set-up 23.2 s, local matrices 65.6 s, solve 57.4 s,
# 9,814 + 9,869 MB; unpadded 185.1 s, 42.7, 49.3, 53.9 s, 9,012 + 9,062 MB: the
# set-up's gain is spent on the padding and the larger matrix, so 3D stays unpadded.
WHOLE_BLOCK_DIMS = (2,)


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


def _kernel_module():
    """core.product_kernel, or the ImportError that numba (or the module) raised."""
    return kernel_choice.load("product_kernel")


def _summation_module():
    """core.summation_kernel (loaded where _kernel_module is in use)."""
    return kernel_choice.load("summation_kernel")


def use_kernels(ndof, dim=2):
    """Whether the products and summations of a problem of ndof DOFs in `dim`
    dimensions use the compiled kernels (core.kernel_choice; unset: built ahead of
    time or in 3D always, in 2D from KERNEL_MIN_DOFS_COLD DOFs on, KERNEL_MIN_DOFS_WARM
    once numba is loaded)."""
    threshold = KERNEL_MIN_DOFS_WARM if "numba" in sys.modules else KERNEL_MIN_DOFS_COLD
    pays = dim == 3 or ndof >= threshold or kernel_choice.ahead_of_time("product_kernel")
    return kernel_choice.compiled(_kernel_module, pays) is not None


def _float_array(a):
    """a as a C-contiguous, writeable float64 array (one compiled variant per type)."""
    return np.require(a, dtype=np.float64, requirements=["C", "W"])


def _tangents(D):
    """(D as (1 or npoints, k, k) C-contiguous float64, whether every D_p is symmetric)
    from one (k, k) tangent, a broadcast of it, or (npoints, k, k)."""
    D = np.asarray(D)
    if D.ndim == 3 and D.strides[0] == 0:  # a broadcast constant tangent
        D = D[:1]
    D = _float_array(D.reshape((-1,) + D.shape[-2:]))
    return D, bool(np.array_equal(D, D.transpose(0, 2, 1)))


def kernel_product(b, weights, D, ndof, workspace=None, whole_blocks=False, index_dtype=np.int64, row_blocks=False):
    """compressed_product by core.product_kernel (same arguments and result; rows
    ascending, columns sorted within a row); whole_blocks: every COLUMN_GROUP x
    COLUMN_GROUP block with a nonzero entry whole, its exact zeros kept (whole_node_blocks
    of the result, in 2D); index_dtype: of the rows and columns (int32 where ndof < 2**31);
    row_blocks: the rows as chunk_product's row blocks (row numbers, row starts)."""
    if workspace is None:
        workspace = np.empty(ndof + 1, dtype=np.int64)
    D, symmetric = _tangents(D)
    if b.format != "csr":
        b = sp.csr_matrix(b)
    if b.data.dtype != np.float64 or not b.data.flags.writeable:
        b = sp.csr_matrix((_float_array(b.data), b.indices, b.indptr), shape=b.shape)
    return _kernel_module().chunk_product(b, _float_array(weights), D, ndof, COLUMN_GROUP, symmetric, workspace,
                                          whole_blocks, index_dtype, row_blocks)


def kernel_cell_product(cells, weights, D, ndof, workspace=None, whole_blocks=False, index_dtype=np.int64,
                        row_blocks=False):
    """kernel_product of a strain operator held as core.cell_blocks.CellBlocks
    `cells` (the same result, bit for bit, as for its CSR from the operator kernel)."""
    if workspace is None:
        workspace = np.empty(ndof + 1, dtype=np.int64)
    D, symmetric = _tangents(D)
    return _kernel_module().cell_block_product(cells.node_ptr, cells.nodes, cells.blocks, cells.dim,
                                               _float_array(weights), D, ndof, COLUMN_GROUP, symmetric, workspace,
                                               whole_blocks, index_dtype, row_blocks)


def compressed_product(b, weights, D, ndof, workspace=None, kernels=None):
    """B^T (W (x) D) B of a chunk, computed on the chunk's own columns only.

    b: CSR strain operator (k npoints, ndof + 1), column ndof a dummy for padding
    (or any CSR rows, e.g. volumetric rows with D = [[1]]); weights: (npoints,); D: (k, k)
    or per point (npoints, k, k); workspace: optional int64 scratch (ndof + 1,)
    for `distinct`.  Returns COO arrays (rows, cols, vals) in global DOF numbering
    (int64, int64, float64), duplicates already summed.  The product never
    touches an array of size ndof, so a chunk costs what its cells cost, whatever
    the problem size.  The compiled kernel_product if `kernels` (default
    use_kernels(ndof))."""
    if use_kernels(ndof) if kernels is None else kernels:
        return kernel_product(b, weights, D, ndof, workspace)
    return scipy_product(b, weights, D, ndof, workspace)


def scipy_product(b, weights, D, ndof, workspace=None):
    """compressed_product by scipy sparse products (the reference)."""
    if workspace is None:
        workspace = np.empty(ndof + 1, dtype=np.int64)
    cols, local = distinct(b.indices, workspace)
    small = sp.csr_matrix((b.data, local.astype(np.int32), b.indptr), shape=(b.shape[0], len(cols)))
    wd = weighted_tangent(weights, D)
    k = (small.T.tocsr() @ (wd @ small)).tocoo()
    rows, cols_k = cols[k.row], cols[k.col]
    real = (rows < ndof) & (cols_k < ndof)  # drop the dummy row/column
    return rows[real].astype(np.int64), cols_k[real].astype(np.int64), k.data[real]


def whole_node_blocks(rows, cols, vals, block, ndof):
    """COO (rows, cols, vals) and an explicit zero at every entry < ndof of each node
    block (block x block, DOF = block node + component) that holds one of them: the
    numpy reference of kernel_product(whole_blocks=True) (unsorted, with duplicates,
    which OwnedRows sums)."""
    rows, cols = np.asarray(rows, dtype=np.int64), np.asarray(cols, dtype=np.int64)
    n_nodes = -(-ndof // block)
    pairs = np.unique((rows // block) * n_nodes + cols // block)
    comp = np.arange(block)
    r = np.broadcast_to((pairs // n_nodes)[:, None, None] * block + comp[None, :, None], (len(pairs), block, block))
    c = np.broadcast_to((pairs % n_nodes)[:, None, None] * block + comp[None, None, :], (len(pairs), block, block))
    keep = (r < ndof) & (c < ndof)
    return (np.concatenate([rows, r[keep]]), np.concatenate([cols, c[keep]]),
            np.concatenate([np.asarray(vals, dtype=float), np.zeros(int(keep.sum()))]))


def split_at_columns(csr, lo, hi, index_dtype=np.int32):
    """The CSR rows `csr` (scipy, sorted columns, shape (nrows, ncols)) as the two
    blocks of PETSc's MPIAIJ matrix: ((diag_ptr, diag_cols, diag_vals), (off_ptr,
    off_cols, off_vals)), the entries in the columns [lo, hi) (numbered from lo) and
    the others (global columns), index arrays of index_dtype, columns sorted within
    each row.  With the kernels (use_kernels) csr's arrays are consumed: the
    diagonal block is written over them (its arrays are views of them)."""
    nrows = csr.shape[0]
    indptr = np.require(csr.indptr, dtype=index_dtype, requirements=["C", "W"])
    cols = np.require(csr.indices, dtype=index_dtype, requirements=["C", "W"])
    vals = _float_array(csr.data)
    if use_kernels(csr.shape[1]):
        kernel = _summation_module()
        off_ptr = np.zeros(nrows + 1, dtype=index_dtype)
        kernel.count_outside(indptr, cols, lo, hi, off_ptr)
        np.cumsum(off_ptr, out=off_ptr)
        n_off = int(off_ptr[-1])
        off_cols, off_vals = np.empty(n_off, dtype=index_dtype), np.empty(n_off)
        diag_ptr = np.empty(nrows + 1, dtype=index_dtype)
        kernel.split_at_columns(indptr, cols, vals, lo, hi, diag_ptr, off_ptr, off_cols, off_vals)
        n_diag = int(diag_ptr[-1])
        allocator.release_tail(cols, n_diag)  # the moved entries' room
        allocator.release_tail(vals, n_diag)
        return (diag_ptr, cols[:n_diag], vals[:n_diag]), (off_ptr, off_cols, off_vals)
    row = np.repeat(np.arange(nrows), np.diff(indptr))
    inside = (cols >= lo) & (cols < hi)
    blocks = []
    for keep, shift in ((inside, lo), (~inside, 0)):
        ptr = np.zeros(nrows + 1, dtype=index_dtype)
        np.cumsum(np.bincount(row[keep], minlength=nrows), out=ptr[1:])
        blocks.append((ptr, (cols[keep] - shift).astype(index_dtype), vals[keep]))
    return tuple(blocks)


def ghost_index_type(ndof):
    """The integer type of the global DOF numbers of ghost contributions: int32 while
    they fit (half the bytes to keep and to send), else int64."""
    return np.int32 if ndof < 2**31 else np.int64


class OwnedRows:
    """Accumulates COO contributions for the DOF rows [lo, hi) of this rank;
    `kernels` (use_kernels(ndof, dim)): split and sum them, and form the products of
    add_product, with core.product_kernel.  In 2D the products are padded to whole
    node blocks of dim DOFs (WHOLE_BLOCK_DIMS; the kernel product writes its node
    blocks whole, the numpy path pads the summed rows instead: the same pattern).
    The kernels' pieces keep global row numbers of ghost_index_type: a product's rows
    ascend, so its owned rows are one slice of it, kept without a copy, as row blocks
    (row numbers, row starts, cols, vals: summation_kernel.csr_from_pieces)."""

    def __init__(self, lo, hi, ndof, dim=2):
        self.lo, self.hi, self.ndof, self.dim = lo, hi, ndof, dim
        self.workspace = np.empty(ndof + 1, dtype=np.int64)  # for compressed_product
        self.kernels = use_kernels(ndof, dim)
        self._own = []
        self._ghost = []
        self._counts = None  # entries of each owned row r at r - lo + 1 (kernels)
        self._pad_summed = False  # whole node blocks made in owned_csr (numpy path)

    def add(self, rows, cols, vals):
        """Add global COO contributions (rows anywhere; duplicates allowed)."""
        if self.kernels:
            n = len(rows)
            if n == 0:
                return
            index = ghost_index_type(self.ndof)
            own = np.empty(n, dtype=index), np.empty(n, dtype=index), np.empty(n)
            n_own = _summation_module().split_owned(rows, cols, vals, self.lo, self.hi, *own, self._row_counts())
            if n_own == n:
                self._own.append(own)
                return
            self._own.append(tuple(a[:n_own].copy() for a in own))
        mine = (rows >= self.lo) & (rows < self.hi)
        if not self.kernels:
            self._own.append(((rows[mine] - self.lo).astype(np.int32), cols[mine].astype(np.int32), vals[mine]))
        if not np.all(mine):
            index = ghost_index_type(self.ndof)
            self._ghost.append((rows[~mine].astype(index), cols[~mine].astype(index), vals[~mine]))

    def _row_counts(self):
        if self._counts is None:
            self._counts = np.zeros(self.hi - self.lo + 1, dtype=np.int64)
        return self._counts

    def add_product(self, b, weights, D):
        """Add a chunk's B^T (W (x) D) B (compressed_product's arguments; b may also be
        core.cell_blocks.CellBlocks)."""
        whole = self.dim in WHOLE_BLOCK_DIMS
        if not self.kernels and isinstance(b, CellBlocks):
            b = b.tocsr()
        if not self.kernels:
            self._pad_summed = whole  # the numpy path pads the summed rows (owned_csr)
            self.add(*scipy_product(b, weights, D, self.ndof, self.workspace))
            return
        if whole and COLUMN_GROUP != self.dim:
            raise ValueError(f"whole node blocks of {self.dim} DOFs need the column group {self.dim}")
        index = ghost_index_type(self.ndof)
        product = kernel_cell_product if isinstance(b, CellBlocks) else kernel_product
        rows, starts, cols, vals = product(b, weights, D, self.ndof, self.workspace, whole, index, row_blocks=True)
        if len(cols) == 0:
            return
        # the rows ascend: the owned ones are one slice, kept as row blocks (no row per entry)
        start, stop = np.searchsorted(rows, (self.lo, self.hi))
        if start < stop:
            a, b = starts[start], starts[stop]
            _summation_module().count_row_blocks(rows[start:stop], starts[start:stop + 1], self._row_counts(), self.lo)
            self._own.append((rows[start:stop], starts[start:stop + 1] - a, cols[a:b], vals[a:b]))
        for first, end in ((0, start), (stop, len(rows))):
            a, b = starts[first], starts[end]
            if a < b:
                ghost_rows = np.repeat(rows[first:end], np.diff(starts[first:end + 1])).astype(index)
                self._ghost.append((ghost_rows, cols[a:b].copy(), vals[a:b].copy()))

    def ghosts(self):
        """(rows, cols, vals) of the contributions to rows of other ranks, global DOF
        numbers of ghost_index_type(ndof); the pieces are freed as they are copied and
        their memory handed back (core/allocator.py)."""
        index = ghost_index_type(self.ndof)
        total = sum(len(part[0]) for part in self._ghost)
        out = np.empty(total, dtype=index), np.empty(total, dtype=index), np.empty(total)
        start = 0
        while self._ghost:
            part = self._ghost.pop(0)
            n = len(part[0])
            for target, values in zip(out, part):
                target[start:start + n] = values
            start += n
            del part
        allocator.release_free_heap()  # the copied pieces' memory
        return out

    def owned_csr(self, extra=None):
        """CSR (hi - lo, ndof) of the owned rows, duplicates summed, columns sorted;
        `extra` = (rows, cols, vals) in global rows (e.g. received ghosts) is added.
        Frees the pieces."""
        if extra is not None and len(extra[0]):
            r, c, v = extra
            if self.kernels:
                index = ghost_index_type(self.ndof)
                self._own.append((r.astype(index, copy=False), c.astype(index, copy=False), v))
                if self._counts is not None:
                    _summation_module().count_rows(self._own[-1][0], self._counts, self.lo)
            else:
                self._own.append(((r - self.lo).astype(np.int32), c.astype(np.int32, copy=False), v))
        if self.kernels:
            pieces, self._own = self._own, []
            counts, self._counts = self._counts, None
            return _summation_module().csr_from_pieces(pieces, (self.hi - self.lo, self.ndof), counts, self.lo)
        rows, cols, vals = _concat(self._own)
        self._own = []
        m = sp.coo_matrix((vals, (rows, cols)), shape=(self.hi - self.lo, self.ndof)).tocsr()
        m.sum_duplicates()  # (tocsr has summed and sorted: no-ops, kept as the contract)
        m.sort_indices()
        if self._pad_summed:  # whole node blocks, their zeros kept (as pad_node_blocks)
            m = m.tobsr(blocksize=(self.dim, self.dim)).tocsr()
        return m


def _concat(parts):
    if not parts:
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64), np.zeros(0)
    return tuple(np.concatenate(x) for x in zip(*parts))
