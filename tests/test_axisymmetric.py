"""Axisymmetric RPIM: the Lame thick-walled cylinder under internal pressure."""

import numpy as np

from helpers import CASES, load_toml, refinement_study, run_in_process


def test_lame_cylinder_displacement_and_end_force(tmp_path):
    res = run_in_process(f"{CASES}/lame.toml", tmp_path)
    a, b, p, E, nu = 1.0, 2.0, 1.0, 1000.0, 0.3
    ur = lambda r: a * a * p / (E * (b * b - a * a)) * ((1 + nu) * (1 - 2 * nu) * r + (1 + nu) * b * b / r)
    probes = res["probe_displacement"]
    assert abs(probes[0, 0] - ur(1.0)) / ur(1.0) < 3e-4  # measured 1.5e-4
    assert abs(probes[1, 0] - ur(2.0)) / ur(2.0) < 3e-4  # measured 1.7e-4
    # plane strain: sigma_zz = nu (sigma_rr + sigma_tt) = 2 nu p a^2/(b^2 - a^2) on each end ring
    end_force = 2 * nu * p * a * a / (b * b - a * a) * np.pi * (b * b - a * a)
    assert abs(res["reactions"]["top"][1] - end_force) / end_force < 1e-3  # measured 7.0e-4
    assert abs(res["reactions"]["ends"][1] + end_force) / end_force < 1e-3


def test_lame_convergence_rate(tmp_path):
    grids = [(11, 6), (21, 11), (41, 21), (81, 41)]
    h, err, rate = refinement_study(tmp_path, load_toml("lame.toml"), grids, 1.0)
    print("lame: h", h, "error", err, "rate", rate)
    assert np.all(np.diff(err) < 0)
    # measured 1.86 (8.8e-4, 1.8e-4, 6.2e-5, 1.7e-5); Gauss integration: 0.86
    assert rate > 1.7
