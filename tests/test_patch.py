"""Linear patch tests on an irregular node set (a linear displacement field, no body force).

Measured relative nodal errors (displacement / stress), 13 x 7 jittered nodes, 8 x 4 cells:

  boundary condition          gauss order 2 / 4 / 8        smoothed (2x2 sub-cells)
  tractions, 3 DOFs fixed     7.8e-3 / 5.9e-3 / 4.7e-3     2.6e-13 / 1.7e-12 (edge order 1)
  displacements on all nodes  (order 4) 1.0e-3 / 0.10      1.4e-3 / 0.15

Two things keep RPIM from passing the patch test, and the table separates them:
1. Gauss integration: every Gauss point builds its shape functions on its own support,
   so the approximation jumps between points and sum_q w_q grad phi_I != 0 for interior
   nodes; more Gauss points do not help.  Strain smoothing (shape-function values on
   cell edges shared by neighbouring cells) satisfies that constraint exactly.
2. Displacements imposed at the boundary nodes only: between two boundary nodes an
   RPIM interior shape function is not zero, so the prescribed field is not met on the
   boundary segments.  This error falls with the nodal spacing (test below).
"""

import numpy as np
import pytest

from helpers import refinement_study, run_in_process, variant, write_case

PATCH = {
    "name": "patch",
    "model": "plane_stress",
    "geometry": {"type": "rectangle", "x": [0.0, 2.0], "y": [0.0, 1.0]},
    "nodes": {"generator": "jittered", "n": [13, 7], "jitter": 0.35, "seed": 5},
    "material": {"E": 1000.0, "nu": 0.3},
    "rpim": {"basis": "multiquadric", "alpha_c": 2.0, "q": 1.03, "polynomial": "linear"},
    "quadrature": {"cells": [8, 4], "scheme": "smoothed", "subcells": 2, "edge_order": 1},
    "sets": {"boundary": {"side": "boundary"}},
    "exact": {"type": "linear", "ux": [0.1, 0.02, -0.01], "uy": [-0.05, 0.03, 0.015]},
    "displacement": [{"set": "boundary", "exact": True}],
    "solver": {"ksp_type": "cg", "pc_type": "gamg", "rtol": 1e-13},
    "output": {"vtk": False},
}
TRACTIONS = {
    "sets": {"a": {"x": 0.0, "y": 0.0}, "b": {"x": 2.0, "y": 0.0}},
    "displacement": [{"set": "a", "exact": True}, {"set": "b", "uy": -0.05 + 0.03 * 2.0}],
    "traction": [{"side": s, "exact": True} for s in ("left", "right", "bottom", "top")],
}
GAUSS = {"quadrature": {"cells": [8, 4], "order": 4}}


def _run(tmp_path, data):
    return run_in_process(write_case(tmp_path, data), tmp_path / "out")


@pytest.mark.parametrize("edge_order", [1, 2])
def test_smoothed_rpim_passes_the_patch_test_exactly(tmp_path, edge_order):
    data = variant(PATCH, **TRACTIONS, **{"quadrature.edge_order": edge_order})
    res = _run(tmp_path, data)
    # round-off level: measured 2.6e-13 / 1.0e-13 (edge order 1 / 2) in displacement,
    # 1.7e-12 / 1.2e-12 in stress, reactions 2.0e-12 / 3.5e-12
    assert res["error_displacement"] < 1e-12
    assert res["error_stress"] < 1e-11
    for reaction in res["reactions"].values():  # self-equilibrated tractions
        assert np.all(np.abs(reaction) < 2e-11)


@pytest.mark.parametrize("order,subcells", [(1, 2), (2, 1), (3, 2)])
def test_consistent_gauss_passes_the_patch_test_exactly(tmp_path, order, subcells):
    """Gauss points with the cell-wise gradient correction (scheme "consistent_gauss"):
    the points integrate every shape-function gradient as the cell's edges do, so the
    patch test passes at any Gauss order, as with smoothing cells."""
    data = variant(PATCH, **TRACTIONS, **{"quadrature": {"cells": [8, 4], "scheme": "consistent_gauss",
                                                         "order": order, "subcells": subcells}})
    res = _run(tmp_path, data)
    print("consistent gauss order", order, "patch error", res["error_displacement"], res["error_stress"])
    assert res["n_quadrature_points"] == 32 * subcells**2 * order**2
    # round-off level (plain Gauss misses by 5e-3, below): measured 1.2e-13 / 2.8e-13 / 2.2e-12
    # in displacement, 1.2e-12 / 2.4e-12 / 5.4e-12 in stress (orders 1 / 2 / 3)
    assert res["error_displacement"] < 1e-11
    assert res["error_stress"] < 3e-11
    for reaction in res["reactions"].values():  # self-equilibrated tractions of ~100 N
        assert np.all(np.abs(reaction) < 1e-10)  # measured up to 3.4e-11 (order 3)


def test_consistent_gauss_meets_the_integration_constraint_that_plain_gauss_misses():
    """The integration constraint of the linear patch test, per node I:
    sum_q w_q dphi_I/dx(x_q) = int_boundary phi_I n_x (the smoothing cells' edge sum).
    Plain Gauss points miss it by a fixed fraction of its natural size h (the
    spacing), at every Gauss order and spacing: each point builds its shape functions
    on its own support, so the approximation jumps between points.  That is why
    Gauss-integrated RPIM stalls under refinement (README "Integration").  The
    corrected Gauss points meet it to round-off, and keep the exact gradient of a
    linear field."""
    from scipy.spatial import cKDTree

    from rpim_par.core import smoothing
    from rpim_par.core.discretisation import Discretisation
    from rpim_par.core.geometry import Rectangle
    from rpim_par.core.integration import ConsistentGaussIntegration
    from rpim_par.core.kinematics import kinematics
    from rpim_par.core.nodes import jittered
    from rpim_par.core.rbf import make_basis
    from rpim_par.core.strain_operators import gauss_strain_operator
    from rpim_par.core.support import find_supports

    rect = Rectangle(0.0, 2.0, 0.0, 1.0)
    misses = {}
    for n in ((13, 7), (49, 25)):
        nodes = jittered(rect, n, 0.35, 5)
        tree = cKDTree(nodes)
        h = 2.0 / (n[0] - 1)
        disc = Discretisation(nodes, np.arange(len(nodes)), kinematics("plane_stress"), make_basis("multiquadric"),
                              "linear", lambda p: find_supports(tree, p, "radius", 9, 2.5), tree)
        cells = smoothing.build_cells(rect, (n[0] - 1, n[1] - 1), 1)
        x_of = lambda b, w: np.asarray(b[0::3].T @ w).ravel()[:-1:2]  # sum_q w_q dphi_I/dx per node
        want = x_of(*_only_chunk(ConsistentGaussIntegration(cells, rect, 1, 2), disc))
        corrected = _only_chunk(ConsistentGaussIntegration(cells, rect, 3, 2), disc)
        assert np.abs(x_of(*corrected) - want).max() < 1e-12 * h
        for order in (2, 8):
            x, w = smoothing.cell_gauss_points(cells, np.arange(cells.ncells), order)
            sup = disc.find(x)
            plain = gauss_strain_operator(disc.kin, disc.shape_functions(x, sup).grad, disc.local_dofs(sup.index),
                                          disc.ndof)
            misses[n, order] = np.sqrt(np.mean((x_of(plain, w) - want) ** 2)) / h
        u = np.zeros(disc.ndof + 1)
        u[0:-1:2] = 0.3 * nodes[:, 0] - 0.2 * nodes[:, 1]
        u[1:-1:2] = 0.1 * nodes[:, 0] + 0.4 * nodes[:, 1]
        assert np.abs((corrected[0] @ u).reshape(-1, 3) - [0.3, 0.4, -0.1]).max() < 1e-12
    print("plain Gauss: rms miss of the integration constraint / h", misses)
    # measured 0.22 / 0.21 (13 x 7 nodes, orders 2 / 8) and 0.18 / 0.16 (49 x 25): it
    # neither falls with the spacing nor with the order
    assert min(misses.values()) > 0.1
    assert misses[(49, 25), 8] > 0.5 * misses[(13, 7), 2]


def _only_chunk(integration, disc):
    """(b, weights) of an integration held in one chunk."""
    (chunk,) = list(integration.chunks(disc, budget=1 << 40))
    return chunk.b, chunk.weights


# measured displacement errors of the Gauss-integrated patch test, by Gauss order
# (measured 7.78e-3, 5.90e-3, 4.68e-3): more points do not make it pass.  The windows are
# +-20% around the measured values, so that each order is seen to be the one used (an
# ignored order gives the order-4 value).
GAUSS_MISS = {2: (6.2e-3, 9.4e-3), 4: (4.7e-3, 7.1e-3), 8: (3.8e-3, 5.6e-3)}


@pytest.mark.parametrize("order", sorted(GAUSS_MISS))
def test_gauss_integrated_rpim_misses_the_patch_test_whatever_the_order(tmp_path, order):
    res = _run(tmp_path, variant(PATCH, **TRACTIONS, **{"quadrature": {"cells": [8, 4], "order": order}}))
    print("gauss order", order, "patch error", res["error_displacement"])
    lo, hi = GAUSS_MISS[order]
    assert lo < res["error_displacement"] < hi


@pytest.mark.parametrize("scheme,bound", [("smoothed", 1.6e-3), ("gauss", 1.2e-3)])
def test_patch_with_displacements_on_all_boundary_nodes(tmp_path, scheme, bound):
    data = PATCH if scheme == "smoothed" else variant(PATCH, **GAUSS)
    assert _run(tmp_path, data)["error_displacement"] < bound  # measured 1.4e-3, 1.0e-3


def test_boundary_imposition_error_falls_with_the_nodal_spacing(tmp_path):
    h, err, rate = refinement_study(tmp_path, PATCH, [(13, 7), (25, 13), (49, 25)], 2.0)
    print("patch, displacements on the boundary nodes: h", h, "error", err, "rate", rate)
    assert rate > 1.3  # measured 1.49 (errors 8.4e-4, 2.9e-4, 1.06e-4)
    assert err[-1] < 1.6e-4


def test_patch_test_holds_across_adaptive_smoothing_levels(tmp_path):
    """Nodes graded 4:1 toward a corner and smoothing cells refined to half the local
    spacing: cells of different sizes meet, and still share their edge points."""
    data = variant(PATCH, **TRACTIONS, **{
        "nodes": {"generator": "graded", "n": [17, 9], "ratio": [4.0, 4.0], "toward": ["right", "top"],
                  "jitter": 0.3, "seed": 5},
        "quadrature": {"cells": [2, 1], "scheme": "smoothed", "refine_to": 0.5, "edge_order": 1},
        "solver": {"ksp_type": "preonly", "pc_type": "lu"},  # in-process, one rank
    })
    res = _run(tmp_path, data)
    assert res["n_quadrature_points"] > 100
    assert res["error_displacement"] < 2e-11  # measured 4.4e-12
    assert res["error_stress"] < 4e-11  # measured 7.6e-12


def test_cells_of_several_sizes_meet_in_the_adaptive_patch():
    from rpim_par.core.geometry import Rectangle
    from rpim_par.core.smoothing import build_cells

    spacing = lambda c: 0.5 * np.interp(c[:, 0], [0, 2], [0.2, 0.05])
    cells = build_cells(Rectangle(0, 2, 0, 1), (2, 1), 1, spacing)
    assert len(np.unique(np.round(cells.areas, 12))) >= 3
    uses = np.bincount(cells.inc_seg)
    assert set(np.unique(uses)) == {1, 2}  # every segment is shared by two cells or on the boundary
    length = np.linalg.norm(cells.seg_end - cells.seg_start, axis=1)
    assert np.isclose(length[uses == 1].sum(), 6.0)
