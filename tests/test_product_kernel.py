"""The compiled chunk products and row summation (core.product_kernel) against the
scipy reference (core.rowsum): the same entries to round-off on real chunks of
smoothing cells and Gauss points (padded supports: the dummy column), plane and
axisymmetric kinematics (k = 3, 4; displacement gradients k = 4, 5), constant and
per-point tangents (symmetric or not); the summation of COO pieces into the owned
rows' CSR; the RPIM_PAR_KERNEL switch."""

import numpy as np
import pytest
import scipy.sparse as sp
from scipy.spatial import cKDTree

pytest.importorskip("numba")

from rpim_par.core import nodes as gen  # noqa: E402
from rpim_par.core import kernel_choice, product_kernel, rowsum, summation_kernel  # noqa: E402
from rpim_par.core.discretisation import Discretisation  # noqa: E402
from rpim_par.core.geometry import Rectangle  # noqa: E402
from rpim_par.core.integration import GaussIntegration, SmoothedIntegration  # noqa: E402
from rpim_par.core.kinematics import kinematics  # noqa: E402
from rpim_par.core.materials import LinearElastic  # noqa: E402
from rpim_par.core.quadrature import cell_quadrature  # noqa: E402
from rpim_par.core.rbf import make_basis  # noqa: E402
from rpim_par.core.smoothing import build_cells  # noqa: E402
from rpim_par.core.support import find_supports  # noqa: E402

RECT = Rectangle(0.5, 2.5, 0.0, 1.0)  # off the axis (axisymmetric hoop strain u_r / r)
NODES = gen.jittered(RECT, (17, 9), 0.35, seed=5)
RTOL = 1e-12


def _disc(model, rule):
    tree = cKDTree(NODES)
    if rule == "radius":  # supports of varying size: padded with the dummy column
        find = lambda p: find_supports(tree, p, "radius", 9, 2.5)  # noqa: E731
    else:
        find = lambda p: find_supports(tree, p, "nearest", 12)  # noqa: E731
    return Discretisation(NODES, np.arange(len(NODES)), kinematics(model), make_basis("multiquadric"), "linear",
                          find, tree)


def _chunks(disc, scheme, gradient=False, budget=1 << 14):
    """The chunks (several, by a small budget) of an integration of RECT."""
    if scheme == "gauss":
        integration = GaussIntegration(cell_quadrature(RECT, (8, 4), 3), RECT, (8, 4), 2)
    else:
        integration = SmoothedIntegration(build_cells(RECT, (8, 4), 2), RECT, 2)
    integration.prepare(disc)
    chunks = list(integration.chunks(disc, budget=budget, gradient=gradient))
    assert len(chunks) > 1
    return chunks


def _csr(coo, ndof):
    rows, cols, vals = coo
    assert rows.dtype == np.int64 and cols.dtype == np.int64 and vals.dtype == np.float64
    return sp.csr_matrix((vals, (rows, cols)), shape=(ndof, ndof))


def _assert_same_product(got, want, ndof):
    """Equal to RTOL of the largest entry, and the same entries except those that
    are zero to round-off (an exact cancellation ends at 0 or at ~1e-17 depending on
    the order of the sums; both implementations drop exact zeros, as scipy does)."""
    a, b = _csr(got, ndof), _csr(want, ndof)
    scale = abs(b).max()
    assert abs(a - b).max() <= RTOL * scale
    only = abs(_pattern(a) - _pattern(b))
    assert np.all(abs(b[only.nonzero()]).toarray() <= 1e-14 * scale)
    assert np.all(abs(a[only.nonzero()]).toarray() <= 1e-14 * scale)
    assert only.nnz <= 1e-3 * b.nnz
    assert len(got[0]) == a.nnz  # duplicates summed
    rows, cols = got[0], got[1]
    assert np.all(np.diff(rows) >= 0) and np.all((np.diff(cols) > 0) | (np.diff(rows) > 0))  # sorted rows


def _pattern(m):
    p = m.copy()
    p.data[:] = 1.0
    return p


def _spd_tangents(n, k, seed):
    """Random symmetric positive definite (n, k, k)."""
    a = np.random.default_rng(seed).standard_normal((n, k, k))
    return np.einsum("pij,pkj->pik", a, a) + k * np.eye(k)


@pytest.mark.parametrize("model", ["plane_stress", "axisymmetric"])
@pytest.mark.parametrize("scheme,rule", [("smoothed", "nearest"), ("gauss", "nearest"), ("gauss", "radius")])
def test_kernel_product_equals_scipy_on_chunks(model, scheme, rule):
    disc = _disc(model, rule)
    law = LinearElastic(disc.kin, 1000.0, 0.3)
    D = law.evaluate(np.zeros((0, disc.kin.n_strain)))[1]
    ndof = disc.ndof
    workspace = np.empty(ndof + 1, dtype=np.int64)
    padded = False
    for i, ch in enumerate(_chunks(disc, scheme)):
        assert ch.b.shape == (disc.kin.n_strain * len(ch.weights), ndof + 1)
        padded |= bool(ch.b[:, ndof].nnz)
        n = len(ch.weights)
        for tangent in (D, np.broadcast_to(D, (n,) + D.shape), _spd_tangents(n, len(D), i)):
            want = rowsum.scipy_product(ch.b, ch.weights, tangent, ndof, workspace)
            _assert_same_product(rowsum.kernel_product(ch.b, ch.weights, tangent, ndof, workspace), want, ndof)
    assert padded == (rule == "radius")


@pytest.mark.parametrize("model", ["plane_strain", "axisymmetric"])
def test_kernel_product_with_unsymmetric_per_point_tangents(model):
    """Displacement-gradient operators (k = 4, 5) with tangents that are not
    symmetric (the general path; finite_strain.structural_rows uses such)."""
    disc = _disc(model, "radius")
    ndof = disc.ndof
    rng = np.random.default_rng(2)
    for ch in _chunks(disc, "gauss", gradient=True):
        n, m = len(ch.weights), ch.b.shape[0] // len(ch.weights)
        assert m == len(disc.kin.gradients)
        tangent = 1.0 + rng.random((n, m, m))
        want = rowsum.scipy_product(ch.b, ch.weights, tangent, ndof)
        _assert_same_product(rowsum.kernel_product(ch.b, ch.weights, tangent, ndof), want, ndof)


@pytest.mark.parametrize("group", [1, 2, 4])
@pytest.mark.parametrize("symmetric", [False, True])
def test_column_groups_and_symmetry_do_not_change_the_product(group, symmetric):
    disc = _disc("axisymmetric", "radius")
    ch = _chunks(disc, "gauss")[0]
    D = _spd_tangents(len(ch.weights), 4, 7)
    want = rowsum.scipy_product(ch.b, ch.weights, D, disc.ndof)
    got = product_kernel.chunk_product(ch.b, ch.weights, D, disc.ndof, group, symmetric,
                                       np.empty(disc.ndof + 1, dtype=np.int64))
    _assert_same_product(got, want, disc.ndof)


def test_kernel_product_of_general_rows():
    """Any CSR rows (k = 1, D = [[1]], as the volumetric rows of the projected
    formulation): unsorted columns, duplicate entries, empty rows, the dummy column,
    an odd ndof, and rows with a far column each (spans of many bitmap words for few
    columns: their columns are sorted instead)."""
    rng = np.random.default_rng(3)
    ndof, nrows = 100_001, 300
    rows = np.repeat(np.arange(nrows), rng.integers(0, 12, nrows))
    cols = (rows * 13 + rng.integers(0, 40, len(rows))) % ndof
    cols[rng.random(len(rows)) < 0.1] = ndof  # padding
    far = rng.random(len(rows)) < 0.1
    cols[far] = rng.integers(0, ndof, int(far.sum()))
    b = sp.csr_matrix((rng.standard_normal(len(rows)), (rows, cols)), shape=(nrows, ndof + 1))
    for r in range(nrows):  # unsorted within rows, with duplicates
        s, e = b.indptr[r], b.indptr[r + 1]
        if e > s:
            b.indices[s:e] = b.indices[s:e][rng.integers(0, e - s, e - s)]
    b.has_sorted_indices = False
    weights = rng.random(nrows)
    want = rowsum.scipy_product(b, weights, np.ones((1, 1)), ndof)
    _assert_same_product(rowsum.kernel_product(b, weights, np.ones((1, 1)), ndof), want, ndof)


def test_empty_products():
    ndof = 10
    b = sp.csr_matrix((6, ndof + 1))
    for product in (rowsum.scipy_product, rowsum.kernel_product):
        rows, cols, vals = product(b, np.ones(2), np.eye(3), ndof)
        assert len(rows) == len(cols) == len(vals) == 0
    only_dummy = sp.csr_matrix((np.ones(2), ([0, 3], [ndof, ndof])), shape=(6, ndof + 1))
    assert len(rowsum.kernel_product(only_dummy, np.ones(2), np.eye(3), ndof)[0]) == 0


def _pieces(rng, n_pieces, ndof):
    out = []
    for _ in range(n_pieces):
        n = int(rng.integers(0, 3000))
        rows = np.sort(rng.integers(0, ndof, n))  # sorted as the kernel's products, or not
        if rng.random() < 0.5:
            rows = rng.permutation(rows)
        out.append((rows, rng.integers(0, ndof, n), rng.standard_normal(n)))
    return out


@pytest.mark.parametrize("lo,hi", [(0, 500), (120, 380)])
def test_kernel_summation_equals_scipy(lo, hi):
    """OwnedRows with the kernels: the same owned CSR (sorted columns, duplicates
    summed, received ghosts added) and the same ghosts as with scipy."""
    rng = np.random.default_rng(4)
    ndof = 500
    pieces = _pieces(rng, 12, ndof)
    extra = (rng.integers(lo, hi, 400), rng.integers(0, ndof, 400), rng.standard_normal(400))
    result = {}
    for kernels in (False, True):
        owned = rowsum.OwnedRows(lo, hi, ndof)
        owned.kernels = kernels
        for rows, cols, vals in pieces:
            owned.add(rows, cols, vals)
        ghosts = owned.ghosts()
        m = owned.owned_csr(extra=extra)
        assert m.has_canonical_format and m.shape == (hi - lo, ndof)
        assert np.all(np.diff(m.indices[m.indptr[0]:m.indptr[1]]) > 0)
        result[kernels] = m, ghosts
    (a, ga), (b, gb) = result[False], result[True]
    np.testing.assert_array_equal(a.indptr, b.indptr)
    np.testing.assert_array_equal(a.indices, b.indices)
    np.testing.assert_allclose(b.data, a.data, rtol=1e-13, atol=1e-13)
    for x, y in zip(ga, gb):
        np.testing.assert_array_equal(np.sort(x), np.sort(y))
    rows = np.concatenate([p[0] for p in pieces] + [extra[0]])
    cols = np.concatenate([p[1] for p in pieces] + [extra[1]])
    vals = np.concatenate([p[2] for p in pieces] + [extra[2]])
    full = sp.coo_matrix((vals, (rows, cols)), shape=(ndof, ndof)).toarray()
    np.testing.assert_allclose(b.toarray(), full[lo:hi], atol=1e-12)


def test_summation_of_long_rows_with_many_runs():
    """Rows of several hundred entries made of many sorted runs (the merge sort)."""
    rng = np.random.default_rng(5)
    ndof = 3000
    pieces = [(np.zeros(700, dtype=np.int32), np.sort(rng.integers(0, ndof, 700)).astype(np.int32),
               rng.standard_normal(700)) for _ in range(9)]
    want = sp.coo_matrix((np.concatenate([p[2] for p in pieces]),
                          (np.concatenate([p[0] for p in pieces]), np.concatenate([p[1] for p in pieces]))),
                         shape=(1, ndof)).tocsr()
    got = summation_kernel.csr_from_pieces(list(pieces), (1, ndof))
    np.testing.assert_array_equal(got.indices, want.indices)
    np.testing.assert_allclose(got.data, want.data, rtol=1e-13, atol=1e-13)


def test_the_kernel_variable(monkeypatch):
    monkeypatch.setenv(rowsum.KERNEL_VARIABLE, "numpy")
    assert not rowsum.use_kernels(10**7)
    monkeypatch.setenv(rowsum.KERNEL_VARIABLE, "numba")
    assert rowsum.use_kernels(10)
    assert rowsum.OwnedRows(0, 10, 10).kernels
    monkeypatch.setenv(rowsum.KERNEL_VARIABLE, "fortran")
    with pytest.raises(ValueError, match=rowsum.KERNEL_VARIABLE):
        rowsum.use_kernels(10)
    monkeypatch.delenv(rowsum.KERNEL_VARIABLE)
    assert rowsum.use_kernels(1000)  # built ahead of time (core.aot_kernels): nothing to load
    monkeypatch.setattr(kernel_choice, "ahead_of_time", lambda name: False)  # just in time:
    assert not rowsum.use_kernels(1000)  # a small problem: not worth loading the kernels
    assert rowsum.use_kernels(10 * rowsum.KERNEL_MIN_DOFS_COLD)


@pytest.mark.parametrize("model", ["plane_stress", "axisymmetric"])
def test_row_blocks_are_the_coo_product_by_rows_and_sum_to_the_same_owned_rows(model):
    """chunk_product's row blocks hold the COO product's entries row by row; OwnedRows
    keeps its owned rows as such blocks and sends the others as ghosts: the same
    owned CSR and ghosts as the scipy path, for a middle range of rows (ghosts on
    both sides)."""
    disc = _disc(model, "nearest")
    D = LinearElastic(disc.kin, 1000.0, 0.3).evaluate(np.zeros((0, disc.kin.n_strain)))[1]
    ndof = disc.ndof
    lo, hi = ndof // 3 // 2 * 2, 2 * ndof // 3 // 2 * 2
    chunks = list(_chunks(disc, "smoothed"))
    for ch in chunks:
        rows, cols, vals = rowsum.kernel_product(ch.b, ch.weights, D, ndof, whole_blocks=True, index_dtype=np.int32)
        numbers, starts, bcols, bvals = rowsum.kernel_product(ch.b, ch.weights, D, ndof, whole_blocks=True,
                                                              index_dtype=np.int32, row_blocks=True)
        assert np.all(np.diff(numbers) > 0) and starts[0] == 0 and starts[-1] == len(bcols)
        np.testing.assert_array_equal(np.repeat(numbers, np.diff(starts)), rows)
        np.testing.assert_array_equal(bcols, cols)
        np.testing.assert_array_equal(bvals, vals)
    result = {}
    for kernels in (False, True):
        owned = rowsum.OwnedRows(lo, hi, ndof)
        owned.kernels = kernels
        for ch in chunks:
            owned.add_product(ch.b, ch.weights, D)
        ghosts = owned.ghosts()
        result[kernels] = owned.owned_csr(), sp.coo_matrix((ghosts[2], (ghosts[0], ghosts[1])), shape=(ndof, ndof))
    (a, ga), (b, gb) = result[False], result[True]
    assert len(ga.data) > 0 and np.any(ga.row < lo) and np.any(ga.row >= hi)
    np.testing.assert_array_equal(a.indptr, b.indptr)
    np.testing.assert_array_equal(a.indices, b.indices)
    np.testing.assert_allclose(b.data, a.data, rtol=1e-13, atol=1e-13 * abs(a.data).max())
    np.testing.assert_allclose(gb.toarray(), ga.toarray(), rtol=1e-13, atol=1e-13 * abs(a.data).max())
