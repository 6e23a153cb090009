"""Timoshenko cantilever: tip deflection, equilibrium of the reactions, the recovered
stresses (von Mises, and sigma_zz in plane strain), the convergence of the
displacement error under refinement, and every radial basis (with shape parameters
other than the defaults) through the whole pipeline."""

import numpy as np
import pytest

from helpers import CASES, load_toml, refinement_study, run_in_process, variant, write_case
from rpim_par.core.exact import TimoshenkoCantilever

EXACT_TIP = -8.900e-3  # -P/(6EI) [(4 + 5 nu) D^2 L / 4 + 2 L^3]


def von_mises_error(res, exact_stress, szz=None):
    """Relative nodal l2 error of the von Mises field, the exact one computed here from
    the exact in-plane stress [xx, yy, xy] (and sigma_zz, plane strain)."""
    sxx, syy, sxy = exact_stress.T
    szz = np.zeros_like(sxx) if szz is None else szz
    vm = np.sqrt(0.5 * ((sxx - syy) ** 2 + (syy - szz) ** 2 + (szz - sxx) ** 2) + 3.0 * sxy**2)
    return float(np.linalg.norm(res["fields"]["von_mises"] - vm) / np.linalg.norm(vm))


def test_cantilever_tip_deflection_and_reactions(tmp_path):
    res = run_in_process(f"{CASES}/cantilever.toml", tmp_path)
    assert res["n_nodes"] == 697
    tip = res["probe_displacement"][0, 1]
    print("cantilever tip", tip, "rel. error", abs(tip - EXACT_TIP) / abs(EXACT_TIP),
          "displacement", res["error_displacement"], "stress", res["error_stress"])
    assert abs(tip - EXACT_TIP) / abs(EXACT_TIP) < 0.004  # measured 0.255%
    assert res["error_stress"] < 0.012  # measured 0.815% (nodal stresses)
    assert res["error_displacement"] < 3.8e-3  # measured 2.56e-3
    exact = TimoshenkoCantilever(48.0, 12.0, 3e7, 0.3, 1000.0, origin=(0.0, 0.0))
    vm = von_mises_error(res, exact.stress(res["fields"]["coordinates"]))
    print("cantilever von Mises error", vm)
    assert vm < 0.009  # measured 0.577%
    # The clamp carries the whole tip load P = 1000 (in +y) and no net axial force.
    rx, ry = res["reactions"]["clamped"]
    assert abs(ry - 1000.0) < 1e-6 * 1000.0
    assert abs(rx) < 1e-6 * 1000.0
    assert res["mallocs"] == 0


# measured (tip error, sigma_zz error, von Mises error) of each formulation at nu = 0.3
PLANE_STRAIN = {"displacement": (0.00254, 0.0095, 0.0052), "projected": (0.00350, 0.136, 0.0093)}


@pytest.mark.parametrize("form", sorted(PLANE_STRAIN))
def test_plane_strain_cantilever_recovers_sigma_zz(tmp_path, form):
    """Plane strain, nu = 0.3: the recovered out-of-plane stress sigma_zz = nu (sigma_xx +
    sigma_yy) against the exact one, with the displacement formulation (Hooke's law at
    the nodes) and the projected one (deviatoric part + cell pressure)."""
    data = variant(load_toml("cantilever.toml"), **{"model": "plane_strain", "output.vtk": False,
                                                    "formulation": {"type": form}})
    res = run_in_process(write_case(tmp_path, data), tmp_path / "out")
    exact = TimoshenkoCantilever(48.0, 12.0, 3e7, 0.3, 1000.0, plane_strain=True, origin=(0.0, 0.0))
    pts = res["fields"]["coordinates"]
    s = exact.stress(pts)
    szz_exact = 0.3 * (s[:, 0] + s[:, 1])
    szz = res["fields"]["stress"][:, 2]
    err_zz = float(np.linalg.norm(szz - szz_exact) / np.linalg.norm(szz_exact))
    tip = res["probe_displacement"][0, 1]
    tip_err = abs(tip - exact.tip_deflection()) / abs(exact.tip_deflection())
    vm = von_mises_error(res, s, szz_exact)
    print("plane strain", form, ": tip error", tip_err, "sigma_zz error", err_zz, "von Mises", vm)
    bounds = PLANE_STRAIN[form]
    assert tip_err < 1.5 * bounds[0]
    assert err_zz < 1.5 * bounds[1]
    assert vm < 1.5 * bounds[2]


def test_cantilever_convergence_rate(tmp_path):
    grids = [(17, 5), (33, 9), (65, 17), (129, 33)]
    h, err, rate = refinement_study(tmp_path, load_toml("cantilever.toml"), grids, 48.0)
    print("cantilever: h", h, "error", err, "rate", rate)
    assert np.all(np.diff(err) < 0)
    # measured 2.13 (errors 3.1e-2, 6.2e-3, 1.6e-3, 3.5e-4); Gauss integration instead
    # stalls at 3-4e-3 (rate 0.16), see README "Integration"
    assert rate > 1.9
    # absolute levels at the two finest grids, not only the slope
    assert err[-2] < 2.4e-3  # measured 1.63e-3
    assert err[-1] < 5.2e-4  # measured 3.52e-4


# Every basis through the pipeline, with parameters away from the defaults (so that a
# configured parameter that is silently ignored changes the error): (rpim table,
# bound on the displacement error, bound on the stress error), measured values quoted.
BASES = {
    # measured (displacement, stress): 2.56e-3, 8.15e-3
    "mq_q1.03": ({"basis": "multiquadric", "alpha_c": 2.0, "q": 1.03}, 3.8e-3, 0.012),
    # 2.53e-3, 9.90e-3
    "mq_q0.5": ({"basis": "multiquadric", "alpha_c": 2.0, "q": 0.5}, 3.8e-3, 0.015),
    # 2.54e-3, 6.02e-3
    "mq_q1.5_ac1": ({"basis": "multiquadric", "alpha_c": 1.0, "q": 1.5}, 3.8e-3, 0.009),
    # 2.51e-3, 1.82e-2
    "gaussian": ({"basis": "gaussian", "alpha_c": 0.3}, 3.8e-3, 0.027),
    # 2.59e-3, 2.80e-2
    "gaussian_0.1": ({"basis": "gaussian", "alpha_c": 0.1}, 3.9e-3, 0.042),
    # 2.53e-3, 4.01e-3
    "tps": ({"basis": "thin_plate_spline", "eta": 4.001}, 3.8e-3, 0.006),
    # 2.40e-3, 1.13e-2
    "tps_3.001": ({"basis": "thin_plate_spline", "eta": 3.001}, 3.6e-3, 0.017),
    # 2.57e-3, 7.70e-3
    "mq_quadratic": ({"basis": "multiquadric", "alpha_c": 2.0, "q": 1.03, "polynomial": "quadratic",
                      "n_support": 12}, 3.9e-3, 0.012),
}


@pytest.fixture(scope="module")
def basis_runs(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("bases")
    out = {}
    for name, (rpim, _, _) in BASES.items():
        data = variant(load_toml("cantilever.toml"), **{"output.vtk": False})
        data["rpim"] = {**data["rpim"], **rpim}
        if "eta" in rpim or rpim["basis"] == "gaussian":
            data["rpim"].pop("q", None)
        if rpim["basis"] != "multiquadric" and "alpha_c" not in rpim:
            data["rpim"].pop("alpha_c", None)
        out[name] = run_in_process(write_case(tmp, data, f"{name}.toml"), tmp / name)
    return out


@pytest.mark.parametrize("name", sorted(BASES))
def test_every_basis_through_the_pipeline(basis_runs, name):
    res = basis_runs[name]
    _, bound_u, bound_s = BASES[name]
    print(name, "displacement", res["error_displacement"], "stress", res["error_stress"])
    assert res["error_displacement"] < bound_u
    assert res["error_stress"] < bound_s


def test_shape_parameters_reach_the_shape_functions(basis_runs):
    """Runs that differ only in q, alpha_c or eta must give different displacements (a
    parameter ignored somewhere between the case file and the basis would make them
    identical; the displacement errors alone are too close to tell, since the boundary
    imposition dominates them)."""
    for a, b in (("mq_q1.03", "mq_q0.5"), ("mq_q1.03", "mq_q1.5_ac1"), ("gaussian", "gaussian_0.1"),
                 ("tps", "tps_3.001")):
        ua, ub = (basis_runs[k]["fields"]["displacement"] for k in (a, b))
        diff = np.linalg.norm(ua - ub) / np.linalg.norm(ua)
        print(a, b, "relative displacement difference", diff)
        # measured 2.3e-5 (q), 2.3e-5 (q and alpha_c), 8.6e-5 (Gaussian alpha_c), 1.3e-4 (eta);
        # two runs of one case differ by round-off only (< 1e-12)
        assert diff > 2e-6, (a, b, diff)


# One configured parameter changed at a time: (dotted change, measured displacement
# difference to the default run, measured displacement error).  A parameter dropped
# between the case file and the kernels leaves the run identical (difference < 1e-12).
VARIANTS = {
    "alpha_s": ({"rpim.alpha_s": 3.5}, 8.4e-6, 2.56e-3),
    "subcells": ({"quadrature.subcells": 3}, 1.43e-3, 1.13e-3),
    "edge_order": ({"quadrature.edge_order": 3}, 2.6e-6, 2.56e-3),
}


@pytest.mark.parametrize("name", sorted(VARIANTS))
def test_every_configured_parameter_reaches_the_solution(tmp_path, basis_runs, name):
    changes, diff_measured, err_measured = VARIANTS[name]
    data = variant(load_toml("cantilever.toml"), **{"output.vtk": False, **changes})
    res = run_in_process(write_case(tmp_path, data), tmp_path / "out")
    ref = basis_runs["mq_q1.03"]["fields"]["displacement"]  # the case as shipped
    diff = np.linalg.norm(res["fields"]["displacement"] - ref) / np.linalg.norm(ref)
    print(name, "difference", diff, "error", res["error_displacement"])
    assert diff > 0.25 * diff_measured
    assert res["error_displacement"] < 1.5 * err_measured
