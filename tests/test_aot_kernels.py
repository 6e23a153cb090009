"""core.aot_kernels: the shape and support-selection kernels built ahead of time (by
`make setup`) against the just-in-time (numba) kernels they are compiled from: the
same results bit for bit, no numba in a process that uses them, and no stale build."""

import json
import os
import subprocess
import sys

import h5py
import numpy as np
import pytest
import scipy.sparse

from rpim_par.core import aot_kernels, kernel_choice, shape, shape_kernel, support_kernel
from rpim_par.core import nodes as gen
from rpim_par.core.geometry import Box, Rectangle
from rpim_par.core.rbf import make_basis
from rpim_par.core.spatial import cKDTree
from rpim_par.core.support import find_supports, tie_order

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
RNG = np.random.default_rng(5)
NODES_2D = gen.jittered(Rectangle(0.0, 2.0, 0.0, 1.0), (21, 11), 0.3, seed=2)
POINTS_2D = np.column_stack([RNG.uniform(0, 2, 400), RNG.uniform(0, 1, 400)])
NODES_3D = gen.jittered(Box((0.0, 0.0, 0.0), (1.0, 1.0, 1.0)), (7, 7, 7), 0.3, seed=3)
POINTS_3D = RNG.uniform(0, 1, (200, 3))
BASES = {"multiquadric": {}, "gaussian": {}, "thin_plate_spline": {}}


def built():
    """The shape kernel's stand-in; fails where `make setup` did not build the kernels
    (skips only where this numba has no ahead-of-time compiler to build them with)."""
    module = aot_kernels.kernels("shape_kernel")
    if module is None:
        try:
            import numba.pycc  # noqa: F401
        except ImportError:
            pytest.skip("this numba has no numba.pycc: the kernels run just in time")
    assert module is not None, "the kernels are not built ahead of time: run `make setup`"
    return module


def _arguments(kernel, points, nodes, sup, basis=make_basis("multiquadric"), degree="linear"):
    """kernel.shape_kernel's arguments as core.shape passes them (phi, grad, status zero)."""
    count = np.ascontiguousarray(sup.count, dtype=np.int64)
    order = np.argsort(count, kind="stable")
    npts, width = sup.index.shape
    phi, grad = np.zeros((npts, width)), np.zeros((npts, width, points.shape[1]))
    status = np.zeros(npts, dtype=np.int8)
    code, p1, p2 = kernel.basis_parameters(basis)
    return (np.ascontiguousarray(points, dtype=np.float64), np.ascontiguousarray(nodes, dtype=np.float64),
            np.ascontiguousarray(sup.index, dtype=np.int64), count, order,
            np.ascontiguousarray(sup.dc, dtype=np.float64), code, p1, p2, kernel.DEGREE_CODES[degree],
            shape.RESIDUAL_TOLERANCE, shape.UNITY_TOLERANCE, shape.COINCIDENT_TOLERANCE, shape.PHI_LIMIT,
            phi, grad, status)


def _run(kernel, points, nodes, sup, basis, degree):
    """(phi, grad, status) of kernel.shape_kernel called as core.shape calls it."""
    args = _arguments(kernel, points, nodes, sup, basis, degree)
    kernel.shape_kernel(*args)
    return args[-3:]


def test_make_setup_built_the_kernels_from_the_current_sources():
    module = built()
    for name in ("shape_kernel", "support_kernel", "product_kernel", "summation_kernel", "operator_kernel"):
        assert kernel_choice.ahead_of_time(name)
    assert not kernel_choice.ahead_of_time("no_such_kernel")
    assert module.DEGREE_CODES == shape_kernel.DEGREE_CODES


@pytest.mark.parametrize("degree", ["none", "linear", "quadratic"])
@pytest.mark.parametrize("basis", sorted(BASES))
@pytest.mark.parametrize("dim", [2, 3])
def test_the_built_shape_kernel_gives_the_just_in_time_results_bit_for_bit(basis, degree, dim):
    nodes, points = (NODES_2D, POINTS_2D) if dim == 2 else (NODES_3D, POINTS_3D)
    sup = find_supports(cKDTree(nodes), points, "radius", 9 if dim == 2 else 20, alpha_s=1.6)
    args = (points, nodes, sup, make_basis(basis, **BASES[basis]), degree)
    for got, want in zip(_run(built(), *args), _run(shape_kernel, *args)):
        assert np.array_equal(got, want)


def test_failing_points_get_the_same_status_from_both():
    nodes = NODES_2D.copy()
    nodes[1] = nodes[0]  # a coincident pair
    points = POINTS_2D.copy()
    points[:50] = nodes[0] + 1e-3
    sup = find_supports(cKDTree(nodes), points, "nearest", 12)
    args = (points, nodes, sup, make_basis("multiquadric"), "linear")
    got, want = _run(built(), *args), _run(shape_kernel, *args)
    assert np.any(want[2] != shape_kernel.OK)
    for a, b in zip(got, want):
        assert np.array_equal(a, b)


def test_the_built_support_selection_gives_the_just_in_time_nodes():
    built()
    lattice = gen.grid(Rectangle(0.0, 1.0, 0.0, 1.0), (11, 11))  # many equal distances
    tree = cKDTree(lattice)
    dist, index = tree.query(POINTS_2D / 2.0, k=16)
    keys = tie_order(lattice)
    got = aot_kernels.kernels("support_kernel").select_nearest(dist, index, keys, 12)
    want = support_kernel.select_nearest(dist, index, keys, 12)
    assert np.array_equal(got[0], want[0]) and np.array_equal(got[1], want[1])
    assert got[1].dtype == np.int64


@pytest.mark.parametrize("case", ["cantilever.toml", "indentation_projected.toml", "indentation_3d.toml"])
def test_a_run_with_every_kernel_imports_no_numba(case, tmp_path):
    """RPIM_PAR_KERNEL=numba: every compiled kernel at any size (the shape functions,
    the support selection, the smoothed operator, the chunk products, the summation)."""
    built()
    probe = ("import json, sys; import rpim_par.__main__ as cli; "
             f"code = cli.main(['cases/{case}', '--quiet', '--output', {str(tmp_path)!r}]); "
             "from rpim_par.core import rowsum, shape; "
             "print(json.dumps([code, shape.kernel(3) is not None, rowsum.use_kernels(10), "
             "'numba' in sys.modules, 'llvmlite' in sys.modules]))")
    env = {k: v for k, v in os.environ.items() if k != aot_kernels.AOT_VARIABLE}
    env[kernel_choice.VARIABLE] = "numba"
    out = subprocess.run([sys.executable, "-c", probe], cwd=ROOT, env=env, capture_output=True, text=True, check=True)
    report = next(line for line in out.stdout.splitlines() if line.startswith("["))  # before PETSc's finalize
    assert json.loads(report) == [0, True, True, False, False]


def test_the_built_products_summation_and_operator_give_the_just_in_time_matrix_bit_for_bit(tmp_path):
    """The cantilever with every kernel, built ahead of time and just in time
    (RPIM_PAR_AOT=0): the same fields to the last bit (one rank: no run-to-run noise)."""
    built()
    fields = []
    for aot in ("1", "0"):
        env = dict(os.environ, **{kernel_choice.VARIABLE: "numba", aot_kernels.AOT_VARIABLE: aot})
        out = tmp_path / aot
        subprocess.run([sys.executable, "-m", "rpim_par", "cases/cantilever.toml", "--quiet", "--output", str(out)],
                       cwd=ROOT, env=env, check=True, capture_output=True)
        with h5py.File(out / "cantilever.h5") as f:
            fields.append({name: f["fields"][name][()] for name in ("displacement", "stress")})
    for name in fields[0]:
        assert np.array_equal(fields[0][name], fields[1][name])


def test_a_3d_chunk_product_is_the_same_from_both(monkeypatch):
    """3D products (no node blocks), the built variants against numba's dispatchers."""
    built()
    from rpim_par.core import lazy_jit, product_kernel

    rng = np.random.default_rng(8)
    npts, k, ndof = 40, 6, 300
    b = scipy.sparse.random(k * npts, ndof + 1, density=0.05, random_state=9, format="csr")
    b.indices = b.indices.astype(np.int32)
    weights = rng.random(npts)
    D = np.ascontiguousarray(np.broadcast_to(np.eye(k) + 0.1, (npts, k, k)))
    args = (b, weights, D, ndof, 1, True, np.empty(ndof + 1, dtype=np.int64))
    built_product = product_kernel.chunk_product(*args)
    kernels = {n: v for n, v in vars(product_kernel).items() if isinstance(v, lazy_jit.Kernel)}
    assert kernels and all(v.jit is None for v in kernels.values())  # the built variants served it
    try:
        lazy_jit.jit_module(product_kernel)
        jit_product = product_kernel.chunk_product(*args)
    finally:
        for name, kernel in kernels.items():
            kernel.jit = None
            setattr(product_kernel, name, kernel)
    for a, c in zip(built_product, jit_product):
        assert np.array_equal(a, c)


def test_the_built_grid_search_gives_the_just_in_time_nodes(monkeypatch):
    """core.grid_kernel's k nearest of a batch (core.support.batch_nearest), the built
    variant against numba's dispatcher: the same nodes and distances, 2D and 3D."""
    built()
    from rpim_par.core import grid_kernel, lazy_jit, support
    from rpim_par.core.node_tree import NodeTree

    monkeypatch.setenv(kernel_choice.VARIABLE, "numba")
    to_the_tree, search = [], support.nearest_nodes
    monkeypatch.setattr(support, "nearest_nodes", lambda tree, points, *a, **o: to_the_tree.append(len(points)) or
                        search(tree, points, *a, **o))
    answers = []
    for nodes, k in ((gen.jittered(Rectangle(0.0, 4.0, 0.0, 2.0), (61, 31), 0.3, seed=4), 9), (NODES_3D, 16)):
        lower, upper = nodes.min(axis=0) + 0.2, nodes.max(axis=0) - 0.2
        points = RNG.uniform(lower, upper, (800, nodes.shape[1]))
        tree = NodeTree(nodes)
        keys = tie_order(tree.data)
        kernel = grid_kernel.grid_nearest
        assert isinstance(kernel, lazy_jit.Kernel) and kernel.jit is None
        built_answer = support.batch_nearest(tree, points, k, keys=keys)
        assert kernel.jit is None  # the built variant served it
        try:
            lazy_jit.jit_module(grid_kernel)
            jit_answer = support.batch_nearest(tree, points, k, keys=keys)
        finally:
            kernel.jit = None
            grid_kernel.grid_nearest = kernel
        answers.append((built_answer, jit_answer))
    assert sum(to_the_tree) < 2 * 2 * 800 / 10  # the grid answered nearly every point
    for (d_built, i_built), (d_jit, i_jit) in answers:
        assert d_built.tobytes() == d_jit.tobytes() and np.array_equal(i_built, i_jit)


def test_an_edited_kernel_is_not_served_by_the_older_build(monkeypatch, tmp_path):
    built()
    for name in aot_kernels.SOURCES:
        (tmp_path / name).write_bytes(open(os.path.join(aot_kernels.FOLDER, name), "rb").read())
    monkeypatch.setattr(aot_kernels, "FOLDER", str(tmp_path))
    assert aot_kernels.module_name() == aot_kernels.load().__name__.rsplit(".", 1)[1]
    with open(tmp_path / "shape_kernel.py", "a") as f:
        f.write("\n# an edit\n")
    assert aot_kernels.module_name() != aot_kernels.load().__name__.rsplit(".", 1)[1]
    aot_kernels.load.cache_clear()
    try:
        assert aot_kernels.load() is None
    finally:
        monkeypatch.undo()
        aot_kernels.load.cache_clear()
    assert aot_kernels.load() is not None


def test_rpim_par_aot_0_leaves_the_build_unused(monkeypatch):
    built()
    monkeypatch.setenv(aot_kernels.AOT_VARIABLE, "0")
    aot_kernels.load.cache_clear()
    try:
        assert aot_kernels.load() is None and aot_kernels.kernels("shape_kernel") is None
    finally:
        monkeypatch.delenv(aot_kernels.AOT_VARIABLE)
        aot_kernels.load.cache_clear()


def test_arguments_of_other_types_are_refused_not_read():
    """The compiled functions read whatever they are given (an int32 index as int64:
    garbage, or a crash); the stand-in checks the exported types first."""
    module = built()
    sup = find_supports(cKDTree(NODES_2D), POINTS_2D[:20], "nearest", 12)
    args = list(_arguments(module, POINTS_2D[:20], NODES_2D, sup))
    args[2] = args[2].astype(np.int32)
    with pytest.raises(TypeError, match="built ahead of time"):
        module.shape_kernel(*args)
    args[2] = np.asfortranarray(args[2].astype(np.int64))
    with pytest.raises(TypeError, match="built ahead of time"):
        module.shape_kernel(*args)
    select = aot_kernels.kernels("support_kernel").select_nearest
    with pytest.raises(TypeError, match="built ahead of time"):
        select(np.zeros((3, 16)), np.zeros((3, 16), dtype=np.int64), np.zeros(30, dtype=np.int64), 12)
