"""Smoothed strain operators held as dense cell blocks (core.cell_blocks, built by
core.operator_kernel.smoothed_blocks, multiplied by core.product_kernel.
cell_block_product) against the CSR the operator kernel builds: the same operator
(its explicit zeros aside) and the same chunk products bit for bit, 2D plane and
axisymmetric (the hoop row at the centres), padded supports, displacement
gradients, per-point and unsymmetric tangents, and 3D (column groups of two DOFs
across nodes)."""

import dataclasses
import os

import numpy as np
import pytest

pytest.importorskip("numba")

from rpim_par.core import kernel_choice, rowsum  # noqa: E402
from rpim_par.core.cell_blocks import CellBlocks  # noqa: E402
from test_product_kernel import _disc, _spd_tangents  # noqa: E402
from rpim_par.core.geometry import Rectangle  # noqa: E402
from rpim_par.core.integration import SmoothedIntegration  # noqa: E402
from rpim_par.core.smoothing import build_cells  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
RECT = Rectangle(0.5, 2.5, 0.0, 1.0)


@pytest.fixture(autouse=True)
def _kernels(monkeypatch):
    """The compiled kernels at any size (cell blocks are made only where they are used)."""
    monkeypatch.setenv(kernel_choice.VARIABLE, "numba")


def _chunk_pairs(disc, integration, budget, gradient=False):
    """[(chunk with a CSR b, the same chunk with CellBlocks)] of an integration."""
    csr = integration.chunks(disc, budget=budget, gradient=gradient)
    blocks = integration.chunks(disc, budget=budget, gradient=gradient, cell_blocks=True)
    pairs = list(zip(csr, blocks))
    assert len(pairs) > 1 and all(isinstance(b.b, CellBlocks) for _, b in pairs)
    return pairs


def _assert_same_operator(csr, cells):
    want = csr.copy()
    want.eliminate_zeros()  # the CSR keeps a sum that cancels exactly; the blocks hold a zero there
    got = cells.tocsr()
    assert got.shape == want.shape == cells.shape
    assert np.array_equal(got.indptr, want.indptr) and np.array_equal(got.indices, want.indices)
    assert np.array_equal(got.data, want.data)


def _assert_same_products(a, b, tangent, ndof):
    """The COO products (rows repeated), whole node blocks or not, the same to the bit."""
    for whole in (False, True):
        want = rowsum.kernel_product(a.b, a.weights, tangent, ndof, whole_blocks=whole)
        got = rowsum.kernel_cell_product(b.b, b.weights, tangent, ndof, whole_blocks=whole)
        for x, y in zip(got, want):
            assert x.dtype == y.dtype and np.array_equal(x, y)


@pytest.mark.parametrize("model", ["plane_stress", "axisymmetric"])
@pytest.mark.parametrize("rule", ["nearest", "radius"])
@pytest.mark.parametrize("gradient", [False, True])
def test_cell_blocks_are_the_csr_operator_and_give_the_same_products(model, rule, gradient):
    disc = _disc(model, rule)
    integration = SmoothedIntegration(build_cells(RECT, (8, 4), 2), RECT, 2)
    for i, (a, b) in enumerate(_chunk_pairs(disc, integration, 1 << 14, gradient)):
        assert np.array_equal(a.weights, b.weights) and np.array_equal(a.units, b.units)
        _assert_same_operator(a.b, b.b)
        n, k = len(a.weights), b.b.k
        tangents = [_spd_tangents(n, k, i), 1.0 + np.random.default_rng(i).random((n, k, k))]  # unsymmetric
        if not gradient:
            tangents.append(np.eye(k)[None] * np.arange(1.0, k + 1.0)[None, :, None])
        for tangent in tangents:
            _assert_same_products(a, b, tangent, disc.ndof)


def test_cell_blocks_in_3d():
    """Octree smoothing cells of the 3D indentation case's nodes (rank 0 of 2), column groups
    of 2 DOFs (COLUMN_GROUP) against 3 DOFs per node."""
    from rpim_par import driver
    from rpim_par.io.case import load_case
    from rpim_par.problem import make_problem
    from rpim_par.rank_integration import rank_integration

    case = load_case(os.path.join(ROOT, "cases", "indentation_3d.toml"))
    case = dataclasses.replace(case, quadrature=dataclasses.replace(case.quadrature, scheme="smoothed"))
    problem = make_problem(case)
    disc, part = driver.discretisation(case, problem, 2)
    integration, _, _ = rank_integration(case, problem.nodes, disc.tree, part.curve, 0, False)
    D = problem.law.evaluate(np.zeros((0, problem.kin.n_strain)))[1]
    assert disc.dim == 3 and rowsum.COLUMN_GROUP != disc.dim
    for a, b in _chunk_pairs(disc, integration, 1 << 19)[:2]:
        _assert_same_operator(a.b, b.b)
        _assert_same_products(a, b, D, disc.ndof)
