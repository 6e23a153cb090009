"""Whole node blocks in the stiffness matrix (the kernel product's whole_blocks,
rowsum.whole_node_blocks): the padding itself against its numpy reference, and the
matrix of a 2D quadtree case: every node's rows have the same columns, in whole
node blocks (what PETSc's MatCreateGraph needs for its block-wise path), with both
kernels, while the raw products are not so.  The matrices told to PETSc as
symmetric (2D and 3D) are symmetric."""

import numpy as np
import pytest
import scipy.sparse as sp

pytest.importorskip("numba")

from helpers import load_toml, run_in_process, variant, write_case  # noqa: E402
from test_solid import _punch_3d  # noqa: E402

from rpim_par.core import rowsum  # noqa: E402


def _sorted_coo(m):
    c = m.tocoo()
    order = np.lexsort((c.col, c.row))
    return c.row[order].astype(np.int64), c.col[order].astype(np.int64), c.data[order]


def _csr(coo, n):
    m = sp.coo_matrix((coo[2], (coo[0], coo[1])), shape=(n, n)).tocsr()
    m.sort_indices()
    return m


def _whole_blocks(m, block):
    """Whether the rows of each node of CSR m have the same columns, which come in
    whole aligned node blocks (rows past a multiple of block: their own node)."""
    for first in range(0, m.shape[0], block):
        rows = [m.indices[m.indptr[i]:m.indptr[i + 1]] for i in range(first, min(first + block, m.shape[0]))]
        if any(len(r) != len(rows[0]) or np.any(r != rows[0]) for r in rows):
            return False
        cols = rows[0]
        if np.any(cols % block != np.arange(len(cols)) % block) and m.shape[1] % block == 0:
            return False
    return True


def _elasticity_chunk(ndof, npts, seed):
    """A 2D chunk's strain operator (3 npts, ndof + 1) with plane-elasticity structure
    (row 0: x DOFs, row 1: y DOFs, row 2: both; some entries in the dummy column
    ndof) and weights: with D = diag(d0, d1, 0) every x-y coupling is an exact zero."""
    rng = np.random.default_rng(seed)
    nodes = max(ndof // 2, 1)
    rows, cols, vals = [], [], []
    for p in range(npts):
        for n in rng.choice(nodes, size=6, replace=False):
            gx, gy = rng.normal(size=2)
            for r, c, v in ((0, 2 * n, gx), (1, 2 * n + 1, gy), (2, 2 * n, gy), (2, 2 * n + 1, gx)):
                if c < ndof:
                    rows.append(3 * p + r), cols.append(c), vals.append(v)
        rows.append(3 * p + 2), cols.append(ndof), vals.append(1.0)  # padding of a support
    b = sp.csr_matrix((vals, (rows, cols)), shape=(3 * npts, ndof + 1))
    b.sum_duplicates()
    return b, rng.uniform(0.5, 2.0, size=npts)


@pytest.mark.parametrize("ndof,symmetric", [(200, True), (201, True), (200, False)])
def test_whole_block_products_equal_the_padded_reference(ndof, symmetric):
    """chunk_product(whole_blocks=True) against the scipy product padded by
    rowsum.whole_node_blocks: the same columns per row and the same values."""
    b, weights = _elasticity_chunk(ndof, 40, ndof)
    D = np.diag([1.0, 2.0, 0.0])
    if not symmetric:  # one tangent per point; the y-x couplings nonzero, the x-y ones still zero
        D = np.stack([D] * len(weights))
        D[:, 2, 0] = np.linspace(0.1, 0.3, len(weights))
    plain = _csr(rowsum.kernel_product(b, weights, D, ndof), ndof)
    got_coo = rowsum.kernel_product(b, weights, D, ndof, whole_blocks=True)
    got = _csr(got_coo, ndof)
    want = _csr(rowsum.whole_node_blocks(*rowsum.scipy_product(b, weights, D, ndof), 2, ndof), ndof)
    assert len(got_coo[0]) == got.nnz  # no duplicates in the kernel's output
    assert np.array_equal(got.indptr, want.indptr) and np.array_equal(got.indices, want.indices)
    assert abs(got - want).max() <= 1e-13 * abs(want).max()
    assert got.nnz > plain.nnz and abs(got - plain).max() <= 1e-13 * abs(plain).max()
    assert ndof % 2 or _whole_blocks(got, 2)


def _assembled(tmp_path, monkeypatch, data, name):
    """(owned CSR (one rank) handed to PETSc, whether PETSc is told the matrix is
    symmetric, whether it is) of the case `data`."""
    from rpim_par.parallel import linalg

    seen = {}
    matrix_from_csr, mark_symmetric = linalg.matrix_from_csr, linalg.mark_symmetric

    def keep(csr, n_global, bsize):
        seen["csr"] = csr.copy()
        return matrix_from_csr(csr, n_global, bsize)

    def check(A, symmetric):
        mark_symmetric(A, symmetric)
        seen["told"] = A.isSymmetricKnown() == (True, True)
        seen["is"] = A.isSymmetric(1e-12 * abs(seen["csr"]).max())

    monkeypatch.setattr(linalg, "matrix_from_csr", keep)
    monkeypatch.setattr(linalg, "mark_symmetric", check)
    run_in_process(write_case(tmp_path, data, name + ".toml"), tmp_path / name)
    return seen["csr"], seen["told"], seen["is"]


def test_the_2d_matrix_has_whole_node_blocks_and_is_symmetric(tmp_path, monkeypatch):
    """The axisymmetric flat punch on quadtree nodes (cases/flat_punch.toml, coarser)."""
    data = variant(load_toml("flat_punch.toml"), **{"nodes.h0": 1.0, "nodes.slope": 0.3, "output.vtk": False})
    monkeypatch.setattr(rowsum, "use_kernels", lambda ndof, dim=2: True)
    kernels, told, symmetric = _assembled(tmp_path, monkeypatch, data, "numba")
    assert _whole_blocks(kernels, 2) and told and symmetric
    monkeypatch.setattr(rowsum, "use_kernels", lambda ndof, dim=2: False)  # scipy products, padded rows
    reference, _, _ = _assembled(tmp_path, monkeypatch, data, "numpy")
    assert _whole_blocks(reference, 2) and np.array_equal(reference.indices, kernels.indices)
    assert abs(reference - kernels).max() <= 1e-12 * abs(kernels).max()
    monkeypatch.setattr(rowsum, "WHOLE_BLOCK_DIMS", ())
    raw, _, _ = _assembled(tmp_path, monkeypatch, data, "raw")  # the products drop exact zeros of node blocks
    assert not _whole_blocks(raw, 2) and raw.nnz < kernels.nnz


def test_the_3d_matrix_is_symmetric(tmp_path, monkeypatch):
    """A coarse 3D flat punch on octree nodes (consistent Gauss); its exact zeros are
    dropped (rowsum.WHOLE_BLOCK_DIMS)."""
    csr, told, symmetric = _assembled(tmp_path, monkeypatch, _punch_3d(L=20.0, h0=2.0, slope=0.3, h_max=5.0), "3d")
    assert told and symmetric and not _whole_blocks(csr, 3)
