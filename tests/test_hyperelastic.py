"""Finite strain: the neo-Hookean law (stress and tangent against finite differences
and the Cauchy stress of the closed form), its small-strain limit (the linear law's
stiffness, also in the projected split), and the finite-strain patch test
(a homogeneous deformation reproduced exactly by the displacement-gradient operators;
its interior residual zero with smoothing cells)."""

import numpy as np
import pytest
from scipy.spatial import cKDTree

from rpim_par.core import assembly, finite_strain, volumetric
from rpim_par.core import nodes as gen
from rpim_par.core.discretisation import Discretisation
from rpim_par.core.geometry import Rectangle
from rpim_par.core.hyperelastic import NeoHookean
from rpim_par.core.integration import GaussIntegration, SmoothedIntegration
from rpim_par.core.kinematics import kinematics
from rpim_par.core.materials import LinearElastic
from rpim_par.core.quadrature import cell_quadrature
from rpim_par.core.rbf import make_basis
from rpim_par.core.smoothing import build_cells
from rpim_par.core.support import find_supports

RECT = Rectangle(1.0, 3.0, 0.0, 1.0)
NODES = gen.jittered(RECT, (11, 6), 0.3, seed=4)
MODELS = ("plane_strain", "axisymmetric")


def _disc(model):
    tree = cKDTree(NODES)
    return Discretisation(NODES, np.arange(len(NODES)), kinematics(model), make_basis("multiquadric"), "linear",
                          lambda p: find_supports(tree, p, "nearest", 12))


def _integration(scheme):
    if scheme == "gauss":
        return GaussIntegration(cell_quadrature(RECT, (5, 3), 3), RECT, (5, 3), 2)
    return SmoothedIntegration(build_cells(RECT, (5, 3), 2), RECT, 2)


def _dense(owned, ndof):
    return owned.owned_csr().toarray()[:, :ndof]


@pytest.mark.parametrize("model", MODELS)
def test_stress_and_tangent_against_finite_differences(model):
    law = NeoHookean(kinematics(model), 1000.0, 0.45)
    F = np.eye(3) + 0.25 * np.random.default_rng(1).standard_normal((5, 3, 3))
    P, A, _ = law.evaluate(F)
    h = 1e-6
    for k in range(3):
        for L in range(3):
            dF = np.zeros((3, 3))
            dF[k, L] = h
            P_fd = (law.energy(F + dF) - law.energy(F - dF)) / (2 * h)
            A_fd = (law.evaluate(F + dF)[0] - law.evaluate(F - dF)[0]) / (2 * h)
            assert np.allclose(P[:, k, L], P_fd, rtol=0, atol=1e-7 * np.abs(P).max())
            assert np.allclose(A[..., k, L], A_fd, rtol=0, atol=1e-7 * np.abs(A).max())


def test_cauchy_stress_is_the_closed_form():
    """sigma = mu / J dev(bbar) + kappa (J - 1) I with bbar = J^(-2/3) F F^T."""
    law = NeoHookean(kinematics("axisymmetric"), 1000.0, 0.3)
    F = np.eye(3) + 0.3 * np.random.default_rng(2).standard_normal((6, 3, 3))
    P, _, _ = law.evaluate(F)
    J = np.linalg.det(F)
    bbar = J[:, None, None] ** (-2.0 / 3.0) * np.einsum("pij,pkj->pik", F, F)
    dev = bbar - np.trace(bbar, axis1=1, axis2=2)[:, None, None] / 3.0 * np.eye(3)
    want = law.shear_modulus / J[:, None, None] * dev + (law.bulk_modulus * (J - 1.0))[:, None, None] * np.eye(3)
    assert np.allclose(law.cauchy(F, P), want, rtol=0, atol=1e-10 * np.abs(want).max())


@pytest.mark.parametrize("scheme", ["gauss", "smoothed"])
@pytest.mark.parametrize("model", MODELS)
def test_small_strain_limit_is_the_linear_stiffness(model, scheme):
    """At u = 0 the finite-strain tangent is the linear stiffness of (E, nu) and the
    internal force vanishes."""
    disc = _disc(model)
    integration = _integration(scheme)
    rows = (0, disc.ndof)
    lin = LinearElastic(disc.kin, 1000.0, 0.3)
    K = _dense(assembly.stiffness_rows(disc, integration.chunks(disc), lin.D, rows)[0], disc.ndof)
    chunks = assembly.cache_chunks(disc, integration, gradient=True)
    owned, f, _ = finite_strain.tangent_and_residual(disc, chunks, NeoHookean(disc.kin, 1000.0, 0.3),
                                                     np.zeros(disc.ndof), rows)
    assert np.allclose(_dense(owned, disc.ndof), K, rtol=0, atol=1e-11 * np.abs(K).max())
    assert np.abs(f).max() < 1e-12 * np.abs(K).max()


@pytest.mark.parametrize("model, scheme", [("plane_strain", "gauss"), ("plane_strain", "smoothed"),
                                           ("axisymmetric", "gauss"), ("axisymmetric", "smoothed")])
def test_small_strain_limit_of_the_mean_dilatation_is_the_projected_stiffness(model, scheme):
    """With the bulk modulus split between the points and cell-averaged J, the tangent
    at u = 0 is the linear projected formulation's condensed stiffness (core.volumetric),
    and g_V = b_V (for axisymmetric smoothing cells through the correction rows c_V of
    core.finite_strain; without them this test fails)."""
    disc = _disc(model)
    integration = _integration(scheme)
    rows = (0, disc.ndof)
    lin = LinearElastic(disc.kin, 1000.0, 0.4999)
    vol = volumetric.split(lin)
    centres = volumetric.background_cell_centres(RECT, (5, 3))
    if scheme == "gauss":
        groups = volumetric.background_cell_of(integration.quad.points, RECT, (5, 3))
    else:
        groups = volumetric.background_cell_of(integration.cells.centres, RECT, (5, 3))
    n = len(centres)
    K, _, (b_rows, W) = assembly.stiffness_rows(disc, integration.chunks(disc, volume_rows=True), None, rows,
                                                vol=vol, groups=groups, ngroups=n)
    K = _dense(K, disc.ndof)
    law = NeoHookean(disc.kin, 1000.0, 0.4999, kappa_points=vol.kappa - vol.kappa_cells)
    chunks = assembly.cache_chunks(disc, integration, gradient=True, volume_rows=True)
    owned, f, cells = finite_strain.tangent_and_residual(disc, chunks, law, np.zeros(disc.ndof), rows, groups, n,
                                                         condense=vol.kappa_cells)
    assert np.allclose(_dense(owned, disc.ndof), K, rtol=0, atol=1e-10 * np.abs(K).max())
    assert np.allclose(cells["weights"], W) and np.allclose(cells["theta"], 1.0)
    assert np.allclose(cells["rows"].toarray(), b_rows.toarray(), rtol=0, atol=1e-12 * abs(b_rows).max())


def _homogeneous(model):
    """A large homogeneous deformation u = (F0 - I) X (plane strain) or the
    axisymmetric u_r = a r, u_z = c z + d r (hoop stretch 1 + a)."""
    if model == "plane_strain":
        F0 = np.array([[1.3, 0.25], [-0.1, 0.8]])
        return NODES @ (F0 - np.eye(2)).T
    return np.column_stack([0.2 * NODES[:, 0], -0.3 * NODES[:, 1] + 0.15 * NODES[:, 0]])


@pytest.mark.parametrize("scheme", ["gauss", "smoothed"])
@pytest.mark.parametrize("model", MODELS)
def test_finite_strain_patch_test(model, scheme):
    """G u gives the exact deformation gradient of a homogeneous deformation at every
    unit; with smoothing cells the internal force equals the load of the boundary
    traction P N on the cells' edge points to round-off (div P = 0 integrated exactly)."""
    disc = _disc(model)
    kin = disc.kin
    u = _homogeneous(model)
    chunks = assembly.cache_chunks(disc, _integration(scheme), gradient=True)
    u1 = np.append(u.ravel(), 0.0)
    for ch in chunks:
        F = finite_strain.deformation(kin, ch, u1)
        if model == "plane_strain":
            want = np.array([[1.3, 0.25, 0.0], [-0.1, 0.8, 0.0], [0.0, 0.0, 1.0]])
            assert np.allclose(F, want, rtol=0, atol=1e-10)
        else:
            assert np.allclose(F[:, 0, 0], 1.2, atol=1e-10) and np.allclose(F[:, 2, 2], 1.2, atol=1e-10)
            assert np.allclose(F[:, 1, 0], 0.15, atol=1e-10) and np.allclose(F[:, 1, 1], 0.7, atol=1e-10)
    if scheme == "smoothed" and model == "plane_strain":
        # f_int = the boundary traction P N integrated on the cells' own edge points
        law = NeoHookean(kin, 1000.0, 0.3)
        _, f, _ = finite_strain.tangent_and_residual(disc, chunks, law, u.ravel(), (0, disc.ndof), tangent=False)
        P0 = law.evaluate(np.array([want]))[0][0, :2, :2]
        integration = _integration(scheme)
        f_ext = np.zeros(disc.ndof)
        for side in ("left", "right", "bottom", "top"):
            quad = integration.boundary(side)
            f_ext += assembly.load_vector(disc, quad, disc.find(quad.points), quad.normals @ P0.T)
        assert np.abs(f - f_ext).max() < 1e-12 * np.abs(f).max()


def test_tangent_is_the_derivative_of_the_residual():
    """K(u) du = f(u + du) - f(u) to second order, also with the mean dilatation."""
    disc = _disc("axisymmetric")
    integration = _integration("smoothed")
    groups = volumetric.background_cell_of(integration.cells.centres, RECT, (5, 3))
    law = NeoHookean(disc.kin, 1000.0, 0.49, kappa_points=500.0)
    chunks = assembly.cache_chunks(disc, integration, gradient=True, volume_rows=True)
    rng = np.random.default_rng(5)
    u = 0.05 * rng.standard_normal(disc.ndof)
    du = 1e-6 * rng.standard_normal(disc.ndof)
    args = dict(groups=groups, ngroups=15, condense=3000.0)
    owned, f0, _ = finite_strain.tangent_and_residual(disc, chunks, law, u, (0, disc.ndof), **args)
    _, f1, _ = finite_strain.tangent_and_residual(disc, chunks, law, u + du, (0, disc.ndof), tangent=False, **args)
    _, fm, _ = finite_strain.tangent_and_residual(disc, chunks, law, u - du, (0, disc.ndof), tangent=False, **args)
    K_full = owned.owned_csr()
    K = K_full[:, :disc.ndof]
    assert np.allclose(K @ du, 0.5 * (f1 - fm), rtol=0, atol=1e-7 * np.abs(K @ du).max())
    # the structural pattern holds the tangent at u = 0 (fewer entries) and at u
    pattern = finite_strain.structural_rows(disc, chunks, (0, disc.ndof), groups, 15)[0].owned_csr()
    pattern.data[:] = 1.0
    at_zero = finite_strain.tangent_and_residual(disc, chunks, law, np.zeros(disc.ndof), (0, disc.ndof), **args)[0]
    K0 = at_zero.owned_csr()
    assert K0.count_nonzero() < K_full.count_nonzero()  # measured 11,548 and 12,016: exact zeros at u = 0
    for m in (K0, K_full):  # every entry of m is in the pattern (what MatSetValuesCSR refills)
        outside = (abs(m) > 0).astype(float) - (abs(m) > 0).multiply(pattern > 0).astype(float)
        assert m.nnz > 0 and outside.count_nonzero() == 0
