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
    # consistent Gauss 2 x 2, radius 2 (the study's defaults; the smoothed 2 x 2 cells of
    # before: tip 0.255%, stress 0.815%, displacement 2.56e-3, von Mises 0.577%)
    assert abs(tip - EXACT_TIP) / abs(EXACT_TIP) < 4e-5  # measured 2.58e-5
    assert res["error_stress"] < 0.012  # measured 0.799% (nodal stresses)
    assert res["error_displacement"] < 4.3e-5  # measured 2.85e-5
    exact = TimoshenkoCantilever(48.0, 12.0, 3e7, 0.3, 1000.0, origin=(0.0, 0.0))
    vm = von_mises_error(res, exact.stress(res["fields"]["coordinates"]))
    print("cantilever von Mises error", vm)
    assert vm < 0.0087  # measured 0.579%
    # The clamp carries the whole tip load P = 1000 (in +y) and no net axial force.
    rx, ry = res["reactions"]["clamped"]
    assert abs(ry - 1000.0) < 1e-6 * 1000.0
    assert abs(rx) < 1e-6 * 1000.0
    assert res["mallocs"] == 0


# measured (tip error, sigma_zz error, von Mises error) of each formulation at nu = 0.3
PLANE_STRAIN = {"displacement": (2.96e-5, 0.0110, 0.00497), "projected": (5.21e-4, 0.0961, 0.00545)}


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
    # measured 1.99 (errors 4.5e-3, 1.17e-3, 1.76e-4, 8.4e-5; the smoothed 2 x 2 cells of
    # before: 2.13, 3.1e-2 ... 3.5e-4); plain Gauss integration instead stalls at
    # 3-4e-3 (rate 0.14), see README "Integration"
    assert rate > 1.8
    # absolute levels at the two finest grids, not only the slope
    assert err[-2] < 2.6e-4  # measured 1.76e-4
    assert err[-1] < 1.3e-4  # measured 8.4e-5


# Every basis through the pipeline, with parameters away from the defaults (so that a
# configured parameter that is silently ignored changes the error): (rpim table,
# bound on the displacement error, bound on the stress error), measured values quoted.
BASES = {
    # measured (displacement, stress): 2.85e-5, 7.99e-3
    "mq_q1.03": ({"basis": "multiquadric", "alpha_c": 2.0, "q": 1.03}, 4.3e-5, 0.012),
    # 1.63e-5, 1.27e-2
    "mq_q0.5": ({"basis": "multiquadric", "alpha_c": 2.0, "q": 0.5}, 2.5e-5, 0.019),
    # 1.65e-5, 6.93e-3
    "mq_q1.5_ac1": ({"basis": "multiquadric", "alpha_c": 1.0, "q": 1.5}, 2.5e-5, 0.0104),
    # 1.34e-4, 2.00e-2
    "gaussian": ({"basis": "gaussian", "alpha_c": 0.3}, 2.0e-4, 0.030),
    # 6.32e-5, 1.26e-2
    "gaussian_0.1": ({"basis": "gaussian", "alpha_c": 0.1}, 9.5e-5, 0.019),
    # 1.61e-5, 2.17e-3
    "tps": ({"basis": "thin_plate_spline", "eta": 4.001}, 2.4e-5, 0.0033),
    # 1.42e-4, 1.31e-2
    "tps_3.001": ({"basis": "thin_plate_spline", "eta": 3.001}, 2.1e-4, 0.020),
    # 3.19e-5, 4.68e-3
    "mq_quadratic": ({"basis": "multiquadric", "alpha_c": 2.0, "q": 1.03, "polynomial": "quadratic",
                      "n_support": 12}, 4.8e-5, 0.0070),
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
        # measured 3.3e-5 (q), 1.5e-5 (q and alpha_c), 1.9e-4 (Gaussian alpha_c), 1.3e-4 (eta);
        # two runs of one case differ by round-off only (< 1e-12)
        assert diff > 2e-6, (a, b, diff)


# One configured parameter changed at a time: (dotted change, measured displacement
# difference to the default run, measured displacement error).  A parameter dropped
# between the case file and the kernels leaves the run identical (difference < 1e-12).
VARIANTS = {
    "alpha_s": ({"rpim.alpha_s": 3.5}, 2.89e-5, 5.5e-6),
    "subcells": ({"quadrature.subcells": 3}, 7.97e-5, 5.33e-5),
    "edge_order": ({"quadrature.edge_order": 3}, 5.54e-6, 2.54e-5),
    "order": ({"quadrature.order": 3}, 3.2e-5, 1.03e-5),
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
