"""The compiled smoothed strain operator (core.operator_kernel) against the numpy/scipy
reference (core.strain_operators): the same CSR matrix (entries to round-off, the
same sparsity, columns sorted, duplicates summed) on chunks of smoothing cells of a
jittered node set, plane and axisymmetric kinematics, strain and displacement-gradient
rows, with and without the volumetric rows, padded supports (the dummy column)."""

import numpy as np
import pytest
from scipy.spatial import cKDTree

pytest.importorskip("numba")

from rpim_par.core import nodes as gen  # noqa: E402
from rpim_par.core import rowsum, smoothing  # noqa: E402
from rpim_par.core.discretisation import Discretisation  # noqa: E402
from rpim_par.core.geometry import Rectangle  # noqa: E402
from rpim_par.core.kinematics import kinematics  # noqa: E402
from rpim_par.core.rbf import make_basis  # noqa: E402
from rpim_par.core import strain_operators  # noqa: E402
from rpim_par.core.strain_operators import smoothed_strain_operator  # noqa: E402
from rpim_par.core.support import find_supports  # noqa: E402

RECT = Rectangle(0.5, 2.5, 0.0, 1.0)  # off the axis (axisymmetric hoop strain u_r / r)
RTOL = 1e-14


NODES = gen.jittered(RECT, (17, 9), 0.35, seed=5)


def _disc(model, rule):
    nodes = NODES
    tree = cKDTree(nodes)
    if rule == "radius":  # supports of varying size: padded
        find = lambda p: find_supports(tree, p, "radius", 9, 2.5)  # noqa: E731
    else:
        find = lambda p: find_supports(tree, p, "nearest", 12)  # noqa: E731
    return Discretisation(nodes, np.arange(len(nodes)), kinematics(model), make_basis("multiquadric"), "linear",
                          find, tree)


def _operator(monkeypatch, kernel, disc, cells, chosen, edge_order, **kw):
    """The operator by the numpy code (kernel 'numpy') or the compiled one ('numba');
    RPIM_PAR_KERNEL=numba in both, so that both use the same (compiled) shape
    functions, which differ from the numpy ones by far more than round-off."""
    monkeypatch.setenv("RPIM_PAR_KERNEL", "numba")
    if kernel == "numpy":
        monkeypatch.setattr(strain_operators, "use_kernels", lambda ndof, dim=2: False)
    else:
        monkeypatch.setattr(strain_operators, "use_kernels", rowsum.use_kernels)
    return smoothed_strain_operator(disc, cells, chosen, edge_order, **kw)


def _assert_same(got, want):
    assert got.shape == want.shape
    assert got.indices.dtype == want.indices.dtype and got.indptr.dtype == want.indptr.dtype
    assert np.array_equal(got.indptr, want.indptr)
    assert np.array_equal(got.indices, want.indices)
    for row in range(got.shape[0]):  # sorted within rows
        assert np.all(np.diff(got.indices[got.indptr[row]:got.indptr[row + 1]]) > 0)
    scale = np.abs(want.data).max()
    assert np.abs(got.data - want.data).max() <= RTOL * scale


@pytest.mark.parametrize("model", ["plane_stress", "axisymmetric"])
@pytest.mark.parametrize("rule", ["radius", "nearest"])
@pytest.mark.parametrize("gradient", [False, True])
@pytest.mark.parametrize("edge_order", [1, 2])
def test_kernel_operator_equals_the_numpy_one(monkeypatch, model, rule, gradient, edge_order):
    disc = _disc(model, rule)
    cells = smoothing.build_cells(RECT, (8, 4), 2)
    ids = np.arange(cells.ncells)
    rng = np.random.default_rng(3)
    chunks = [ids, ids[: len(ids) // 3], np.sort(rng.choice(ids, len(ids) // 2, replace=False))]
    for chosen in chunks:
        want = _operator(monkeypatch, "numpy", disc, cells, chosen, edge_order, gradient=gradient,
                         volumetric_rows=True)
        got = _operator(monkeypatch, "numba", disc, cells, chosen, edge_order, gradient=gradient,
                        volumetric_rows=True)
        _assert_same(got[0], want[0])
        _assert_same(got[2], want[2])  # the volumetric rows: the same code
        assert got[3] == want[3]
        plain = _operator(monkeypatch, "numba", disc, cells, chosen, edge_order, gradient=gradient)
        _assert_same(plain[0], want[0])
        assert plain[0].has_canonical_format
        if rule == "radius":
            assert want[0][:, disc.ndof].nnz == 0  # the dummy column: empty in both


def test_kernel_operator_in_a_solve(monkeypatch):
    """The same strains of a linear field from both operators (axisymmetric)."""
    disc = _disc("axisymmetric", "radius")
    cells = smoothing.build_cells(RECT, (8, 4), 2)
    ids = np.arange(cells.ncells)
    u = np.zeros(disc.ndof + 1)
    u[0:-1:2] = 0.3 * NODES[:, 0] - 0.2 * NODES[:, 1]
    u[1:-1:2] = 0.1 * NODES[:, 0] + 0.4 * NODES[:, 1]
    want = _operator(monkeypatch, "numpy", disc, cells, ids, 2)[0] @ u
    got = _operator(monkeypatch, "numba", disc, cells, ids, 2)[0] @ u
    assert np.allclose(got, want, rtol=1e-13, atol=1e-13 * np.abs(want).max())
