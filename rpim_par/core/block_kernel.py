"""Compiled (numba) padding of a chunk's COO product to whole node blocks.

A stiffness entry K[I a, J b] (nodes I, J; components a, b) can be an exact zero
while others of the same node block are not: on quadtree, octree and grid nodes
the integration points lie symmetrically about many node pairs, so e.g. the x-y
coupling of two nodes above each other cancels exactly.  The products drop exact
zeros, which leaves the rows of one node with different columns.  PETSc's GAMG
then builds its graph of nodes entry by entry (MatCreateGraph "Found sparse blocks
- revert to slow method"); with whole blocks it reads them block by block.  Where
that pays is measured in core.rowsum (WHOLE_BLOCK_DIMS).

The numpy reference is core.rowsum.whole_node_blocks."""

import numpy as np
from numba import njit


@njit(cache=True)
def _padded(rows, cols, vals, block, ndof, union, out_rows, out_cols, out_vals, fill):
    """Walk the COO (rows ascending, columns ascending within a row) node by node
    (rows block I ... block I + block - 1); every row < ndof of the node gets every
    column < ndof of every column node any of its rows has, ascending, the value
    where the input has one, else 0.  Returns the number of output entries; writes
    them into out_* only if `fill`.  union: int64 scratch (len(rows),)."""
    n = len(rows)
    start = np.empty(block, dtype=np.int64)
    stop = np.empty(block, dtype=np.int64)
    head = np.empty(block, dtype=np.int64)
    e = 0
    out = 0
    while e < n:
        node = rows[e] // block
        base = node * block
        for r in range(block):
            start[r] = e
            stop[r] = e
        while e < n and rows[e] // block == node:  # the runs of the node's rows
            r = rows[e] - base
            start[r] = e
            while e < n and rows[e] == base + r:
                e += 1
            stop[r] = e
        for r in range(block):
            head[r] = start[r]
        n_union = 0
        while True:  # merge the rows' column nodes (each ascending) into their union
            smallest = -1
            for r in range(block):
                if head[r] < stop[r]:
                    c = cols[head[r]] // block
                    if smallest < 0 or c < smallest:
                        smallest = c
            if smallest < 0:
                break
            union[n_union] = smallest
            n_union += 1
            for r in range(block):
                while head[r] < stop[r] and cols[head[r]] // block == smallest:
                    head[r] += 1
        for r in range(block):
            row = base + r
            if row >= ndof:
                break
            p = start[r]
            for u in range(n_union):
                for s in range(block):
                    col = union[u] * block + s
                    if col >= ndof:
                        break
                    if fill:
                        v = 0.0
                        if p < stop[r] and cols[p] == col:
                            v = vals[p]
                            p += 1
                        out_rows[out] = row
                        out_cols[out] = col
                        out_vals[out] = v
                    out += 1
    return out


def pad_node_blocks(rows, cols, vals, block, ndof):
    """The COO (rows, cols, vals) (int64, int64, float64; rows ascending, columns
    ascending within a row, no duplicates: core.product_kernel.chunk_product's
    output) with every node block (block x block entries, DOF = block node +
    component) that holds an entry made whole, missing entries as explicit zeros
    (DOFs >= ndof left out).  Returns the inputs when nothing is missing."""
    union = np.empty(len(rows), dtype=np.int64)
    none = np.empty(0, dtype=np.int64), np.empty(0, dtype=np.int64), np.empty(0)
    n = _padded(rows, cols, vals, block, ndof, union, *none, False)
    if n == len(rows):
        return rows, cols, vals
    out = np.empty(n, dtype=np.int64), np.empty(n, dtype=np.int64), np.empty(n)
    _padded(rows, cols, vals, block, ndof, union, *out, True)
    return out
