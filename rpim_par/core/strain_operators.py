"""Sparse strain operators of a chunk of integration points or smoothing cells, in
global DOF columns (pure numpy/scipy).

Both return a CSR matrix B (n_strain npoints, ndof + 1): row n_strain p + i holds
strain component i at point (or cell) p; padded support entries go to the dummy
column ndof, dropped after the products (core.rowsum)."""

import time
from contextlib import nullcontext

import numpy as np
import scipy.sparse as sp

from . import allocator, kernel_choice, smoothing
from .cell_blocks import CellBlocks
from .rowsum import use_kernels


def event(events, name):
    """events(name) (e.g. a PETSc log event), or a no-op without `events`."""
    return nullcontext() if events is None else events(name)


def gauss_strain_operator(kin, grad, dofs, ndof, phi=None, r=None, gradient=False):
    """B at Gauss points from shape-function gradients (npoints, n, dim) and the
    support DOFs (npoints, dim n); phi and r (the radius) for the hoop strain.
    gradient: the displacement-gradient operator G instead (kin.gradient_operator)."""
    b = kin.gradient_operator(grad, phi, r) if gradient else kin.strain_operator(grad, phi, r)  # (npts, k, dim n)
    npts, k, width = b.shape
    cols = np.where(dofs >= 0, dofs, ndof)
    cols = np.broadcast_to(cols[:, None, :], b.shape).ravel()
    indptr = np.arange(0, k * npts * width + 1, width)
    return sp.csr_matrix((b.ravel(), cols, indptr), shape=(k * npts, ndof + 1))


def _edge_entries(kin, local_cell, wp, normals, dofs, gradient=False):
    """COO pieces (rows, cols, vals) of the smoothed strain of each incidence: normal
    component of axis a: w phi n_a on u_a; shear (a, c): w phi n_c on u_a, w phi n_a on u_c.
    gradient: the smoothed displacement gradient instead, du_i/dX_j: w phi n_j on u_i.
    wp (ninc, g, n) weights times shape functions, normals (ninc, dim), dofs (ninc, g, n, dim)."""
    k = len(kin.gradients) if gradient else kin.n_strain
    base = (k * local_cell)[:, None, None]
    rows, cols, vals = [], [], []

    def put(row, axis, normal_axis):
        v = wp * normals[:, normal_axis][:, None, None]
        c = dofs[..., axis]
        keep = (c >= 0) & (v != 0.0)
        rows.append(np.broadcast_to(base + row, c.shape)[keep])
        cols.append(c[keep])
        vals.append(v[keep])

    if gradient:
        for row, (i, j) in enumerate(kin.gradients):
            if i < kin.dim:
                put(row, i, j)
        return rows, cols, vals
    for axis, row in kin.normal:
        put(row, axis, axis)
    for (a, c), row in kin.shear:
        put(row, a, c)
        put(row, c, a)
    return rows, cols, vals


def _puts(kin, gradient=False):
    """(nput, 3) int64 (row, axis a, normal axis b) of _edge_entries' puts: w phi n_b
    on u_a into that row (core.operator_kernel)."""
    if gradient:
        spec = [(row, i, j) for row, (i, j) in enumerate(kin.gradients) if i < kin.dim]
    else:
        spec = [(row, axis, axis) for axis, row in kin.normal]
        for (a, c), row in kin.shear:
            spec += [(row, a, c), (row, c, a)]
    return np.array(spec, dtype=np.int64).reshape(-1, 3)


def _operator_kernel():
    """core.operator_kernel (imported once numba is known to import: use_kernels)."""
    return kernel_choice.load("operator_kernel")


def kernel_operator(kin, ndof, ncells, local_cell, seg_of_inc, w, phi, normals, nodes, gradient=False, hoop=None,
                    cell_blocks=False):
    """The CSR (k ncells, ndof + 1) of smoothed_strain_operator by core.operator_kernel:
    w (ninc, g) weights / area, phi (nseg, g, n), nodes (nseg, g, n) solver nodes of the
    supports (-1 padding; DOFs kin.dofs) per segment, seg_of_inc / normals (ninc, ...)
    per incidence; hoop: (solver nodes, phi / r) (ncells, m) at the cell centres, or None.
    cell_blocks: the same operator as core.cell_blocks.CellBlocks instead."""
    k = len(kin.gradients) if gradient else kin.n_strain
    spec = _puts(kin, gradient)
    if hoop is None:
        hoop_nodes, hoop_vals, hoop_row = np.zeros((ncells, 0), dtype=np.int64), np.zeros((ncells, 0)), 0
    else:
        hoop_nodes, hoop_vals = hoop
        hoop_row = len(kin.gradients) - 1 if gradient else kin.hoop
    mod = _operator_kernel()
    f64 = lambda a: np.require(a, dtype=np.float64, requirements="C")  # noqa: E731
    i64 = lambda a: np.require(a, dtype=np.int64, requirements="C")  # noqa: E731
    arguments = (i64(local_cell), i64(seg_of_inc), f64(w), f64(phi), f64(normals), i64(nodes), kin.dim, spec, k,
                 ncells, i64(hoop_nodes), f64(hoop_vals), hoop_row)
    workspace = mod.workspace(ndof // kin.dim + 1)
    if cell_blocks:
        bound = w.shape[0] * phi.shape[1] * phi.shape[2] + hoop_nodes.size  # node entries
        node_ptr, cell_nodes, blocks = (np.empty(ncells + 1, dtype=np.int64), np.empty(bound, dtype=np.int64),
                                        np.empty(k * kin.dim * bound))
        n = mod.smoothed_blocks(*arguments, node_ptr, cell_nodes, blocks, workspace)
        for array, used in ((cell_nodes, n), (blocks, k * kin.dim * n)):  # the unused pages back (not copied)
            allocator.release_tail(array, used)
        return CellBlocks(node_ptr, cell_nodes[:n], blocks[:k * kin.dim * n], k, kin.dim, ndof)
    bound = len(spec) * w.shape[0] * phi.shape[1] * phi.shape[2] + hoop_nodes.size
    idx = np.int32 if max(bound, ndof + 1) < np.iinfo(np.int32).max else np.int64
    indptr = np.empty(k * ncells + 1, dtype=idx)
    indices = np.empty(bound, dtype=idx)
    data = np.empty(bound)
    nnz = mod.smoothed_csr(*arguments, indptr, indices, data, workspace)
    for array in (data, indices):  # the bound's unused pages back to the system (not copied)
        allocator.release_tail(array, nnz)
    # the views set after construction: scipy's constructor copies a view of a buffer
    # over twice its size (its prune), 0.34 s of rank 0's 5.1 s of local matrices at
    # 10^6 nodes on 2 ranks
    b = sp.csr_matrix((k * ncells, ndof + 1), dtype=np.float64)
    b.indptr, b.indices, b.data = indptr, indices[:nnz], data[:nnz]
    b.has_sorted_indices = True
    b.has_canonical_format = True
    return b


def _edge_and_centre_shape_functions(disc, edge_points, centres):
    """((supports, shape functions) at the edge points, the same at the cell centres,
    or (None, None) without centres), from one search and one shape-function call over
    both (the batch's grid built once)."""
    if centres is None:
        sup = disc.find(edge_points)
        return (sup, disc.shape_functions(edge_points, sup)), (None, None)
    evaluated = np.concatenate([edge_points, centres])
    sup = disc.find(evaluated)
    sf = disc.shape_functions(evaluated, sup)
    out = []
    for rows in (slice(0, len(edge_points)), slice(len(edge_points), None)):
        part = sup.subset(rows)
        out.append((part, sf.subset(rows, part.index.shape[1])))
    return tuple(out)


def smoothed_strain_operator(disc, cells, chosen, edge_order, volumetric_rows=False, events=None, gradient=False,
                             cell_blocks=False):
    """Smoothed-strain operator B~ of the smoothing cells `chosen` (sorted ids in
    `cells`, a core.smoothing.SmoothingCells): the boundary integral of phi n over each
    cell divided by its area.  In axisymmetry the hoop strain u_r / r is taken at the
    cell centre.  Returns (B~, seconds in support search and shape functions[, bv],
    number of evaluation points); with volumetric_rows also bv (nchosen, ndof + 1):
    int_{boundary} (ring weight) u . n dGamma, by the divergence theorem exactly
    int_cell (2 pi r) div u dA, also where the cell-centre hoop strain is approximate.
    gradient: the smoothed displacement gradient (rows kin.gradients) instead of B~;
    cell_blocks: B~ as core.cell_blocks.CellBlocks where the compiled kernels are in
    use (for a product only: core.rowsum.OwnedRows.add_product)."""
    kin, ndof, dim = disc.kin, disc.ndof, disc.dim
    inc = cells.incidences(chosen)
    local_cell = np.searchsorted(chosen, cells.inc_cell[inc])
    segs, seg_of_inc = np.unique(cells.inc_seg[inc], return_inverse=True)
    pts, wts = smoothing.segment_points(cells, segs, edge_order)
    t0 = time.perf_counter()
    flat = pts.reshape(-1, dim)
    centres = cells.centres[chosen] if kin.hoop is not None else None
    with event(events, "RPIM shape functions"):
        (sup, sf), (csup, csf) = _edge_and_centre_shape_functions(disc, flat, centres)
    t_shape = time.perf_counter() - t0
    width = sup.index.shape[1]
    kernels = use_kernels(ndof, dim)
    w = wts[seg_of_inc] / cells.areas[chosen][local_cell][:, None]  # (ninc, g)
    normals = cells.inc_normal[inc]
    g = wts.shape[1]  # points per segment (3D: per face)
    phi_seg = sf.phi.reshape(len(segs), g, width)
    if not kernels or volumetric_rows:
        phi = phi_seg[seg_of_inc]  # (ninc, g, n)
        dofs = disc.local_dofs(sup.index).reshape(len(segs), g, width, dim)[seg_of_inc]
    k = len(kin.gradients) if gradient else kin.n_strain
    hoop_row = len(kin.gradients) - 1 if gradient else kin.hoop
    n_eval = len(flat)
    if not kernels:
        rows, cols, vals = _edge_entries(kin, local_cell, w[..., None] * phi, normals, dofs, gradient)
    hoop_entries = None
    if kin.hoop is not None:  # hoop strain at the cell centres
        hoop = csf.phi / centres[:, 0:1]
        hoop_entries = disc.solver_index(csup.index), hoop
        if not kernels:
            cd = disc.local_dofs(csup.index)[:, 0::dim]  # u_r DOFs
            crow = np.broadcast_to((k * np.arange(len(chosen)) + hoop_row)[:, None], cd.shape)
            ok = cd >= 0
            rows.append(crow[ok])
            cols.append(cd[ok])
            vals.append(hoop[ok])
        n_eval += len(chosen)
    if kernels:
        nodes = disc.solver_index(sup.index).reshape(len(segs), g, width)
        b = kernel_operator(kin, ndof, len(chosen), local_cell, seg_of_inc, w, phi_seg, normals, nodes,
                            gradient, hoop_entries, cell_blocks)
    else:
        b = sp.coo_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                          shape=(k * len(chosen), ndof + 1)).tocsr()
    if not volumetric_rows:
        return b, t_shape, n_eval
    ring = kin.ring_weight(flat).reshape(wts.shape)
    vr = ((ring * wts)[seg_of_inc])[..., None] * phi  # (ninc, g, n)
    vcols = np.moveaxis(dofs, -1, 0)  # (dim, ninc, g, n)
    vvals = np.stack([vr * normals[:, a][:, None, None] for a in range(dim)], axis=0)
    vrows = np.broadcast_to(local_cell[:, None, None], vcols.shape)
    ok = (vcols >= 0) & (vvals != 0.0)
    bv = sp.coo_matrix((vvals[ok], (vrows[ok], vcols[ok])), shape=(len(chosen), ndof + 1)).tocsr()
    return b, t_shape, bv, n_eval


def corrected_gauss_operator(b_points, b_cells, weights, areas, points_per_cell, hoop_row=None):
    """B at Gauss points inside cells with the gradient rows corrected cell by cell so
    that the cell's quadrature satisfies the divergence identity exactly:

        B~_q = B_q + (B~_cell - (1 / A) sum_q' w_q' B_q'),

    i.e. each point keeps the variation of its own gradient about the cell mean, and
    the mean becomes the smoothed (edge-integrated) one.  The Gauss points' weights
    then integrate the gradient of every shape function as the cell's boundary does,
    which is the integration constraint of a linear patch test (variationally
    consistent integration in the cell-wise form: Chen, Hillman & Rueter, IJNME 2013;
    Duan et al., IJNME 2014); linear fields keep their exact gradient.

    b_points: CSR (k npts, ncols) at the points, cell by cell (points_per_cell each);
    b_cells: CSR (k ncells, ncols) smoothed operator of the same cells; weights (npts,)
    Gauss weights (area); areas (ncells,); hoop_row: the row left uncorrected (the hoop
    strain u_r / r, not a gradient), or None."""
    k = b_cells.shape[0] // len(areas)
    ncells, nq = len(areas), points_per_cell
    cell_of_point = np.repeat(np.arange(ncells), nq)
    average = sp.csr_matrix((weights / areas[cell_of_point], (cell_of_point, np.arange(ncells * nq))),
                            shape=(ncells, ncells * nq))
    keep = np.ones(k)
    if hoop_row is not None:
        keep[hoop_row] = 0.0
    eye = sp.diags(keep)
    correction = sp.kron(sp.identity(ncells), eye, format="csr") @ (b_cells - sp.kron(average, sp.identity(k)) @ b_points)
    expand = sp.csr_matrix((np.ones(ncells * nq), (np.arange(ncells * nq), cell_of_point)), shape=(ncells * nq, ncells))
    return (b_points + sp.kron(expand, sp.identity(k)) @ correction).tocsr()
