"""Compiled (numba) summation of COO pieces into the CSR rows a rank owns (the scipy
reference is core.rowsum.OwnedRows; the pieces come from core.product_kernel).

csr_from_pieces: COO pieces (rows, columns, values) -> CSR with sorted
columns and duplicates summed: a counting sort by row, piece after piece (no
concatenated copy; a piece's runs of one row are copied at once), then each row
sorted in place by merging its ascending runs (pieces of chunk_product are sorted
within their rows: a row is one run per piece that touches it; insertion sort,
quadratic in the inversions, took 4x longer on indentation_0050k) and its adjacent
duplicates summed.

split_at_columns: the summed rows split in place into the columns a rank owns and
the others (the two CSR blocks PETSc's MPIAIJ matrix is made of).
"""

import numpy as np
import scipy.sparse as sp
from .lazy_jit import njit  # numba's, or the build ahead of time (core.aot_kernels)

from . import allocator

# csr_from_pieces hands the placed pieces' memory back this many times on the way
# (core/allocator.py), so that they and the CSR rows are not resident at once
RELEASES = 32


@njit(cache=True)
def split_owned(rows, cols, vals, lo, hi, own_rows, own_cols, own_vals, counts):
    """The entries of rows [lo, hi) as (rows, cols, vals) into the own_* arrays (as
    long as rows), counted by row into counts[row - lo + 1]; returns their number."""
    n = 0
    for e in range(len(rows)):
        r = rows[e]
        if lo <= r < hi:
            own_rows[n] = r
            own_cols[n] = cols[e]
            own_vals[n] = vals[e]
            counts[r - lo + 1] += 1
            n += 1
    return n


@njit(cache=True)
def _run_end(rows, e):
    """The end of the run of entries of row rows[e] that starts at e."""
    stop = e + 1
    while stop < len(rows) and rows[stop] == rows[e]:
        stop += 1
    return stop


@njit(cache=True)
def count_rows(rows, counts, offset=0):
    """counts[r - offset + 1] += number of entries of row r in rows (runs of one row at
    once)."""
    e = 0
    while e < len(rows):
        stop = _run_end(rows, e)
        counts[rows[e] - offset + 1] += stop - e
        e = stop


def count_row_blocks(rows, starts, counts, offset=0):
    """counts[r - offset + 1] += the entries of row r of a piece of row blocks (rows
    distinct, row starts `starts`): count_rows for row blocks."""
    counts[rows - offset + 1] += np.diff(starts)


@njit(cache=True)
def _scatter_rows(rows, cols, vals, offset, fill, out_cols, out_vals):
    """Place the COO entries at fill[row - offset] (then advanced) in out_cols,
    out_vals: a stable counting-sort pass by row, copying runs of one row at once (a
    product of chunk_product is one run per row)."""
    e = 0
    while e < len(rows):
        r = rows[e]
        stop = _run_end(rows, e)
        x = fill[r - offset]
        for y in range(stop - e):
            out_cols[x + y] = cols[e + y]
            out_vals[x + y] = vals[e + y]
        fill[r - offset] = x + stop - e
        e = stop


@njit(cache=True)
def _scatter_row_blocks(rows, starts, cols, vals, offset, fill, out_cols, out_vals):
    """Place the entries of each row rows[i] (cols / vals[starts[i]:starts[i + 1]])
    at fill[rows[i] - offset] (then advanced) in out_cols, out_vals: _scatter_rows
    for a piece of row blocks."""
    for i in range(len(rows)):
        a, n = starts[i], starts[i + 1] - starts[i]
        x = fill[rows[i] - offset]
        for y in range(n):
            out_cols[x + y] = cols[a + y]
            out_vals[x + y] = vals[a + y]
        fill[rows[i] - offset] = x + n


@njit(cache=True)
def _merge_runs(cols, vals, start, stop, tmp_cols, tmp_vals):
    """Sort cols[start:stop] (vals along) by merging its ascending runs pairwise
    (natural merge sort; a row of the summation is a few runs, one per piece)."""
    while True:
        # one pass: merge runs 1+2, 3+4, ... into tmp, then copy back
        merged_any = False
        a = start
        while a < stop:
            mid = a + 1
            while mid < stop and cols[mid] >= cols[mid - 1]:
                mid += 1
            if mid == stop:
                for x in range(a, stop):
                    tmp_cols[x - start] = cols[x]
                    tmp_vals[x - start] = vals[x]
                break
            end = mid + 1
            while end < stop and cols[end] >= cols[end - 1]:
                end += 1
            i, j, o = a, mid, a - start
            while i < mid and j < end:
                if cols[j] < cols[i]:
                    tmp_cols[o] = cols[j]
                    tmp_vals[o] = vals[j]
                    j += 1
                else:
                    tmp_cols[o] = cols[i]
                    tmp_vals[o] = vals[i]
                    i += 1
                o += 1
            while i < mid:
                tmp_cols[o] = cols[i]
                tmp_vals[o] = vals[i]
                i += 1
                o += 1
            while j < end:
                tmp_cols[o] = cols[j]
                tmp_vals[o] = vals[j]
                j += 1
                o += 1
            merged_any = True
            a = end
        for x in range(start, stop):
            cols[x] = tmp_cols[x - start]
            vals[x] = tmp_vals[x - start]
        if not merged_any:
            return


@njit(cache=True)
def _sum_rows(indptr, cols, vals, out_ptr):
    """Sort each row cols/vals[indptr[r]:indptr[r+1]] by column in place, sum its
    duplicates and move it down to out_ptr[r] (filled, (nrows + 1,)): the first
    out_ptr[-1] entries of cols, vals are then the CSR arrays."""
    nrows = len(indptr) - 1
    longest = 0
    for r in range(nrows):
        longest = max(longest, indptr[r + 1] - indptr[r])
    tmp_cols = np.empty(longest, dtype=cols.dtype)
    tmp_vals = np.empty(longest)
    out_ptr[0] = 0
    n = 0
    for r in range(nrows):
        start, stop = indptr[r], indptr[r + 1]
        for x in range(start + 1, stop):
            if cols[x] < cols[x - 1]:
                _merge_runs(cols, vals, start, stop, tmp_cols, tmp_vals)
                break
        row_start = n
        for x in range(start, stop):
            if n > row_start and cols[n - 1] == cols[x]:
                vals[n - 1] += vals[x]
            else:
                cols[n] = cols[x]
                vals[n] = vals[x]
                n += 1
        out_ptr[r + 1] = n


@njit(cache=True)
def count_outside(indptr, cols, lo, hi, off_ptr):
    """off_ptr[r + 1] = the entries of CSR row r whose columns lie outside [lo, hi)
    (off_ptr (nrows + 1,), zeroed)."""
    for r in range(len(indptr) - 1):
        n = 0
        for x in range(indptr[r], indptr[r + 1]):
            if cols[x] < lo or cols[x] >= hi:
                n += 1
        off_ptr[r + 1] = n


@njit(cache=True)
def split_at_columns(indptr, cols, vals, lo, hi, diag_ptr, off_ptr, off_cols, off_vals):
    """Split CSR rows (indptr, cols, vals) at the columns [lo, hi), in place: each
    row's entries inside them move, in their order, to the front of cols / vals as
    cols - lo (their row starts into diag_ptr (nrows + 1,)); the others go to
    off_cols / off_vals at the row starts off_ptr (cumulated count_outside).  In
    place because an entry never moves up (PETSc's MPIAIJ diagonal and
    off-diagonal blocks, core.rowsum.split_at_columns)."""
    n = 0
    diag_ptr[0] = 0
    for r in range(len(indptr) - 1):
        o = off_ptr[r]
        for x in range(indptr[r], indptr[r + 1]):
            c = cols[x]
            if lo <= c < hi:
                cols[n] = c - lo
                vals[n] = vals[x]
                n += 1
            else:
                off_cols[o] = c
                off_vals[o] = vals[x]
                o += 1
        diag_ptr[r + 1] = n


def csr_from_pieces(pieces, shape, counts=None, row_offset=0):
    """CSR `shape` with sorted columns and duplicates summed of the pieces, a list of
    COO (rows, cols, vals) (integer, integer, float64) or row blocks (rows (m,),
    row starts (m + 1,) (int64, int64; distinct rows), cols, vals), the rows numbered
    from row_offset (the first owned row); the list is emptied as the pieces are placed
    (their memory freed on the way).  counts: the entries of each row r of all the
    pieces at r - row_offset + 1 ((nrows + 1,), e.g. from split_owned; modified),
    else counted here."""
    nrows, ncols = shape
    if counts is None:
        counts = np.zeros(nrows + 1, dtype=np.int64)
        for piece in pieces:
            if len(piece) == 4:
                count_row_blocks(piece[0], piece[1], counts, row_offset)
            else:
                count_rows(piece[0], counts, row_offset)
    indptr = np.cumsum(counts, out=counts)
    total = int(indptr[-1])
    index_type = np.int32 if max(total, ncols) < 2**31 else np.int64
    cols_out = np.empty(total, dtype=index_type)
    vals_out = np.empty(total)
    fill = indptr[:-1].copy()
    release_every = max(1, len(pieces) // RELEASES)
    placed = 0
    while pieces:
        piece = pieces.pop(0)
        if len(piece) == 4:
            _scatter_row_blocks(*piece, row_offset, fill, cols_out, vals_out)
        else:
            _scatter_rows(*piece, row_offset, fill, cols_out, vals_out)
        del piece
        placed += 1
        if placed % release_every == 0:  # the placed pieces' memory back to the system
            allocator.release_free_heap()
    del fill
    out_ptr = np.empty(nrows + 1, dtype=np.int64)
    _sum_rows(indptr, cols_out, vals_out, out_ptr)
    nnz = int(out_ptr[-1])
    allocator.release_tail(cols_out, nnz)  # the duplicates' room: not needed any more
    allocator.release_tail(vals_out, nnz)
    m = sp.csr_matrix((vals_out[:nnz], cols_out[:nnz], out_ptr.astype(index_type)), shape=shape, copy=False)
    m.has_sorted_indices = True
    m.has_canonical_format = True
    return m
