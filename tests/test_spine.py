"""The dimension- and law-generic building blocks: kinematics of every model, the
material-law interface, assembly with per-point tangents and the internal force."""

import numpy as np
import pytest
import scipy.sparse as sp
from scipy.spatial import cKDTree

from rpim_par.core import nodes as gen
from rpim_par.core.discretisation import Discretisation
from rpim_par.core.geometry import Box, Rectangle
from rpim_par.core.kinematics import MODELS, kinematics
from rpim_par.core.materials import LinearElastic
from rpim_par.core.quadrature import cell_quadrature
from rpim_par.core.rbf import make_basis
from rpim_par.core.rowsum import compressed_product
from rpim_par.core.strain_operators import gauss_strain_operator
from rpim_par.core.support import find_supports

RECT = Rectangle(1.0, 3.0, 0.0, 1.0)  # r >= 1: valid for axisymmetry too
NODES = gen.jittered(RECT, (11, 6), 0.3, seed=2)
BOX = Box((1.0, 0.0, 0.0), (3.0, 1.0, 1.0))  # the solid model's domain
NODES_3D = gen.jittered(BOX, (6, 4, 4), 0.3, seed=2)


def _disc(model):
    nodes = NODES_3D if kinematics(model).dim == 3 else NODES
    tree = cKDTree(nodes)
    return Discretisation(nodes, np.arange(len(nodes)), kinematics(model), make_basis("multiquadric"), "linear",
                          lambda p: find_supports(tree, p, "nearest", 12 if len(nodes) == len(NODES) else 20))


@pytest.mark.parametrize("model", sorted(MODELS))
def test_strain_operator_and_nodal_strain_of_a_linear_field(model):
    """u = G x: B u gives the Voigt strain of G (and u_r / r in axisymmetry) at Gauss
    points, and kin.strain the same from nodal values."""
    disc = _disc(model)
    kin = disc.kin
    G = np.array([[0.1, -0.03, 0.04], [0.02, 0.05, -0.01], [0.03, -0.02, 0.06]])[:kin.dim, :kin.dim]
    u = disc.nodes @ G.T
    quad = cell_quadrature(BOX, (3, 2, 2), 2) if kin.dim == 3 else cell_quadrature(RECT, (4, 2), 2)
    sup = disc.find(quad.points)
    sf = disc.shape_functions(quad.points, sup)
    b = gauss_strain_operator(kin, sf.grad, disc.local_dofs(sup.index), disc.ndof, sf.phi, quad.points[:, 0])
    eps = (b[:, :disc.ndof] @ u.ravel()).reshape(-1, kin.n_strain)
    want = {"xx": G[0, 0], "yy": G[1, 1], "xy": G[0, 1] + G[1, 0], "rr": G[0, 0], "rz": G[0, 1] + G[1, 0]}
    if kin.dim == 3:
        want.update(zz=G[2, 2], yz=G[1, 2] + G[2, 1], xz=G[0, 2] + G[2, 0])
    else:
        want["zz"] = G[1, 1]  # axisymmetric (r, z)
    hoop = (quad.points @ G.T)[:, 0] / quad.points[:, 0]  # u_r / r
    for i, name in enumerate(kin.strains):
        assert np.allclose(eps[:, i], hoop if name == "tt" else want[name], atol=1e-10), name
    eps_nodes = kin.strain(sf.grad, sup.index, u, sf.phi, quad.points[:, 0])
    assert np.allclose(eps_nodes, eps, atol=1e-10)
    assert np.isclose(kin.identity.sum(), 3.0 if kin.axisymmetric or kin.dim == 3 else 2.0)


def test_kinematics_tensor_is_symmetric_and_places_the_shear():
    kin = kinematics("axisymmetric")
    t = kin.tensor(np.array([[1.0, 2.0, 3.0, 4.0]]))
    assert np.array_equal(t[0], [[1.0, 4.0], [4.0, 2.0]])


def test_per_point_tangents_give_the_constant_tangent_product():
    """The assembly of a law with one tangent per point (the nonlinear path) equals the
    one with a single D when all the per-point tangents are D."""
    disc = _disc("plane_strain")
    law = LinearElastic(disc.kin, 1000.0, 0.3)
    quad = cell_quadrature(RECT, (4, 2), 2)
    sup = disc.find(quad.points)
    sf = disc.shape_functions(quad.points, sup)
    b = gauss_strain_operator(disc.kin, sf.grad, disc.local_dofs(sup.index), disc.ndof)
    _, D, _ = law.evaluate(np.zeros((len(quad), 3)))
    one = compressed_product(b, quad.weights, D, disc.ndof)
    many = compressed_product(b, quad.weights, np.broadcast_to(D, (len(quad), 3, 3)).copy(), disc.ndof)
    K1 = sp.coo_matrix((one[2], (one[0], one[1])), shape=(disc.ndof, disc.ndof)).toarray()
    K2 = sp.coo_matrix((many[2], (many[0], many[1])), shape=(disc.ndof, disc.ndof)).toarray()
    assert np.allclose(K1, K2, rtol=0, atol=1e-12 * np.abs(K1).max())


def test_internal_force_of_the_linear_law_is_K_u():
    """The residual path: f_int = B^T (W sigma(B u)) equals K u for the linear law."""
    from rpim_par.core.assembly import internal_force

    disc = _disc("axisymmetric")
    law = LinearElastic(disc.kin, 1000.0, 0.3)
    quad = cell_quadrature(RECT, (4, 2), 2)
    sup = disc.find(quad.points)
    sf = disc.shape_functions(quad.points, sup)
    x = quad.points
    b = gauss_strain_operator(disc.kin, sf.grad, disc.local_dofs(sup.index), disc.ndof, sf.phi, x[:, 0])
    w = quad.weights * disc.kin.ring_weight(x)
    rows, cols, vals = compressed_product(b, w, law.D, disc.ndof)
    K = sp.coo_matrix((vals, (rows, cols)), shape=(disc.ndof, disc.ndof)).tocsr()
    u = np.random.default_rng(1).standard_normal(disc.ndof)
    stress, _, _ = law.evaluate((b[:, :disc.ndof] @ u).reshape(-1, disc.kin.n_strain))
    f = internal_force(b, w, stress, disc.ndof)
    assert np.allclose(f, K @ u, rtol=0, atol=1e-10 * np.abs(K @ u).max())


def _integrations(disc):
    """A Gauss and a smoothed integration of RECT, all units (one rank)."""
    from rpim_par.core.integration import GaussIntegration, SmoothedIntegration
    from rpim_par.core.smoothing import build_cells

    gauss = GaussIntegration(cell_quadrature(RECT, (5, 3), 3), RECT, (5, 3), 2)
    smoothed = SmoothedIntegration(build_cells(RECT, (5, 3), 2), RECT, 2)
    return {"gauss": gauss, "smoothed": smoothed}


def _csr(owned, ndof):
    return owned.owned_csr().toarray()[:, :ndof]


@pytest.mark.parametrize("scheme", ["gauss", "smoothed"])
def test_tangent_and_residual_of_the_linear_law(scheme):
    """From cached chunks, the consistent tangent of the linear law is the linear
    stiffness (streamed chunks, one D) and the residual is K u; a second call from the
    same cache gives the same matrix (the cache is not consumed)."""
    from rpim_par.core import assembly

    disc = _disc("axisymmetric")
    law = LinearElastic(disc.kin, 1000.0, 0.3)
    integration = _integrations(disc)[scheme]
    rows = (0, disc.ndof)
    K = _csr(assembly.stiffness_rows(disc, integration.chunks(disc), law.D, rows)[0], disc.ndof)
    cached = assembly.cache_chunks(disc, integration)
    assert assembly.chunk_bytes(cached) > 0
    u = np.random.default_rng(3).standard_normal(disc.ndof)
    owned, f, states = assembly.tangent_and_residual(disc, cached, law, u, rows)
    assert np.allclose(_csr(owned, disc.ndof), K, rtol=0, atol=1e-12 * np.abs(K).max())
    assert np.allclose(f, K @ u, rtol=0, atol=1e-11 * np.abs(K @ u).max())
    assert len(states) == len(cached)
    again, _, _ = assembly.tangent_and_residual(disc, cached, law, 2 * u, rows)
    assert np.allclose(_csr(again, disc.ndof), K, rtol=0, atol=1e-12 * np.abs(K).max())


def test_newton_step_on_a_refilled_matrix_solves_the_linear_problem():
    """A nonlinear loop's linear algebra: assemble the tangent at u = 0, solve for the
    Newton update with the Dirichlet values, refill the same PETSc matrix with the
    tangent at the new u (no new nonzeros, no mallocs), and find a zero residual:
    for the linear law one Newton step is the linear solution."""
    from rpim_par.core import assembly
    from rpim_par.parallel import linalg
    from rpim_par.parallel.petsc import init
    from rpim_par.parallel.systems import DisplacementSystem

    init()
    disc = _disc("plane_strain")
    law = LinearElastic(disc.kin, 1000.0, 0.3)
    cached = assembly.cache_chunks(disc, _integrations(disc)["smoothed"])
    rows = (0, disc.ndof)
    left = np.flatnonzero(NODES[:, 0] < RECT.x0 + 1e-9)
    right = np.flatnonzero(NODES[:, 0] > RECT.x1 - 1e-9)
    fixed = np.concatenate([disc.kin.dofs(left).ravel(), 2 * right])  # clamp left, pull right in x
    values = np.concatenate([np.zeros(2 * len(left)), np.full(len(right), 0.01)])
    sort = np.argsort(fixed)
    fixed, values = fixed[sort], values[sort]
    system = DisplacementSystem(2, np.array([0, disc.ndof]), 0)
    owned, f, _ = assembly.tangent_and_residual(disc, cached, law, np.zeros(disc.ndof), rows)
    info = system.assemble(owned)
    A = system.A
    system.constrain(-f, fixed, values)
    system.make_solver(lambda like: linalg.rigid_body_modes(like, NODES)).setTolerances(rtol=1e-12, atol=0.0)
    system.solve()
    u = system.displacement().ravel()
    owned, f, _ = assembly.tangent_and_residual(disc, cached, law, u, rows)
    info2 = system.assemble(owned)
    assert system.A is A and info2["nonzeros"] == info["nonzeros"] and info2["mallocs"] == 0
    free = np.setdiff1d(np.arange(disc.ndof), fixed)
    assert np.abs(f[free]).max() < 1e-10 * np.abs(f[fixed]).max()  # measured 4.5e-13 (rtol 1e-12)
    assert np.allclose(u[fixed], values, atol=1e-12)
    system.destroy()
