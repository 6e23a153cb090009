"""RPIM shape functions: partition of unity, linear reproduction, Kronecker delta,
derivatives against finite differences, and clear errors on singular supports; every
test on both paths, the numpy code and the compiled kernel (core.shape_kernel)."""

import numpy as np
import pytest
from scipy.spatial import cKDTree

from rpim_par.core import nodes as gen
from rpim_par.core.geometry import Rectangle
from rpim_par.core.rbf import make_basis
from rpim_par.core.shape import shape_functions
from rpim_par.core.support import find_supports
from rpim_par.errors import NumericalError

RECT = Rectangle(0.0, 2.0, 0.0, 1.0)
NODES = gen.jittered(RECT, (15, 8), 0.3, seed=3)
TREE = cKDTree(NODES)
RNG = np.random.default_rng(7)
POINTS = np.column_stack([RNG.uniform(0, 2, 200), RNG.uniform(0, 1, 200)])
BASES = ["multiquadric", "gaussian", "thin_plate_spline"]


@pytest.fixture(autouse=True, params=["numpy", "numba"])
def kernel_path(request, monkeypatch):
    """Run each test with the numpy shape functions and with the compiled kernel."""
    monkeypatch.setenv("RPIM_PAR_KERNEL", request.param)
    return request.param


def _sf(points, basis="multiquadric", degree="linear", rule="nearest", n=16, supports=None):
    sup = supports or find_supports(TREE, points, rule, n, alpha_s=2.5)
    return sup, shape_functions(points, NODES, sup, make_basis(basis), degree)


@pytest.mark.parametrize("basis", BASES)
@pytest.mark.parametrize("rule", ["nearest", "radius"])
def test_partition_of_unity_and_linear_reproduction(basis, rule):
    sup, sf = _sf(POINTS, basis, "linear", rule)
    assert np.max(np.abs(sf.phi.sum(axis=1) - 1.0)) < 1e-10
    assert np.max(np.abs(sf.grad.sum(axis=1))) < 1e-8
    safe = np.where(sup.index >= 0, sup.index, 0)
    for f, grad in ((lambda p: 2.0 + 3.0 * p[..., 0] - 1.5 * p[..., 1], (3.0, -1.5)),):
        values = f(NODES)[safe] * (sup.index >= 0)
        assert np.max(np.abs(np.einsum("pn,pn->p", sf.phi, values) - f(POINTS))) < 1e-10
        g = np.einsum("pnk,pn->pk", sf.grad, values)
        assert np.max(np.abs(g - np.array(grad))) < 1e-8


def test_quadratic_basis_reproduces_quadratics():
    sup, sf = _sf(POINTS, "multiquadric", "quadratic", n=20)
    f = lambda p: 1.0 + p[..., 0] ** 2 - 2.0 * p[..., 0] * p[..., 1] + 0.5 * p[..., 1] ** 2
    values = f(NODES)[sup.index]
    assert np.max(np.abs(np.einsum("pn,pn->p", sf.phi, values) - f(POINTS))) < 1e-9


def test_pure_rbf_is_not_exact_for_linear_fields_but_close():
    sup, sf = _sf(POINTS, "multiquadric", "none")
    err = np.abs(sf.phi.sum(axis=1) - 1.0)
    assert err.max() > 1e-6  # RPIM without polynomial terms lacks partition of unity...
    assert err.max() < 0.2  # ...but approximates it


@pytest.mark.parametrize("degree", ["none", "linear"])
def test_kronecker_delta_at_nodes(degree):
    pts = NODES[::7]
    sup, sf = _sf(pts, degree=degree)
    ids = np.arange(len(NODES))[::7]
    expected = (sup.index == ids[:, None]).astype(float)
    # exact in exact arithmetic; in floating point it holds to about cond(R0) * eps,
    # and cond(R0) of these multiquadric supports reaches 4e8 (measured: 1.7e-9)
    assert np.max(np.abs(sf.phi - expected)) < 1e-8


@pytest.mark.parametrize("basis", BASES)
def test_derivatives_match_finite_differences(basis):
    """Central differences with the support frozen (as RPIM defines the derivative).
    The difference error must fall like h^2 until round-off (the moment matrices
    have condition numbers up to ~1e8) takes over near h = 1e-5; measured at
    h = 1e-4: 2.8e-7 (MQ), 2.5e-7 (Gaussian), 7.3e-7 (TPS), relative to max |grad|."""
    pts = POINTS[:50]
    sup = find_supports(TREE, pts, "nearest", 16)
    _, sf = _sf(pts, basis, supports=sup)
    scale = np.max(np.abs(sf.grad))
    errors = []
    for h in (1e-3, 1e-4):
        err = 0.0
        for k in range(2):
            e = np.zeros(2)
            e[k] = h
            _, plus = _sf(pts + e, basis, supports=sup)
            _, minus = _sf(pts - e, basis, supports=sup)
            fd = (plus.phi - minus.phi) / (2 * h)
            err = max(err, np.max(np.abs(fd - sf.grad[:, :, k])) / scale)
        errors.append(err)
    assert errors[1] < 1e-6
    assert errors[0] / errors[1] > 50  # second-order convergence of the difference


def test_padded_supports_give_zero_shape_functions():
    sup = find_supports(TREE, POINTS, "radius", 9, alpha_s=2.0)
    assert sup.count.min() < sup.index.shape[1]  # supports of different size
    _, sf = _sf(POINTS, supports=sup)
    assert np.all(sf.phi[sup.index < 0] == 0.0)


def test_coincident_nodes_are_a_clear_error():
    nodes = np.vstack([NODES, NODES[:1]])
    tree = cKDTree(nodes)
    sup = find_supports(tree, NODES[:1] + 1e-3, "nearest", 12)
    with pytest.raises(NumericalError, match=r"singular or ill-conditioned at the evaluation point \(0.001, 0.001\) with 12 support nodes"):
        shape_functions(NODES[:1] + 1e-3, nodes, sup, make_basis("multiquadric"), "linear")


def test_collinear_support_cannot_hold_linear_terms():
    nodes = np.column_stack([np.linspace(0, 1, 10), np.zeros(10)])
    tree = cKDTree(nodes)
    pt = np.array([[0.5, 0.0]])
    sup = find_supports(tree, pt, "nearest", 6)
    with pytest.raises(NumericalError, match="6 support nodes"):
        shape_functions(pt, nodes, sup, make_basis("multiquadric"), "linear")


def test_too_few_support_nodes_for_the_polynomial():
    sup = find_supports(TREE, POINTS[:3], "nearest", 4)
    with pytest.raises(NumericalError, match="needs at least 6 nodes"):
        shape_functions(POINTS[:3], NODES, sup, make_basis("multiquadric"), "quadratic")


def test_characteristic_length_of_a_regular_grid_is_close_to_its_spacing():
    grid = gen.grid(Rectangle(0, 1, 0, 1), (21, 21))
    sup = find_supports(cKDTree(grid), np.array([[0.5, 0.5]]), "radius", 9, alpha_s=2.5)
    h = 0.05
    assert 1.0 * h < sup.dc[0] < 1.5 * h


def test_a_support_far_wider_than_the_local_spacing_is_rejected():
    """Radius supports on a strongly graded set: at a coarse corner the support
    reaches into the fine cluster and |phi| reaches 8e2-2e4 (by the LAPACK build)
    although linear fields are still reproduced; that is reported instead of being used."""
    from rpim_par.core.nodes import quadtree

    nodes = quadtree(Rectangle(0, 2, 0, 1), 0.05, 0.4, [[2.0, 1.0]])
    pt = np.array([[0.01417582, 0.9793664]])
    sup = find_supports(cKDTree(nodes), pt, "radius", 9, alpha_s=2.5)
    with pytest.raises(NumericalError, match="far wider than the local node spacing"):
        shape_functions(pt, nodes, sup, make_basis("multiquadric"), "linear")
    near = find_supports(cKDTree(nodes), pt, "nearest", 16)
    sf = shape_functions(pt, nodes, near, make_basis("multiquadric"), "linear")
    assert np.abs(sf.phi).max() < 10
