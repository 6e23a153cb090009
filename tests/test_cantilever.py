"""Timoshenko cantilever (plane stress): tip deflection, equilibrium of the
reactions, and the convergence rate of the displacement error under refinement."""

import numpy as np

from helpers import CASES, load_toml, refinement_study, run_in_process

EXACT_TIP = -8.900e-3  # DESIGN.md: -P/(6EI) [(4 + 5 nu) D^2 L / 4 + 2 L^3]


def test_cantilever_tip_deflection_and_reactions(tmp_path):
    res = run_in_process(f"{CASES}/cantilever.toml", tmp_path)
    assert res["n_nodes"] == 697
    tip = res["probe_displacement"][0, 1]
    assert abs(tip - EXACT_TIP) / abs(EXACT_TIP) < 0.01  # measured 0.25%
    assert res["error_stress"] < 0.01  # measured 0.82% (nodal stresses)
    # The clamp carries the whole tip load P = 1000 (in +y) and no net axial force.
    rx, ry = res["reactions"]["clamped"]
    assert abs(ry - 1000.0) < 1e-6 * 1000.0
    assert abs(rx) < 1e-6 * 1000.0
    assert res["mallocs"] == 0


def test_cantilever_convergence_rate(tmp_path):
    grids = [(17, 5), (33, 9), (65, 17), (129, 33)]
    h, err, rate = refinement_study(tmp_path, load_toml("cantilever.toml"), grids, 48.0)
    print("cantilever: h", h, "error", err, "rate", rate)
    assert np.all(np.diff(err) < 0)
    # measured 2.13 (errors 3.1e-2, 6.2e-3, 1.6e-3, 3.5e-4); Gauss integration instead
    # stalls at 3-4e-3 (rate 0.16), see README "Integration"
    assert rate > 1.9
