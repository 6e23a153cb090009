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
