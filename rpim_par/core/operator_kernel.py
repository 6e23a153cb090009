"""Compiled (numba) smoothed strain operator of a chunk of smoothing cells.

The numpy reference is core.strain_operators (_edge_entries, then scipy's COO ->
CSR); smoothed_csr builds the same CSR (k ncells, ndof + 1) directly, to round-off:
rows k cell + row, columns sorted within a row, duplicates summed (explicit zeros
of a sum kept, as scipy keeps them), entries of padded supports (DOF -1) and zero
products w phi n_a left out, so the dummy column ndof stays empty, as in the
reference.

Cell by cell (its incidences found by a counting sort of their cells):
  1. the cell's distinct nodes (of its edge points' supports and of its centre's
     support for the hoop row), numbered through a sparse set in an int64
     workspace of one entry per node (never initialised: an entry is trusted only
     if it points back at its node), then sorted and renumbered: node i holds the
     columns dim i + a, so the cell's columns come out sorted (working on nodes,
     not DOFs, halves the set and the sort; measured on 89,401 cells of a jittered
     300 x 300 grid, axisymmetric, 8-node supports, 1-point edges: the operator
     without the shape functions 0.27 s with a set of DOFs, 0.17 s with nodes,
     0.39-0.42 s by the numpy code; the insertion sort of the nodes then takes the
     kernel call itself from 0.13-0.17 s to 0.08-0.11 s);
  2. a dense accumulator (k, m dim) over those columns with a flag per entry; each
     "put" (row, axis a, normal axis b) adds w phi n_b on the u_a DOFs of every
     edge point of the cell (per segment: the incidence's segment gives phi and
     the DOFs, no per-incidence copies), the hoop row adds phi / r at the centre;
  3. the flagged entries, row by row, in column order, into the output.
The plane/axisymmetric strain rows, the displacement-gradient rows and the hoop
rows are all lists of puts (plus the hoop entries): one kernel for every variant.
smoothed_blocks makes steps 1 and 2 the same way and keeps each cell's sorted nodes
and dense rows as they are (core.cell_blocks.CellBlocks), for the chunk product
(core.product_kernel.cell_block_product), which would otherwise rebuild those dense
rows from the CSR (measured: 10^6 nodes, rank 0 of 2 in one process,
benchmarks/rank_stiffness.py, with the larger chunks of core.integration.CHUNK_BUDGET:
247k / 256k -> 298k / 275k evaluation points/s, the same rows bit for bit at equal
chunks).
"""

import numpy as np
from .lazy_jit import njit  # numba's, or the build ahead of time (core.aot_kernels)

# a cell's nodes are sorted by insertion up to this many (a cell of 1-point edges
# and 8-node supports has ~15), by numba's quicksort beyond
INSERTION_SORT_MAX = 48

# the workspace (column -> position among a cell's columns), kept between calls:
# a fresh one page-faults on first touch (one int64 per node, 4 MB at 10^6 DOFs)
_WORKSPACE = [np.empty(0, dtype=np.int64)]


def workspace(size):
    """An int64 array of at least `size` entries (contents irrelevant), kept."""
    if len(_WORKSPACE[0]) < size:
        _WORKSPACE[0] = np.empty(size, dtype=np.int64)
    return _WORKSPACE[0]


@njit(cache=True)
def _incidence_order(local_cell, ncells):
    """(start (ncells + 1,), order (ninc,)): the incidences counting-sorted by cell,
    those of cell c at order[start[c]:start[c + 1]]."""
    ninc = len(local_cell)
    start = np.zeros(ncells + 1, dtype=np.int64)
    for i in range(ninc):
        start[local_cell[i] + 1] += 1
    for c in range(ncells):
        start[c + 1] += start[c]
    order = np.empty(ninc, dtype=np.int64)
    fill = start[:-1].copy()
    for i in range(ninc):
        c = local_cell[i]
        order[fill[c]] = i
        fill[c] += 1
    return start, order


@njit(cache=True)
def _widest_cell(start, g, n, mh):
    """The most (node, point) entries of a cell: a bound on its distinct nodes."""
    maxm = 1
    for c in range(len(start) - 1):
        maxm = max(maxm, (start[c + 1] - start[c]) * g * n + mh)
    return maxm


@njit(cache=True)
def _cell_rows(c, start, order, seg_of_inc, w, phi, normals, nodes, dim, spec, k, hoop_nodes, hoop_vals, hoop_row,
               ws, cnodes, acc, flag):
    """Steps 1 and 2 of the module's docstring for cell c: its distinct nodes, sorted,
    into cnodes[:m] and its dense rows (k, m dim) into acc, the entries written
    flagged; returns m."""
    g = phi.shape[1]
    n = phi.shape[2]
    mh = hoop_nodes.shape[1]
    m = 0
    for t in range(start[c], start[c + 1]):
        s = seg_of_inc[order[t]]
        for q in range(g):
            for j in range(n):
                node = nodes[s, q, j]
                if node >= 0:
                    p = ws[node]
                    if p < 0 or p >= m or cnodes[p] != node:
                        ws[node] = m
                        cnodes[m] = node
                        m += 1
    for j in range(mh):  # (the same set insertion written out: as a helper, 1.35x slower)
        node = hoop_nodes[c, j]
        if node >= 0:
            p = ws[node]
            if p < 0 or p >= m or cnodes[p] != node:
                ws[node] = m
                cnodes[m] = node
                m += 1
    if m <= INSERTION_SORT_MAX:
        for p in range(1, m):
            node = cnodes[p]
            j = p - 1
            while j >= 0 and cnodes[j] > node:
                cnodes[j + 1] = cnodes[j]
                j -= 1
            cnodes[j + 1] = node
    else:
        cnodes[:m].sort()
    for p in range(m):
        ws[cnodes[p]] = p
    width = m * dim
    for e in range(k * width):
        acc[e] = 0.0
        flag[e] = False
    for e in range(spec.shape[0]):
        base = spec[e, 0] * width + spec[e, 1]
        nax = spec[e, 2]
        for t in range(start[c], start[c + 1]):
            i = order[t]
            s = seg_of_inc[i]
            nv = normals[i, nax]
            for q in range(g):
                wq = w[i, q]
                for j in range(n):
                    node = nodes[s, q, j]
                    if node >= 0:
                        v = wq * phi[s, q, j] * nv
                        if v != 0.0:
                            p = base + ws[node] * dim
                            acc[p] += v
                            flag[p] = True
    if mh > 0:
        base = hoop_row * width
        for j in range(mh):
            node = hoop_nodes[c, j]
            if node >= 0:
                p = base + ws[node] * dim
                acc[p] += hoop_vals[c, j]
                flag[p] = True
    return m


@njit(cache=True)
def smoothed_csr(local_cell, seg_of_inc, w, phi, normals, nodes, dim, spec, k, ncells, hoop_nodes, hoop_vals,
                 hoop_row, indptr, indices, data, ws):
    """Fill the CSR arrays (indptr (k ncells + 1,), indices, data: long enough for
    every raw entry) of the smoothed operator; returns the number of entries.

    local_cell (ninc,): the cell of each incidence (0 <= . < ncells); seg_of_inc
    (ninc,): its segment; w (ninc, g): the segment's Gauss weights over the cell's
    area; phi (nseg, g, n) shape functions; normals (ninc, dim); nodes (nseg, g, n)
    the solver nodes of the supports (-1 padding), node i holding the DOFs
    dim i + a (core.kinematics.Kinematics.dofs); spec (nput, 3): (row, axis a,
    normal axis b): w phi n_b on u_a into that row; hoop_nodes / hoop_vals
    (ncells, mh) (mh = 0 without) the hoop entries phi / r on the u_r DOFs of the
    centres' supports, into row hoop_row; ws: int64 scratch of at least (number of
    nodes) entries (overwritten)."""
    start, order = _incidence_order(local_cell, ncells)
    maxm = _widest_cell(start, phi.shape[1], phi.shape[2], hoop_nodes.shape[1])
    cnodes = np.empty(maxm, dtype=np.int64)
    acc = np.empty(k * maxm * dim)
    flag = np.empty(k * maxm * dim, dtype=np.bool_)
    nnz = 0
    indptr[0] = 0
    for c in range(ncells):
        m = _cell_rows(c, start, order, seg_of_inc, w, phi, normals, nodes, dim, spec, k, hoop_nodes, hoop_vals,
                       hoop_row, ws, cnodes, acc, flag)
        width = m * dim
        # 3. out, row by row
        for r in range(k):
            base = r * width
            for p in range(m):
                col = cnodes[p] * dim
                for a in range(dim):
                    e = base + p * dim + a
                    if flag[e]:
                        indices[nnz] = col + a
                        data[nnz] = acc[e]
                        nnz += 1
            indptr[c * k + r + 1] = nnz
    return nnz


@njit(cache=True)
def smoothed_blocks(local_cell, seg_of_inc, w, phi, normals, nodes, dim, spec, k, ncells, hoop_nodes, hoop_vals,
                    hoop_row, node_ptr, cell_nodes, blocks, ws):
    """The smoothed operator as dense cell blocks (core.cell_blocks.CellBlocks):
    cell c's distinct solver nodes, ascending, into cell_nodes[node_ptr[c]:node_ptr[c
    + 1]] and its rows (k, m dim) (column dim p + a: axis a of its p-th node; the
    entries smoothed_csr leaves out are zeros) row-major into blocks from k dim
    node_ptr[c]; node_ptr (ncells + 1,) filled; cell_nodes, blocks long enough for
    every raw entry.  Arguments otherwise as smoothed_csr's.  Returns the number of
    node entries (node_ptr[ncells])."""
    start, order = _incidence_order(local_cell, ncells)
    maxm = _widest_cell(start, phi.shape[1], phi.shape[2], hoop_nodes.shape[1])
    cnodes = np.empty(maxm, dtype=np.int64)
    acc = np.empty(k * maxm * dim)
    flag = np.empty(k * maxm * dim, dtype=np.bool_)
    node_ptr[0] = 0
    for c in range(ncells):
        m = _cell_rows(c, start, order, seg_of_inc, w, phi, normals, nodes, dim, spec, k, hoop_nodes, hoop_vals,
                       hoop_row, ws, cnodes, acc, flag)
        first = node_ptr[c]
        for p in range(m):
            cell_nodes[first + p] = cnodes[p]
        base = k * dim * first
        for e in range(k * m * dim):
            blocks[base + e] = acc[e]
        node_ptr[c + 1] = first + m
    return node_ptr[ncells]
