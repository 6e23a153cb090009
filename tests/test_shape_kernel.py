"""The compiled shape-function kernel (core.shape_kernel) against the numpy path of
core.shape, its 3D shape functions, and the same errors from both paths."""

import numpy as np
import pytest
from scipy.spatial import cKDTree

from rpim_par.core import nodes as gen
from rpim_par.core import kernel_choice, shape
from rpim_par.core import shape_kernel  # noqa: F401  (numba is required: fail, do not skip)
from rpim_par.core.geometry import Rectangle
from rpim_par.core.rbf import make_basis
from rpim_par.core.shape import shape_functions
from rpim_par.core.support import Supports, find_supports
from rpim_par.errors import NumericalError

RECT = Rectangle(0.0, 2.0, 0.0, 1.0)
NODES = gen.jittered(RECT, (21, 11), 0.3, seed=4)
TREE = cKDTree(NODES)
RNG = np.random.default_rng(11)
POINTS = np.column_stack([RNG.uniform(0, 2, 300), RNG.uniform(0, 1, 300)])
SUPPORTS = {
    "radius": find_supports(TREE, POINTS, "radius", 9, alpha_s=1.5),  # 10 to 19 nodes, padded
    "nearest": find_supports(TREE, POINTS, "nearest", 12),
}
DEGREES = ["none", "linear", "quadratic"]
# alpha_c = 1: the paper's alpha_c = 2 is tested on its own below
BASES = {"multiquadric": dict(alpha_c=1.0), "gaussian": {}, "thin_plate_spline": {}}


def _both(monkeypatch, *args):
    """(numpy path, kernel) shape functions of the same arguments."""
    monkeypatch.setenv(shape.KERNEL_VARIABLE, "numpy")
    reference = shape_functions(*args)
    monkeypatch.setenv(shape.KERNEL_VARIABLE, "numba")
    return reference, shape_functions(*args)


def _relative(got, want, axes):
    """Largest per-point difference relative to the point's largest |want|."""
    return np.max(np.abs(got - want).max(axis=axes) / np.abs(want).max(axis=axes))


@pytest.mark.parametrize("rule", sorted(SUPPORTS))
@pytest.mark.parametrize("degree", DEGREES)
@pytest.mark.parametrize("basis", sorted(BASES))
def test_kernel_equals_the_numpy_path(monkeypatch, basis, degree, rule):
    """Measured: at most 4.0e-11 (phi) and 4.1e-11 (grad); exactly 0 on padded entries."""
    sup = SUPPORTS[rule]
    ref, got = _both(monkeypatch, POINTS, NODES, sup, make_basis(basis, **BASES[basis]), degree)
    assert got.phi.shape == ref.phi.shape and got.grad.shape == ref.grad.shape
    assert _relative(got.phi, ref.phi, 1) < 1e-10
    assert _relative(got.grad, ref.grad, (1, 2)) < 1e-10
    assert np.all(got.phi[sup.index < 0] == 0.0) and np.all(got.grad[sup.index < 0] == 0.0)


@pytest.mark.parametrize("degree", DEGREES)
def test_the_papers_multiquadric_agrees_to_its_conditioning(monkeypatch, degree):
    """alpha_c = 2, q = 1.03 is nearly flat: cond(G) reaches 1e7 on 12-node supports,
    numpy's own phi differs from an extended-precision refinement by up to 1.1e-10
    and a 1-ulp change of G moves it by 2e-10 (measured).  The two paths agree to
    4.5e-10 (phi) and 3.4e-10 (grad) here, measured; both are that far from exact."""
    for sup in SUPPORTS.values():
        ref, got = _both(monkeypatch, POINTS, NODES, sup, make_basis("multiquadric"), degree)
        assert _relative(got.phi, ref.phi, 1) < 2e-9
        assert _relative(got.grad, ref.grad, (1, 2)) < 2e-9


def _jittered_cube(n, jitter, seed):
    """n^3 nodes of the unit cube, each moved by up to jitter times the spacing."""
    axis = np.linspace(0.0, 1.0, n)
    grid = np.stack(np.meshgrid(axis, axis, axis, indexing="ij"), axis=-1).reshape(-1, 3)
    rng = np.random.default_rng(seed)
    return grid + rng.uniform(-jitter, jitter, grid.shape) / (n - 1)


NODES_3D = _jittered_cube(9, 0.3, seed=2)
POINTS_3D = np.random.default_rng(5).uniform(0.05, 0.95, (200, 3))
SUPPORTS_3D = find_supports(cKDTree(NODES_3D), POINTS_3D, "radius", 12, alpha_s=1.5)  # 13 to 31 nodes


def _linear_3d(p):
    return 0.5 + 2.0 * p[..., 0] - 3.0 * p[..., 1] + 1.5 * p[..., 2]


def _quadratic_3d(p):
    x, y, z = p[..., 0], p[..., 1], p[..., 2]
    return 1.0 + x * x - 2.0 * x * y + 0.5 * y * z + 0.3 * z * z - y * y + x * z


@pytest.mark.parametrize("degree", ["linear", "quadratic"])
@pytest.mark.parametrize("basis", sorted(BASES))
def test_3d_shape_functions_reproduce_their_polynomials(monkeypatch, basis, degree):
    """Measured: errors of at most 4.4e-15 (phi) and 2.9e-14 (gradients)."""
    monkeypatch.setenv(shape.KERNEL_VARIABLE, "numba")
    sup = SUPPORTS_3D
    assert len(np.unique(sup.count)) > 5
    sf = shape_functions(POINTS_3D, NODES_3D, sup, make_basis(basis), degree)
    assert sf.grad.shape == sup.index.shape + (3,)
    used = sup.index >= 0
    safe = np.where(used, sup.index, 0)
    assert np.all(sf.phi[~used] == 0.0)
    assert np.max(np.abs(sf.phi.sum(axis=1) - 1.0)) < 1e-10
    assert np.max(np.abs(sf.grad.sum(axis=1))) < 1e-10
    values = _linear_3d(NODES_3D)[safe] * used
    assert np.max(np.abs(np.einsum("pn,pn->p", sf.phi, values) - _linear_3d(POINTS_3D))) < 1e-10
    assert np.max(np.abs(np.einsum("pnk,pn->pk", sf.grad, values) - [2.0, -3.0, 1.5])) < 1e-10
    if degree == "quadratic":
        values = _quadratic_3d(NODES_3D)[safe] * used
        assert np.max(np.abs(np.einsum("pn,pn->p", sf.phi, values) - _quadratic_3d(POINTS_3D))) < 1e-10


def test_3d_without_polynomial_and_the_2d_only_numpy_path(monkeypatch):
    monkeypatch.setenv(shape.KERNEL_VARIABLE, "numba")
    sf = shape_functions(POINTS_3D, NODES_3D, SUPPORTS_3D, make_basis("multiquadric"), "none")
    assert np.all(np.isfinite(sf.grad)) and np.max(np.abs(sf.phi.sum(axis=1) - 1.0)) < 0.2
    monkeypatch.setenv(shape.KERNEL_VARIABLE, "numpy")
    with pytest.raises(ValueError, match="2D only"):
        shape_functions(POINTS_3D, NODES_3D, SUPPORTS_3D, make_basis("multiquadric"), "linear")


def _error_of_both(monkeypatch, *args):
    """The NumericalError messages of the numpy path and of the kernel."""
    messages = []
    for choice in ("numpy", "numba"):
        monkeypatch.setenv(shape.KERNEL_VARIABLE, choice)
        with pytest.raises(NumericalError) as info:
            shape_functions(*args)
        messages.append(str(info.value))
    return messages


def test_coincident_nodes_give_the_same_error(monkeypatch):
    nodes = np.vstack([NODES, NODES[:1]])
    points = NODES[:1] + 1e-3
    sup = find_supports(cKDTree(nodes), points, "nearest", 12)
    numpy_message, kernel_message = _error_of_both(monkeypatch, points, nodes, sup, make_basis("multiquadric"), "linear")
    assert kernel_message == numpy_message
    assert "singular or ill-conditioned at the evaluation point (0.001, 0.001) with 12 support nodes" in kernel_message


def test_too_few_nodes_for_the_polynomial_give_the_same_error(monkeypatch):
    sup = find_supports(TREE, POINTS[:3], "nearest", 4)
    numpy_message, kernel_message = _error_of_both(monkeypatch, POINTS[:3], NODES, sup, make_basis("gaussian"), "quadratic")
    assert kernel_message == numpy_message and "needs at least 6 nodes" in kernel_message


def test_the_same_bad_point_is_reported_first(monkeypatch):
    """Three bad points: collinear supports of 14 and 12 nodes, then 12 nodes with a
    coincident pair.  The numpy path visits support sizes in ascending order and in
    each block reports coincident nodes before other failures: the third point."""
    line = np.column_stack([np.linspace(0.0, 1.0, 14), np.full(14, 5.0)])
    nodes = np.vstack([NODES, NODES[:1], line])  # node len(NODES) coincides with node 0
    on_line = len(NODES) + 1 + np.arange(14)
    points = np.array([[0.5, 5.0], [0.4, 5.0], NODES[0] + 1e-3, [1.7, 0.1]])
    near = find_supports(cKDTree(nodes), points, "nearest", 14)
    index = np.full((4, 14), -1)
    index[0] = on_line
    index[1, :12] = on_line[:12]
    index[2:, :12] = near.index[2:, :12]  # point 2: the coincident pair; point 3: healthy
    sup = Supports(index, np.array([14, 12, 12, 12]), near.radius, near.dc)
    numpy_message, kernel_message = _error_of_both(monkeypatch, points, nodes, sup, make_basis("multiquadric"), "linear")
    assert kernel_message == numpy_message
    assert "(0.001, 0.001) with 12 support nodes" in kernel_message


def test_the_kernel_choice(monkeypatch):
    monkeypatch.setenv(shape.KERNEL_VARIABLE, "fortran")
    with pytest.raises(ValueError, match="RPIM_PAR_KERNEL"):
        shape.kernel()
    monkeypatch.setenv(shape.KERNEL_VARIABLE, "numpy")
    assert shape.kernel() is None
    monkeypatch.delenv(shape.KERNEL_VARIABLE)
    # unset, with the kernel built ahead of time (core.aot_kernels): the kernel at once
    monkeypatch.setattr(shape, "_evaluated", [0])
    assert shape.kernel() is kernel_choice.load("shape_kernel") is not shape_kernel
    # unset, just in time: numpy for the first KERNEL_AFTER_POINTS points of a process (2D), then the kernel
    monkeypatch.setattr(kernel_choice, "ahead_of_time", lambda name: False)
    monkeypatch.setattr(shape, "_compiled_kernel", lambda: shape_kernel)
    assert shape.kernel() is None
    assert shape.kernel(3) is shape_kernel
    shape_functions(POINTS, NODES, SUPPORTS["nearest"], make_basis("multiquadric"), "linear")
    assert shape._evaluated[0] == len(POINTS)
    monkeypatch.setattr(shape, "_evaluated", [shape.KERNEL_AFTER_POINTS])
    assert shape.kernel() is shape_kernel
    monkeypatch.setattr(shape, "_compiled_kernel", lambda: ImportError("No module named 'numba'"))
    assert shape.kernel() is None  # the default falls back to numpy
    monkeypatch.setenv(shape.KERNEL_VARIABLE, "numba")
    with pytest.raises(ImportError, match="numba"):
        shape.kernel()
