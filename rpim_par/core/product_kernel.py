"""Compiled (numba) chunk products B^T (W (x) D) B (the owned rows are summed by
core.summation_kernel).

The scipy reference is core.rowsum (compressed_product, OwnedRows); these kernels
compute the same entries, to round-off, without scipy's intermediate matrices.

chunk_product, for a chunk's strain operator b (k rows per evaluation point):
  1. columns are handled in groups c // group (a node's DOFs with group = dim),
     numbered locally (the chunk's distinct groups, ascending; the dummy column
     ndof left out): fewer, denser index operations, same entries;
  2. per point p, its groups (the union over its k rows, ascending) and the dense
     blocks w_p B_p and D_p B_p, (k, group n_p);
  3. Gustavson's row-by-row product: row group a is the sum over the points
     holding a of (w_p B_p[:, a])^T (D_p B_p); its column groups are marked in a
     bitmap and read back in order, the blocks accumulated into them (dense-row
     accumulator).  With symmetric D_p only the upper triangle is computed and the
     lower one is its transpose.
  Output: CSR rows (row blocks) or COO, rows ascending, columns sorted within a row, exact zeros dropped
  (as scipy's sparse product drops them).
cell_block_product does stages 1 and 2 from dense cell blocks (core.cell_blocks:
each point's sorted nodes and rows, as the smoothed operator kernel makes them)
instead of a CSR, and stage 3 the same way: the same entries to the bit.

The large arrays are allocated in Python and passed to the compiled stages, the
work arrays of the products kept from one chunk to the next (_Scratch): numba's own
allocations of a few MB page-fault on every call (measured: 6 MB allocated and
written in a compiled loop, 0.9 ms and 290 page faults per call; by numpy 0.6 ms
and none), and fresh work arrays cost a third of the products' time.
"""

import numpy as np
from .lazy_jit import njit  # numba's, or the build ahead of time (core.aot_kernels)

# Hot loops index with unsigned integers (U): numba handles negative signed
# indices, a compare per access that also keeps LLVM from vectorising (measured: an
# axpy of 24 doubles at a computed offset, 22 ns signed, 7 ns unsigned).
U = np.uint64

# The bitmap of a row's column groups is read back word by word when its span is
# at most this many words per distinct group; otherwise the groups are sorted.
BITMAP_WORDS_PER_GROUP = 4

# Work arrays of the products are kept between calls up to this size each (bytes):
# fresh ones page-fault when first written (measured on indentation_0050k chunks:
# a third of the kernel's time), kept ones do not; larger ones (a one-off product,
# e.g. the volumetric rows of all cells) are not kept.
SCRATCH_KEEP_BYTES = 64 << 20

# index of the lowest set bit of a 64-bit word w: _BIT_INDEX[(w & -w) * _DE_BRUIJN >> 58]
_DE_BRUIJN = np.uint64(0x03F79D71B4CB0A89)
_BIT_INDEX = np.zeros(64, dtype=np.int64)
for _i in range(64):
    _BIT_INDEX[((1 << _i) * int(_DE_BRUIJN) % (1 << 64)) >> 58] = _i


@njit(cache=True)
def _local_groups(indices, ndof, shift, workspace, first, local):
    """Column groups of a chunk: the sorted distinct groups c >> shift of the real
    columns c < ndof into first[:n] (returns n), and the position of each entry's
    group among them into local (n for an entry of the dummy column).  workspace:
    int64 scratch (ndof + 1,) (overwritten).  (Groups of 2**shift columns: a shift,
    where a division by a variable group size costs ~25 cycles.)"""
    dummy = ((ndof - 1) >> shift) + 1  # larger than every real group, at most ndof
    for e in range(len(indices)):
        c = indices[e]
        g = c >> shift if c < ndof else dummy
        local[e] = g
        workspace[g] = e
    n = 0
    for e in range(len(indices)):
        g = local[e]
        if g != dummy and workspace[g] == e:
            first[n] = g
            n += 1
    first[:n].sort()
    for i in range(n):
        workspace[first[i]] = i
    workspace[dummy] = n
    for e in range(len(indices)):
        local[e] = workspace[local[e]]
    return n


@njit(cache=True)
def _point_sizes(indptr, local, nloc, k, mark, pc_ptr):
    """Number of distinct groups of each point (its k rows) into pc_ptr as offsets
    (pc_ptr[0] = 0); returns the largest.  mark: int64 scratch (nloc,)."""
    mark[:] = -1
    pc_ptr[0] = 0
    widest = 0
    for p in range(len(pc_ptr) - 1):
        n_p = 0
        for e in range(indptr[k * p], indptr[k * p + k]):
            g = local[e]
            if g < nloc and mark[g] != p:
                mark[g] = p
                n_p += 1
        pc_ptr[p + 1] = pc_ptr[p] + n_p
        widest = max(widest, n_p)
    return widest


@njit(cache=True)
def _point_blocks(data, indices, indptr, local, nloc, weights, D, k, shift, pc_ptr, mark, slot, bp,
                  pc_col, wb, db):
    """Each point's groups (ascending) into pc_col[pc_ptr[p]:pc_ptr[p+1]] (n_p of
    them) and its dense blocks w_p B_p, D_p B_p into wb, db: (k, group n_p)
    row-major from k group pc_ptr[p], column group t + o for member o of the
    point's t-th group.  Dummy-column entries (local == nloc) are left out.
    D: (1, k, k) or (npoints, k, k); groups of 2**shift columns; mark, slot: int64
    scratch (nloc,); bp: float scratch (k group widest,)."""
    per_point_D = D.shape[0] > 1
    group = 1 << shift
    uk, ug = U(k), U(group)
    member = U(group - 1)
    mark[:] = -1
    for p in range(len(weights)):
        start = pc_ptr[p]
        n_p = 0
        for e in range(U(indptr[k * p]), U(indptr[k * p + k])):
            g = local[e]
            if g < nloc and mark[g] != p:
                mark[g] = p
                pc_col[start + n_p] = g
                n_p += 1
        for i in range(start + 1, start + n_p):  # insertion sort of the point's groups
            g = pc_col[i]
            j = i - 1
            while j >= start and pc_col[j] > g:
                pc_col[j + 1] = pc_col[j]
                j -= 1
            pc_col[j + 1] = g
        for t in range(n_p):
            slot[pc_col[start + t]] = t
        width = ug * U(n_p)
        for x in range(uk * width):
            bp[x] = 0.0
        for i in range(uk):
            row = i * width
            for e in range(U(indptr[uk * U(p) + i]), U(indptr[uk * U(p) + i + U(1)])):
                g = local[e]
                if g < nloc:
                    bp[row + ug * U(slot[g]) + (U(indices[e]) & member)] += data[e]
        _weigh(bp, width, weights[p], D, p if per_point_D else 0, k, uk * ug * U(start), wb, db)


@njit(cache=True)
def _weigh(bp, width, w, D, d, k, base, wb, db):
    """A point's dense blocks from its rows bp (k, width): w bp into wb and D[d] bp
    into db, row-major from `base` (unsigned offsets)."""
    uk = U(k)
    for i in range(uk):
        row = base + i * width
        for t in range(width):
            wb[row + t] = w * bp[i * width + t]
            db[row + t] = 0.0
        for j in range(uk):
            dij = D[d, i, j]
            if dij != 0.0:
                for t in range(width):
                    db[row + t] += dij * bp[j * width + t]


@njit(cache=True)
def _cell_groups(cell_nodes, dim, shift, workspace, first, local):
    """_local_groups for cell blocks (core.cell_blocks.CellBlocks): the sorted
    distinct groups (dim node + a) >> shift of the cells' columns into first[:n]
    (returns n) and the position of each column's group among them into local
    (dim len(cell_nodes),: column dim x + a is axis a of node entry x)."""
    for x in range(len(cell_nodes)):
        for a in range(dim):
            g = (dim * cell_nodes[x] + a) >> shift
            local[dim * x + a] = g
            workspace[g] = dim * x + a
    n = 0
    for e in range(dim * len(cell_nodes)):
        g = local[e]
        if workspace[g] == e:
            first[n] = g
            n += 1
    first[:n].sort()
    for i in range(n):
        workspace[first[i]] = i
    for e in range(dim * len(cell_nodes)):
        local[e] = workspace[local[e]]
    return n


@njit(cache=True)
def _cell_point_sizes(node_ptr, local, dim, pc_ptr):
    """_point_sizes for cell blocks: a cell's column groups ascend (its nodes do), so
    its distinct groups are the runs of local; returns the most of a cell."""
    pc_ptr[0] = 0
    widest = 0
    for p in range(len(node_ptr) - 1):
        n_p = 0
        previous = -1
        for e in range(dim * node_ptr[p], dim * node_ptr[p + 1]):
            if local[e] != previous:
                previous = local[e]
                n_p += 1
        pc_ptr[p + 1] = pc_ptr[p] + n_p
        widest = max(widest, n_p)
    return widest


@njit(cache=True)
def _cell_point_blocks(node_ptr, cell_nodes, blocks, local, dim, weights, D, k, shift, pc_ptr, bp, pc_col, wb, db):
    """_point_blocks for cell blocks: each cell's groups into pc_col and its dense
    blocks w B, D B into wb, db, the cell's columns (k rows of m dim entries from
    k dim node_ptr[p] in blocks) placed in its groups' slots (bp: float scratch
    (k group widest,))."""
    per_point_D = D.shape[0] > 1
    group = 1 << shift
    ug, uk = U(group), U(k)
    member = U(group - 1)
    for p in range(len(weights)):
        start = pc_ptr[p]
        width = ug * U(pc_ptr[p + 1] - start)
        for x in range(uk * width):
            bp[x] = 0.0
        e0 = dim * node_ptr[p]
        ncols = U(dim * node_ptr[p + 1] - e0)
        source = uk * U(e0)
        t = -1
        previous = -1
        for x in range(node_ptr[p], node_ptr[p + 1]):
            for a in range(dim):
                e = dim * x + a
                if local[e] != previous:
                    previous = local[e]
                    t += 1
                    pc_col[start + t] = previous
                column = ug * U(t) + (U(dim * cell_nodes[x] + a) & member)
                j = U(e - e0)
                for i in range(uk):
                    bp[i * width + column] += blocks[source + i * ncols + j]
        _weigh(bp, width, weights[p], D, p if per_point_D else 0, k, uk * ug * U(start), wb, db)


@njit(cache=True)
def _points_of_groups(pc_ptr, pc_col, col_ptr, col_point, col_pos):
    """The transpose of the point-group incidence: for local group a, the points
    holding it into col_point[col_ptr[a]:col_ptr[a+1]] (ascending) and its position
    among each one's groups into col_pos.  col_ptr (nloc + 1,) is filled."""
    nloc = len(col_ptr) - 1
    col_ptr[:] = 0
    for x in range(pc_ptr[len(pc_ptr) - 1]):
        col_ptr[pc_col[x] + 1] += 1
    for a in range(nloc):
        col_ptr[a + 1] += col_ptr[a]
    fill = col_ptr[:-1].copy()
    for p in range(len(pc_ptr) - 1):
        for t in range(pc_ptr[p + 1] - pc_ptr[p]):
            a = pc_col[pc_ptr[p] + t]
            col_point[fill[a]] = p
            col_pos[fill[a]] = t
            fill[a] += 1


@njit(cache=True)
def _product_rows(pc_ptr, pc_col, wb, db, widest, col_ptr, col_point, col_pos, k, group, upper,
                  row_ptr, out_col, out_val):
    """Gustavson's product, one local row group a at a time: rows group a + r are
    sum over the points p holding a of (w B_p[:, a r])^T (D B_p); upper: only the
    column groups >= a (a point's groups ascend, so those from a's position on).
    Fills row_ptr (nloc + 1,), out_col (local column groups of row group a at
    row_ptr[a]:row_ptr[a+1], ascending) and out_val (one (group, group) block per
    out_col entry, row-major); out_col must hold the sum over (a, p) of the groups
    visited, out_val group^2 times that.  Returns the number of blocks."""
    nloc = len(row_ptr) - 1
    uk, ug = U(k), U(group)
    gg = ug * ug
    bitmap = np.zeros(nloc // 64 + 1, dtype=np.uint64)
    slot = np.empty(nloc, dtype=np.uint64)
    acc = np.empty(group * widest)  # a block row (column groups of a point)
    acc_1 = np.empty(group * widest)  # the second one (group 2)
    row_ptr[0] = 0
    count = 0
    for a in range(nloc):
        # symbolic: the row group's distinct column groups, new ones appended
        for x in range(col_ptr[a], col_ptr[a + 1]):
            p = col_point[x]
            first_t = pc_ptr[p] + col_pos[x] if upper else pc_ptr[p]
            for y in range(first_t, pc_ptr[p + 1]):
                c = pc_col[y]
                bit = np.uint64(1) << np.uint64(c & 63)
                if not bitmap[c >> 6] & bit:
                    bitmap[c >> 6] |= bit
                    out_col[count] = c
                    count += 1
        start_a = row_ptr[a]
        n_a = count - start_a
        lo, hi = nloc, 0
        for y in range(start_a, count):
            lo = min(lo, out_col[y])
            hi = max(hi, out_col[y])
        if n_a > 0 and (hi >> 6) - (lo >> 6) < BITMAP_WORDS_PER_GROUP * n_a:
            n = start_a  # read the bitmap back in order
            for word in range(lo >> 6, (hi >> 6) + 1):
                bits = bitmap[word]
                bitmap[word] = np.uint64(0)
                while bits:
                    low = bits & (~bits + np.uint64(1))
                    out_col[n] = (word << 6) + _BIT_INDEX[(low * _DE_BRUIJN) >> np.uint64(58)]
                    n += 1
                    bits ^= low
        else:  # a scattered row: sort its groups
            out_col[start_a:count].sort()
            for y in range(start_a, count):
                bitmap[out_col[y] >> 6] = np.uint64(0)
        for y in range(start_a, count):
            slot[out_col[y]] = gg * U(y)
        for y in range(gg * U(start_a), gg * U(count)):
            out_val[y] = 0.0
        row_ptr[a + 1] = count
        # numeric: the points' block rows accumulated into the row group
        for x in range(col_ptr[a], col_ptr[a + 1]):
            p = col_point[x]
            start = U(pc_ptr[p])
            n_p = U(pc_ptr[p + 1]) - start
            first_t = U(col_pos[x]) if upper else U(0)
            width = ug * n_p
            base = uk * ug * start
            m = width - ug * first_t
            if group == 2:  # both rows of the group in one sweep (measured 23% faster)
                t_a = U(2) * U(col_pos[x])
                for t in range(m):
                    acc[t] = 0.0
                    acc_1[t] = 0.0
                for i in range(uk):
                    row = base + i * width
                    c0 = wb[row + t_a]
                    c1 = wb[row + t_a + U(1)]
                    row += U(2) * first_t
                    if c0 != 0.0 and c1 != 0.0:
                        for t in range(m):
                            dv = db[row + t]
                            acc[t] += c0 * dv
                            acc_1[t] += c1 * dv
                    elif c0 != 0.0:
                        for t in range(m):
                            acc[t] += c0 * db[row + t]
                    elif c1 != 0.0:
                        for t in range(m):
                            acc_1[t] += c1 * db[row + t]
                for t in range(n_p - first_t):
                    y = slot[pc_col[start + first_t + t]]
                    out_val[y] += acc[U(2) * t]
                    out_val[y + U(1)] += acc[U(2) * t + U(1)]
                    out_val[y + U(2)] += acc_1[U(2) * t]
                    out_val[y + U(3)] += acc_1[U(2) * t + U(1)]
                continue
            for r in range(ug):
                t_a = ug * U(col_pos[x]) + r
                for t in range(m):
                    acc[t] = 0.0
                for i in range(uk):
                    coef = wb[base + i * width + t_a]
                    if coef != 0.0:
                        row = base + i * width + ug * first_t
                        for t in range(m):
                            acc[t] += coef * db[row + t]
                for t in range(n_p - first_t):
                    y = slot[pc_col[start + first_t + t]] + ug * r
                    for s in range(ug):
                        out_val[y + s] += acc[ug * t + s]
    return count


@njit(cache=True)
def _transposed_blocks(row_ptr, out_col, low_ptr, low_end, low_block, low_row):
    """For an upper-triangle block product: the strictly upper blocks (c, a), c < a,
    listed by a in ascending c: low_block[low_ptr[a]:low_end[a]] the block, low_row
    the row group c.  low_ptr (nloc + 1,), low_end (nloc,) are filled."""
    nloc = len(row_ptr) - 1
    low_ptr[:] = 0
    for y in range(row_ptr[nloc]):
        low_ptr[out_col[y] + 1] += 1
    for a in range(nloc):
        low_ptr[a + 1] += low_ptr[a]
    low_end[:] = low_ptr[:-1]
    for c in range(nloc):
        for y in range(row_ptr[c], row_ptr[c + 1]):
            a = out_col[y]
            if a != c:
                low_block[low_end[a]] = y
                low_row[low_end[a]] = c
                low_end[a] += 1


@njit(cache=True)
def _block_kept(out_val, y, gg, whole):
    """Whether block y of _product_rows is written: always when not `whole` (its
    entries are then kept one by one if nonzero), else if any entry is nonzero."""
    if not whole:
        return True
    for x in range(gg * y, gg * y + gg):
        if out_val[x] != 0.0:
            return True
    return False


@njit(cache=True)
def _count_entries(first, row_ptr, out_col, out_val, ndof, group, upper, whole, row_count):
    """Entries per row (local row group a, member r) that _global_rows writes into
    row_count[group a + r] (zeroed here): nonzero (whole: every entry of a block
    with a nonzero one), within ndof; with upper an off-diagonal block also counts,
    transposed, in the rows of its column group."""
    row_count[:] = 0
    gg = group * group
    for a in range(len(row_ptr) - 1):
        for y in range(row_ptr[a], row_ptr[a + 1]):
            if not _block_kept(out_val, y, gg, whole):
                continue
            c = out_col[y]
            for r in range(group):
                for s in range(group):
                    if ((whole or out_val[gg * y + group * r + s] != 0.0) and group * first[a] + r < ndof
                            and group * first[c] + s < ndof):
                        row_count[group * a + r] += 1
                        if upper and c != a:
                            row_count[group * c + s] += 1


@njit(cache=True)
def _global_rows(first, row_ptr, out_col, out_val, ndof, group, upper, whole, low_ptr, low_end, low_block,
                 low_row, row_start, cols, vals):
    """The blocks of _product_rows as the (cols, vals) of the CSR rows row_start, in global numbering
    (first: the global group of each local one), exact zeros dropped (whole: a
    block with a nonzero entry is written whole, its zeros kept; an all-zero block
    is dropped) and entries past ndof dropped, rows ascending, columns sorted within
    a row; upper: the blocks are the upper triangle of a symmetric matrix, the lower
    one their transpose (_transposed_blocks).  row_start (group nloc,): the first
    output entry of each local row (prefix sums of _count_entries); overwritten.
    The rows of a group are written together, so each block is read once."""
    if whole and group == 2 and ndof % 2 == 0:
        _whole_pairs(first, row_ptr, out_col, out_val, upper, low_ptr, low_end, low_block, low_row, row_start,
                     cols, vals)
        return
    nloc = len(row_ptr) - 1
    ug, undof = U(group), U(ndof)
    gg = ug * ug
    for a in range(nloc):
        rbase = ug * U(first[a])
        cursor = row_start[group * a:group * a + group]
        if upper:
            for x in range(low_ptr[a], low_end[a]):
                y = U(low_block[x])
                if not _block_kept(out_val, y, gg, whole):
                    continue
                cbase = ug * U(first[low_row[x]])
                for s in range(ug):
                    if cbase + s >= undof:
                        continue
                    for r in range(ug):
                        v = out_val[gg * y + ug * s + r]  # the transposed block
                        if (whole or v != 0.0) and rbase + r < undof:
                            n = cursor[r]
                            cols[n] = cbase + s
                            vals[n] = v
                            cursor[r] = n + 1
        for y in range(U(row_ptr[a]), U(row_ptr[a + 1])):
            if not _block_kept(out_val, y, gg, whole):
                continue
            cbase = ug * U(first[out_col[y]])
            for r in range(ug):
                if rbase + r >= undof:
                    continue
                for s in range(ug):
                    v = out_val[gg * y + ug * r + s]
                    if (whole or v != 0.0) and cbase + s < undof:
                        n = cursor[r]
                        cols[n] = cbase + s
                        vals[n] = v
                        cursor[r] = n + 1


@njit(cache=True)
def _whole_pairs(first, row_ptr, out_col, out_val, upper, low_ptr, low_end, low_block, low_row, row_start, cols,
                 vals):
    """_global_rows for whole 2 x 2 blocks and an even ndof (2D node blocks): every
    column of a real group is below ndof, so a kept block is written as two entries
    in each of its two rows without a test per entry (the same entries in the same
    order; measured 1.5x faster than the general loops, benchmarks/rank_stiffness.py)."""
    for a in range(len(row_ptr) - 1):
        n0, n1 = row_start[2 * a], row_start[2 * a + 1]
        if upper:
            for x in range(low_ptr[a], low_end[a]):
                y = U(low_block[x])
                if not _block_kept(out_val, y, U(4), True):
                    continue
                c = 2 * first[low_row[x]]
                v = U(4) * y
                cols[n0], cols[n0 + 1], cols[n1], cols[n1 + 1] = c, c + 1, c, c + 1
                vals[n0], vals[n0 + 1] = out_val[v], out_val[v + U(2)]  # the transposed block
                vals[n1], vals[n1 + 1] = out_val[v + U(1)], out_val[v + U(3)]
                n0 += 2
                n1 += 2
        for y in range(U(row_ptr[a]), U(row_ptr[a + 1])):
            if not _block_kept(out_val, y, U(4), True):
                continue
            c = 2 * first[out_col[y]]
            v = U(4) * y
            cols[n0], cols[n0 + 1], cols[n1], cols[n1 + 1] = c, c + 1, c, c + 1
            vals[n0], vals[n0 + 1] = out_val[v], out_val[v + U(1)]
            vals[n1], vals[n1 + 1] = out_val[v + U(2)], out_val[v + U(3)]
            n0 += 2
            n1 += 2
        row_start[2 * a], row_start[2 * a + 1] = n0, n1


class _Scratch:
    """Work arrays reused from one chunk product to the next (one process, one
    thread: a rank)."""

    def __init__(self):
        self.arrays = {}

    def get(self, name, n, dtype=np.int64):
        """An uninitialised array of n entries (a view of the kept one)."""
        kept = self.arrays.get(name)
        if kept is not None and kept.dtype == dtype and len(kept) >= n:
            return kept[:n]
        a = np.empty(max(n, int(1.25 * len(kept)) if kept is not None else n), dtype=dtype)
        if a.nbytes <= SCRATCH_KEEP_BYTES:
            self.arrays[name] = a
        return a[:n]


_SCRATCH = _Scratch()


def chunk_product(b, weights, D, ndof, group, symmetric, workspace, whole_blocks=False, index_dtype=np.int64,
                  row_blocks=False):
    """B^T (W (x) D) B of a chunk as COO (rows, cols, vals) (index_dtype, index_dtype,
    float64; int32 only where ndof < 2**31) in global DOF numbering, duplicates summed, exact zeros and the dummy row and
    column ndof dropped; rows ascending, columns sorted within a row.

    b: CSR (k npoints, ndof + 1); weights (npoints,); D: (1, k, k) the same at every
    point or (npoints, k, k), float64 C-contiguous; group: columns are handled in
    groups c // group, a power of two (any gives the same entries; the DOFs of a
    node are fastest); symmetric: every D_p is symmetric, so only the upper triangle is
    computed; workspace: int64 scratch (ndof + 1,), overwritten; whole_blocks: every
    (group x group) block with a nonzero entry is returned whole, its exact zeros
    kept (the node blocks of core.block_kernel.pad_node_blocks when group is the
    number of DOFs per node); row_blocks: the result as (row numbers (m,) ascending,
    row starts (m + 1,), cols, vals), rows without entries included (int64, int64,
    index_dtype, float64): the CSR of the chunk's rows as computed (the COO rows are
    these row numbers repeated)."""
    npts = len(weights)
    k = D.shape[1]
    shift = _shift(group)
    if b.shape[0] != k * npts or D.shape[0] not in (1, npts):
        raise ValueError(f"strain operator of {b.shape[0]} rows and {D.shape[0]} tangents for {npts} points "
                         f"of {k} components")
    if b.nnz == 0 or npts == 0:
        return _product(None, k, group, symmetric, ndof, whole_blocks, index_dtype, row_blocks)
    data, indices, indptr = b.data, b.indices, b.indptr
    nnz = len(indices)
    get = _SCRATCH.get
    first = get("first", nnz)
    local = get("local", nnz)
    nloc = _local_groups(indices, ndof, shift, workspace, first, local)
    if nloc == 0:
        return _product(None, k, group, symmetric, ndof, whole_blocks, index_dtype, row_blocks)
    pc_ptr = get("pc_ptr", npts + 1)
    mark = get("mark", nloc)
    widest = _point_sizes(indptr, local, nloc, k, mark, pc_ptr)
    ntot = int(pc_ptr[-1])
    pc_col = get("pc_col", ntot)
    wb = get("wb", k * group * ntot, np.float64)
    db = get("db", k * group * ntot, np.float64)
    _point_blocks(data, indices, indptr, local, nloc, weights, D, k, shift, pc_ptr, mark, get("slot", nloc),
                  get("bp", k * group * widest, np.float64), pc_col, wb, db)
    return _product((first[:nloc], pc_ptr, pc_col, wb, db, widest), k, group, symmetric, ndof, whole_blocks,
                    index_dtype, row_blocks)


def cell_block_product(node_ptr, cell_nodes, blocks, dim, weights, D, ndof, group, symmetric, workspace,
                       whole_blocks=False, index_dtype=np.int64, row_blocks=False):
    """chunk_product of a strain operator held as dense cell blocks
    (core.cell_blocks.CellBlocks: node_ptr (npoints + 1,), cell_nodes the solver
    nodes of each point ascending, blocks its (k, dim m) rows; dim DOFs per node):
    the same entries, bit for bit, without a CSR in between."""
    npts = len(weights)
    k = D.shape[1]
    shift = _shift(group)
    if len(node_ptr) != npts + 1 or D.shape[0] not in (1, npts):
        raise ValueError(f"cell blocks of {len(node_ptr) - 1} points and {D.shape[0]} tangents for {npts} points")
    ncols = dim * len(cell_nodes)
    if ncols == 0:
        return _product(None, k, group, symmetric, ndof, whole_blocks, index_dtype, row_blocks)
    get = _SCRATCH.get
    first = get("first", ncols)
    local = get("local", ncols)
    nloc = _cell_groups(cell_nodes, dim, shift, workspace, first, local)
    pc_ptr = get("pc_ptr", npts + 1)
    widest = _cell_point_sizes(node_ptr, local, dim, pc_ptr)
    ntot = int(pc_ptr[-1])
    pc_col = get("pc_col", ntot)
    wb = get("wb", k * group * ntot, np.float64)
    db = get("db", k * group * ntot, np.float64)
    _cell_point_blocks(node_ptr, cell_nodes, blocks, local, dim, weights, D, k, shift, pc_ptr,
                       get("bp", k * group * widest, np.float64), pc_col, wb, db)
    return _product((first[:nloc], pc_ptr, pc_col, wb, db, widest), k, group, symmetric, ndof, whole_blocks,
                    index_dtype, row_blocks)


def _shift(group):
    """log2 of the column group, which must be a power of two."""
    shift = int(group).bit_length() - 1
    if group != 1 << shift:
        raise ValueError(f"the column group must be a power of two (got {group})")
    return shift


def _product(blocks, k, group, symmetric, ndof, whole_blocks, index_dtype, row_blocks):
    """Stage 3 of the module's docstring and the rows written out, from the points'
    groups and dense blocks (first, pc_ptr, pc_col, wb, db, widest), or None for an
    empty product: chunk_product's result."""
    if blocks is None:
        empty = (np.zeros(0, dtype=np.int64), np.zeros(1, dtype=np.int64), np.zeros(0, dtype=index_dtype),
                 np.zeros(0))
        return empty if row_blocks else _coo(*empty)
    first, pc_ptr, pc_col, wb, db, widest = blocks
    nloc, ntot = len(first), len(pc_col)
    get = _SCRATCH.get
    col_ptr = get("col_ptr", nloc + 1)
    col_point = get("col_point", ntot)
    col_pos = get("col_pos", ntot)
    _points_of_groups(pc_ptr, pc_col, col_ptr, col_point, col_pos)
    n_p = np.diff(pc_ptr)
    bound = int(np.sum(n_p * (n_p + 1) // 2 if symmetric else n_p * n_p))  # groups visited
    row_ptr = get("row_ptr", nloc + 1)
    out_col = get("out_col", bound)
    out_val = get("out_val", group * group * bound, np.float64)
    _product_rows(pc_ptr, pc_col, wb, db, widest, col_ptr, col_point, col_pos, k, group, symmetric,
                  row_ptr, out_col, out_val)
    nblocks = int(row_ptr[-1])
    low = (get("low_ptr", nloc + 1), get("low_end", nloc), get("low_block", nblocks if symmetric else 0),
           get("low_row", nblocks if symmetric else 0))
    if symmetric:
        _transposed_blocks(row_ptr, out_col, *low)
    row_start = get("row_start", group * nloc + 1)
    _count_entries(first, row_ptr, out_col, out_val, ndof, group, symmetric, whole_blocks, row_start[1:])
    row_start[0] = 0
    np.cumsum(row_start, out=row_start)
    n = int(row_start[-1])
    cols = np.empty(n, dtype=index_dtype)
    vals = np.empty(n)
    result = (group * first[:, None] + np.arange(group)).ravel(), row_start.copy(), cols, vals
    _global_rows(first, row_ptr, out_col, out_val, ndof, group, symmetric, whole_blocks, *low, row_start, cols, vals)
    return result if row_blocks else _coo(*result)


def _coo(rows, starts, cols, vals):
    """Row blocks as COO (rows, cols, vals), the rows of the columns' type."""
    return np.repeat(rows, np.diff(starts)).astype(cols.dtype), cols, vals
