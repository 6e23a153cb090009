"""Axisymmetric RPIM: the Lame thick-walled cylinder under internal pressure, with
strain smoothing (the case) and with the paper's Gauss integration, displacements
and recovered nodal stresses (the hoop component included) against the exact field."""

import numpy as np

from helpers import CASES, load_toml, refinement_study, run_in_process, variant, write_case
from rpim_par.core.exact import LameCylinder

LAME = LameCylinder(a=1.0, b=2.0, p=1.0, E=1000.0, nu=0.3)


def stress_errors(res, exact=LAME):
    """Relative nodal l2 error of each recovered stress component {rr, zz, tt}, and of
    the von Mises stress (computed here from the exact components, independently of
    core.materials)."""
    pts = res["fields"]["coordinates"]
    got, want = res["fields"]["stress"], exact.stress(pts)
    errs = {c: float(np.linalg.norm(got[:, i] - want[:, i]) / np.linalg.norm(want[:, i]))
            for i, c in enumerate(("rr", "zz", "tt"))}
    srr, szz, stt, srz = want.T
    vm = np.sqrt(0.5 * ((srr - szz) ** 2 + (szz - stt) ** 2 + (stt - srr) ** 2) + 3.0 * srz**2)
    errs["von_mises"] = float(np.linalg.norm(res["fields"]["von_mises"] - vm) / np.linalg.norm(vm))
    return errs


def test_lame_cylinder_displacement_stress_and_end_force(tmp_path):
    res = run_in_process(f"{CASES}/lame.toml", tmp_path)
    probes = res["probe_displacement"]
    ur = LAME.displacement(np.array([[1.0, 0.25], [2.0, 0.25]]))[:, 0]
    assert abs(probes[0, 0] - ur[0]) / ur[0] < 3e-4  # measured 1.5e-4
    assert abs(probes[1, 0] - ur[1]) / ur[1] < 3e-4  # measured 1.7e-4
    # plane strain: sigma_zz = nu (sigma_rr + sigma_tt) = 2 nu p a^2/(b^2 - a^2) on each end ring
    end_force = 2 * LAME.nu * LAME.p / 3.0 * np.pi * 3.0
    assert abs(res["reactions"]["top"][1] - end_force) / end_force < 1e-3  # measured 7.0e-4
    assert abs(res["reactions"]["ends"][1] + end_force) / end_force < 1e-3
    # recovered nodal stresses, component by component (the hoop stress is the largest)
    errs = stress_errors(res)
    print("lame smoothed stress errors", errs)
    assert errs["rr"] < 0.02  # measured 1.33%
    assert errs["zz"] < 0.07  # measured 4.55% (the smallest component, nu (rr + tt))
    assert errs["tt"] < 0.006  # measured 0.38%
    assert errs["von_mises"] < 0.004  # measured 0.23%


def test_lame_cylinder_with_gauss_integration(tmp_path):
    """The paper's scheme on the same cylinder: 4 x 4 Gauss points per background cell,
    weights 2 pi r, the hoop strain u_r / r at every Gauss point.  Less accurate than
    smoothing (README "Integration") but close: a missing hoop term or 2 pi r weight
    changes the displacement by far more than these bounds."""
    data = variant(load_toml("lame.toml"), **{"quadrature": {"cells": [20, 10], "scheme": "gauss", "order": 4},
                                              "output.vtk": False})
    res = run_in_process(write_case(tmp_path, data), tmp_path / "out")
    errs = stress_errors(res)
    print("lame gauss: displacement", res["error_displacement"], "stress", errs)
    assert res["error_displacement"] < 8e-4  # measured 5.24e-4 (smoothed: 1.8e-4)
    assert errs["tt"] < 0.03  # measured 1.98%
    assert errs["rr"] < 0.15  # measured 9.99%
    assert errs["von_mises"] < 0.025  # measured 1.63%


def test_lame_convergence_rate(tmp_path):
    grids = [(11, 6), (21, 11), (41, 21), (81, 41)]
    h, err, rate = refinement_study(tmp_path, load_toml("lame.toml"), grids, 1.0)
    print("lame: h", h, "error", err, "rate", rate)
    assert np.all(np.diff(err) < 0)
    # measured 1.86 (8.8e-4, 1.8e-4, 6.2e-5, 1.7e-5); Gauss integration: 0.86
    assert rate > 1.7
    # absolute levels, not only the slope: a wrong operator can converge at the right
    # rate to the wrong answer (errors of 1e12 "converged at rate 2.27")
    assert err[-2] < 9e-5  # measured 6.16e-5
    assert err[-1] < 2.5e-5  # measured 1.70e-5
