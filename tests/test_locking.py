"""Volumetric locking at nu -> 0.5: the displacement-only formulation against the
projected one (core/volumetric.py), on the Lame cylinder and a plane-strain cantilever.

Measured relative nodal displacement errors (Lame, smoothed integration, LU solves):

  nodes    formulation     nu = 0.3   0.49      0.4999    0.49999
  21x11    displacement    1.83e-4    2.42e-4   2.31e-4   2.04e-3
  21x11    projected       1.70e-4    2.59e-4   2.62e-4   2.62e-4
  41x21    displacement    6.16e-5    6.51e-5   4.83e-5   5.35e-4
  41x21    projected       6.38e-5    9.77e-5   1.00e-4   1.00e-4
  (81x41   projected       1.77e-5    2.90e-5   2.98e-5   2.98e-5)

The projected error is flat from nu = 0.49 on and within 1.54-1.69x of its nu = 0.3
value (with point_bulk = 0, i.e. the volumetric energy on cell averages only, it was
2.0-2.2x).  The nodal stress error of the displacement formulation explodes (3.2 at
nu = 0.4999, 31 at 0.49999: pressure noise); the projected one stays at 1.4-2.4%.
Volumetric cells: 10 x 5 and 20 x 10 (about 4 nodes each).
"""

import numpy as np
import pytest

from helpers import load_toml, run_in_process, variant, write_case

NUS = (0.3, 0.49, 0.4999, 0.49999)
MIXED_NUS = (0.3, 0.4999, 0.49999)
LU = {"ksp_type": "preonly", "pc_type": "lu"}
# error(nu = 0.49999) / error(nu = 0.3) of the projected formulation, measured 1.544 (21x11)
# and 1.569 (41x21); with half the point bulk modulus (point_bulk = 2) 1.642 and 1.856
RATIO_BOUND = {(21, 11): 1.60, (41, 21): 1.70}
# the error at nu = 0.49999: measured 2.62e-4 and 1.00e-4 (point_bulk = 2: 2.78e-4, 1.18e-4)
ERROR_BOUND = {(21, 11): 2.9e-4, (41, 21): 1.1e-4}
# nodal stress error, flat in nu: measured 1.96-2.39% and 1.38-1.41%
STRESS_BOUND = {(21, 11): 0.03, (41, 21): 0.018}


def _lame(tmp_path, form, n, nu):
    data = variant(load_toml("lame.toml"), **{
        "material.nu": nu, "nodes.n": n, "quadrature.cells": [n[0] - 1, n[1] - 1],
        "formulation": {"type": form, "cells": [(n[0] - 1) // 2, (n[1] - 1) // 2]}, "solver": LU,
        "output.vtk": False,
    })
    if form == "displacement":
        data["formulation"] = {"type": form}
    name = f"{form}_{n[0]}_{nu}"
    return run_in_process(write_case(tmp_path, data, name + ".toml"), tmp_path / name)


def _by_centre(centres, values):
    """values sorted by their cell centres (y, then x), to compare runs on different ranks."""
    return values[np.lexsort((centres[:, 0], centres[:, 1]))]


def _hoop_error(res, nu):
    """Relative nodal l2 error of the recovered hoop stress sigma_tt."""
    from rpim_par.core.exact import LameCylinder

    pts = res["fields"]["coordinates"]
    exact = LameCylinder(a=1.0, b=2.0, p=1.0, E=1000.0, nu=nu).stress(pts)[:, 2]
    return float(np.linalg.norm(res["fields"]["stress"][:, 2] - exact) / np.linalg.norm(exact))


@pytest.fixture(scope="module")
def lame(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("lame")
    return {(form, tuple(n), nu): _lame(tmp, form, n, nu)
            for form in ("displacement", "projected") for n in ([21, 11], [41, 21]) for nu in NUS
            if form == "projected" or nu != 0.49}  # (the displacement formulation: 0.3 and up)


@pytest.mark.parametrize("n", [(21, 11), (41, 21)])
def test_projected_error_stays_flat_as_nu_approaches_one_half(lame, n):
    err = np.array([lame["projected", n, nu]["error_displacement"] for nu in NUS])
    print("projected", n, err)
    assert np.all(err[2:] / err[1] < 1.05)  # no growth beyond nu = 0.49 (measured 1.01-1.02)
    assert np.all(err / err[0] < RATIO_BOUND[n])
    assert err[3] < ERROR_BOUND[n]
    stress = np.array([lame["projected", n, nu]["error_stress"] for nu in NUS])
    print("projected stress errors", n, stress)
    assert np.all(stress < STRESS_BOUND[n])
    # the hoop stress (not in error_stress, which compares rr, zz, rz)
    hoop = np.array([_hoop_error(lame["projected", n, nu], nu) for nu in NUS])
    print("projected hoop stress errors", n, hoop)
    assert np.all(hoop < 0.003)  # measured 0.18-0.20%


@pytest.mark.parametrize("n", [(21, 11), (41, 21)])
def test_displacement_only_formulation_locks(lame, n):
    err = np.array([lame["displacement", n, nu]["error_displacement"] for nu in NUS if nu != 0.49])
    assert err[-1] / err[0] > 5  # measured 11 and 8.7
    assert lame["displacement", n, 0.4999]["error_stress"] > 1.0  # measured 3.2 and 1.8


def test_projected_pressure_has_no_checkerboard(lame):
    """Exact mean stress of the Lame cylinder in plane strain: constant,
    -(1 + nu) 2 p a^2 / (3 (b^2 - a^2)).  A checkerboard would show as cell-to-cell
    alternation of order one; measured: max deviation 2.26% of the exact value, and the
    RMS of the cell-to-neighbour differences 0.30% of it."""
    nu = 0.4999
    res = lame["projected", (41, 21), nu]
    exact = -(1 + nu) * 2 * 1.0 / 3.0 / 3.0
    p = res["cell_pressure"]
    print("cell pressure: max deviation", np.max(np.abs(p - exact)) / abs(exact))
    assert np.max(np.abs(p - exact)) / abs(exact) < 0.028  # measured 2.26%
    # neighbour differences on the volumetric grid (20 x 10 cells, x fastest)
    centres = res["cell_centres"]
    order = np.lexsort((centres[:, 0], centres[:, 1]))
    grid = p[order].reshape(10, 20)
    jumps = np.concatenate([np.abs(np.diff(grid, axis=0)).ravel(), np.abs(np.diff(grid, axis=1)).ravel()])
    print("neighbour jumps RMS", np.sqrt(np.mean(jumps**2)) / abs(exact))
    assert np.sqrt(np.mean(jumps**2)) / abs(exact) < 0.005  # measured 0.30%


def test_plane_strain_cantilever_at_nu_04999(tmp_path):
    data = variant(load_toml("cantilever.toml"), **{
        "model": "plane_strain", "material.nu": 0.4999, "formulation": {"type": "projected"},
        "solver": LU, "output.vtk": False,
    })
    res = run_in_process(write_case(tmp_path, data), tmp_path / "out")
    from rpim_par.core.exact import TimoshenkoCantilever

    exact = TimoshenkoCantilever(48.0, 12.0, 3e7, 0.4999, 1000.0, plane_strain=True, origin=(0.0, 0.0))
    tip = res["probe_displacement"][0, 1]
    tip_err = abs(tip - exact.tip_deflection()) / abs(exact.tip_deflection())
    print("plane strain nu = 0.4999 projected: tip error", tip_err, "stress", res["error_stress"])
    # measured 1.75e-5 (0.258% with the smoothed 2 x 2 cells the case used before)
    assert tip_err < 2.7e-5
    assert res["error_stress"] < 0.066  # measured 4.4%; the displacement formulation locks (7.1 with smoothed cells)
    # out-of-plane stress of the projected recovery: sigma_zz = nu (sigma_xx + sigma_yy)
    s = exact.stress(res["fields"]["coordinates"])
    szz_exact = 0.4999 * (s[:, 0] + s[:, 1])
    err_zz = np.linalg.norm(res["fields"]["stress"][:, 2] - szz_exact) / np.linalg.norm(szz_exact)
    print("projected sigma_zz error", err_zz)
    assert err_zz < 0.095  # measured 6.3%


@pytest.mark.mpi
def test_mixed_solve_iterations_stay_bounded_as_nu_approaches_one_half(tmp_path, lame):
    """The same discrete solution as the condensed form, solved as a saddle-point
    system with PCFIELDSPLIT on 2 ranks.  Measured FGMRES iterations (21 x 11 nodes,
    rtol 1e-12), the default block-triangular preconditioner (one GAMG V-cycle): 50, 108,
    109 at nu = 0.3, 0.4999, 0.49999 (47, 96, 96 with condensed_bulk = 2; the nested
    inner GMRES used before: 10, 12, 12); the condensed form with CG + GAMG: 73, 120, 1090, no convergence in 2000."""
    from helpers import read_results, run_cli

    import h5py

    its, diffs, p_diffs = [], [], []
    # the default split, and at nu = 0.4999 also 2 shear moduli of the cell bulk modulus
    # condensed into the displacement block: the same discrete solution either way
    for nu, condensed in [(nu, 0.0) for nu in MIXED_NUS] + [(0.4999, 2.0)]:
        data = variant(load_toml("lame.toml"), **{
            "material.nu": nu, "output.vtk": False, "output.directory": str(tmp_path / f"m{nu}_{condensed}"),
            "formulation": {"type": "projected", "solve": "mixed", "cells": [10, 5], "condensed_bulk": condensed},
        })
        proc = run_cli(write_case(tmp_path, data, f"m{nu}_{condensed}.toml"), 2, ["--quiet"])
        assert proc.returncode == 0, proc.stderr
        u, attrs = read_results(tmp_path / f"m{nu}_{condensed}" / "lame.h5")
        its.append(int(attrs["iterations"]))
        ref = lame["projected", (21, 11), nu]  # condensed, LU, the same discretisation
        u_ref = ref["fields"]["displacement"]
        diffs.append(float(np.linalg.norm(u - u_ref) / np.linalg.norm(u_ref)))
        with h5py.File(tmp_path / f"m{nu}_{condensed}" / "lame.h5") as f:  # cell pressures, matched by centre
            p_mixed = _by_centre(np.array(f["cells/centres"]), np.array(f["cells/pressure"]))
        p_cond = _by_centre(ref["cell_centres"], ref["cell_pressure"])
        p_diffs.append(float(np.linalg.norm(p_mixed - p_cond) / np.linalg.norm(p_cond)))
    print("mixed iterations", its, "relative difference to the condensed LU solution", diffs,
          "pressure", p_diffs)
    assert its[2] - its[1] <= 5 and max(its) <= 110  # a plateau toward nu = 0.5
    # the same discrete solution as the condensed form: measured 1.5e-12, 5.9e-12, 2.6e-10
    # (condensed_bulk 2: 5.4e-12)
    # (outer rtol 1e-10; the difference grows with the bulk modulus)
    assert max(diffs) < 1e-9
    assert max(p_diffs) < 2e-9  # measured 1.6e-11, 7.1e-11, 7.0e-10 (condensed_bulk 2: 7.0e-11)
