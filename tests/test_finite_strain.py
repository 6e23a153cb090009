"""Finite-strain runs end to end ([material] law = "neo_hookean"): the homogeneous
50% stretch reproduced exactly (finite-strain patch test, against the closed-form
plane-strain uniaxial state), quadratic Newton convergence, the inflation of a thick
cylinder against Rivlin's closed form with its convergence rate, the small-strain
limit of the punch force equal to the linear model's, 1 vs 2 ranks, cut-back of a step
that does not converge and exit 4 for one that cannot be rescued."""

import h5py
import numpy as np
import pytest
from scipy.integrate import quad
from scipy.optimize import brentq

from helpers import load_toml, run_cli, run_in_process, variant, write_case
from rpim_par.core.hyperelastic import NeoHookean
from rpim_par.core.kinematics import kinematics

E, NU, STRETCH = 1000.0, 0.3, 1.5


def _uniaxial():
    """(lambda_2, P_11) of plane-strain uniaxial tension F = diag(1.5, lambda_2, 1), P_22 = 0."""
    law = NeoHookean(kinematics("plane_strain"), E, NU)

    def P(l2):
        return law.evaluate(np.diag([STRETCH, l2, 1.0])[None])[0][0]

    l2 = brentq(lambda l: P(l)[1, 1], 0.3, 1.5)
    return float(l2), float(P(l2)[0, 0])


LAMBDA2, P11 = _uniaxial()

PATCH = {
    "name": "fs_patch",
    "model": "plane_strain",
    "geometry": {"type": "rectangle", "x": [0.0, 1.0], "y": [0.0, 1.0]},
    "nodes": {"generator": "jittered", "n": [11, 11], "jitter": 0.3, "seed": 1},
    "material": {"E": E, "nu": NU, "law": "neo_hookean"},
    "quadrature": {"cells": [10, 10], "scheme": "smoothed", "subcells": 1, "edge_order": 2},
    "sets": {"a": {"x": 0.0, "y": 0.0}, "b": {"x": 1.0, "y": 0.0}},
    "displacement": [{"set": "a", "ux": 0.0, "uy": 0.0}, {"set": "b", "uy": 0.0}],
    "traction": [{"side": "right", "value": [P11, 0.0]}, {"side": "left", "value": [-P11, 0.0]}],
    "nonlinear": {"steps": 5, "line_search": "basic", "linear_rtol": 1e-12},  # exact Newton: the order shows
    "output": {"vtk": False},
}

# a coarse version of cases/indentation_neohookean.toml (434 nodes)
PUNCH = {
    "name": "fs_punch",
    "model": "axisymmetric",
    "geometry": {"type": "rectangle", "x": [0.0, 40.0], "y": [0.0, 80.0]},
    "nodes": {"generator": "quadtree", "h0": 1.0, "slope": 0.15, "focus": [[5.0, 80.0]]},
    "material": {"E": 6.96e-3, "nu": 0.4999, "law": "neo_hookean"},
    "rpim": {"basis": "multiquadric", "alpha_c": 2.0, "q": 1.03, "polynomial": "linear", "support": "nearest",
             "n_support": 12},
    "quadrature": {"cells": [11, 21], "scheme": "smoothed", "refine_to": 1.0, "edge_order": 1},
    "formulation": {"type": "projected", "refine_to": 2.0, "solve": "mixed"},
    "sets": {"bottom": {"side": "bottom"}, "axis": {"side": "left"}, "contact": {"y": 80.0, "x_max": 5.0}},
    "displacement": [{"set": "bottom", "ux": 0.0, "uy": 0.0}, {"set": "axis", "ux": 0.0},
                     {"set": "contact", "ux": 0.0, "uy": -0.01}],
    "nonlinear": {"steps": 1},
    "solver": {"rtol": 1e-10},
    "output": {"vtk": False},
}


def _newton_order(history):
    """Convergence orders log(r_{k+1} / r_k) / log(r_k / r_{k-1}) of a residual history,
    over the iterations above round-off (r > 1e-9 r_0)."""
    r = np.array(history)
    r = r[r > 1e-9 * r[0]]
    return [np.log(r[k + 1] / r[k]) / np.log(r[k] / r[k - 1]) for k in range(1, len(r) - 1)]


def test_homogeneous_stretch_is_reproduced_exactly(tmp_path):
    """50% stretch under the closed-form nominal traction: u = (F - I) X at every node
    to round-off (measured 6.7e-13), Cauchy sigma_xx = P_11 F_11 / J, and Newton
    converging quadratically: per step, the residual norms 2.5 -> 1.3e-2 -> 3.2e-7 ->
    3.1e-13 (step 1); the order log(r2/r1) / log(r1/r0) measured 2.01, 1.95, 1.85, 1.73,
    1.63 over the five steps (a linearly converging iteration has order 1)."""
    res = run_in_process(write_case(tmp_path, PATCH), tmp_path / "out")
    x = res["fields"]["coordinates"]
    u = res["fields"]["displacement"]
    want = np.column_stack([(STRETCH - 1.0) * x[:, 0], (LAMBDA2 - 1.0) * x[:, 1]])
    assert np.abs(u - want).max() < 1e-10
    sxx = res["fields"]["stress"][:, 0]
    assert np.allclose(sxx, P11 / LAMBDA2, rtol=1e-10)
    for step in res["steps"]:
        print("Newton residuals", ["%.2e" % r for r in step["residual_history"]])
    orders = [o for s in res["steps"] for o in _newton_order(s["residual_history"])]
    assert len(orders) == 5 and min(orders) > 1.5, orders


# A thick-walled cylinder r in [A, B] (plane strain: u_z = 0 on both ends) inflated by
# moving its inner face from A to a = 1.5 A (50% hoop stretch there).
A, B, H, A_NEW = 1.0, 2.0, 0.5, 1.5
INFLATION = {
    "name": "fs_inflation",
    "model": "axisymmetric",
    "geometry": {"type": "rectangle", "x": [A, B], "y": [0.0, H]},
    "nodes": {"generator": "grid", "n": [17, 5]},
    "material": {"E": 1.0, "nu": 0.49999, "law": "neo_hookean"},
    "rpim": {"support": "nearest", "n_support": 12},
    "quadrature": {"cells": [16, 4], "scheme": "smoothed", "subcells": 2, "edge_order": 2},
    "formulation": {"type": "projected", "solve": "mixed", "cells": [8, 2]},
    "sets": {"inner": {"side": "left"}, "bottom": {"side": "bottom"}, "top": {"side": "top"}},
    "displacement": [{"set": "inner", "ux": A_NEW - A}, {"set": "bottom", "uy": 0.0}, {"set": "top", "uy": 0.0}],
    "nonlinear": {"steps": 5},
    "solver": {"rtol": 1e-10},
    "output": {"vtk": False},
}


def _rivlin_inflation(mu):
    """Incompressible neo-Hookean thick cylinder in plane strain (Rivlin; e.g. Ogden,
    Non-linear elastic deformations, 1984, section 5.3): volume kept, r^2 = R^2 + a^2 - A^2;
    the stretches lambda_t = r / R, lambda_r = R / r, and equilibrium with a free outer
    face give the inner pressure p = mu int_a^b (lambda_t^2 - lambda_r^2) / r dr.
    Returns (u_r(R), the radial force on the inner face 2 pi a H p)."""
    def R2(r):
        return r * r - A_NEW ** 2 + A ** 2

    b = np.sqrt(B * B + A_NEW ** 2 - A ** 2)
    p = mu * quad(lambda r: r / R2(r) - R2(r) / r ** 3, A_NEW, b, epsabs=1e-14, epsrel=1e-13)[0]
    return (lambda R: np.sqrt(R * R + A_NEW ** 2 - A ** 2) - R), 2.0 * np.pi * A_NEW * H * p


def test_inflated_thick_cylinder_converges_to_rivlins_solution(tmp_path):
    """50% hoop stretch at the inner face of a nearly incompressible (nu = 0.49999)
    neo-Hookean cylinder, locking-free (projected, mixed), nodes 17 x 5, 33 x 9, 65 x 17:
    nodal displacement errors against the incompressible closed form 8.1e-4, 2.3e-4,
    5.7e-5 (rate 1.9 in the spacing), the inner-face force within 1.2e-4, 1.4e-5,
    6.7e-6 of it (the compressibility of nu = 0.49999 alone is of order mu / kappa =
    2e-5)."""
    u_exact, force_exact = _rivlin_inflation(1.0 / (2.0 * 1.49999))
    h, err, force_err = [], [], []
    for k, nx in enumerate((17, 33, 65)):
        ny = (nx - 1) // 4 + 1
        data = variant(INFLATION, **{"nodes.n": [nx, ny], "quadrature.cells": [nx - 1, ny - 1],
                                     "formulation.cells": [(nx - 1) // 2, (ny - 1) // 2]})
        res = run_in_process(write_case(tmp_path, data, f"i{k}.toml"), tmp_path / f"i{k}")
        x, u = res["fields"]["coordinates"], res["fields"]["displacement"]
        want = np.column_stack([u_exact(x[:, 0]), np.zeros(len(x))])
        h.append((B - A) / (nx - 1))
        err.append(np.linalg.norm(u - want) / np.linalg.norm(want))
        force_err.append(abs(res["reactions"]["inner"][0] / force_exact - 1.0))
        assert len(res["steps"]) == 5  # no cut-back
    rate = np.polyfit(np.log(h), np.log(err), 1)[0]
    print("inflation: displacement errors", err, "rate", rate, "force errors", force_err)
    assert err[0] > err[1] > err[2] and rate > 1.5, (err, rate)
    assert force_err[-1] < 2e-5 and force_err[0] > force_err[-1], force_err


@pytest.fixture(scope="module")
def small_punch(tmp_path_factory):
    d = tmp_path_factory.mktemp("fs_small")
    nonlinear = run_in_process(write_case(d, PUNCH, "nl.toml"), d / "nl")
    linear = run_in_process(write_case(d, variant(PUNCH, **{"material.law": "linear_elastic", "nonlinear": None}),
                                       "lin.toml"), d / "lin")
    return nonlinear, linear


def test_small_strain_limit_is_the_linear_punch_force(small_punch):
    """A 0.01 mm indentation: the finite-strain force equals the linear locking-free
    model's to 0.1% (measured 1.18e-4 relative, and 1.18e-5 at 0.001 mm: the
    difference is the geometric nonlinearity, linear in the displacement)."""
    nonlinear, linear = small_punch
    f_nl = nonlinear["reactions"]["contact"][1]
    f_lin = linear["reactions"]["contact"][1]
    assert abs(f_nl / f_lin - 1.0) < 2e-4, (f_nl, f_lin)


def test_one_two_and_three_ranks_give_the_same_finite_strain_force(tmp_path):
    """4 load steps to a 2 mm indentation on 1, 2 and 3 ranks: the same force per step
    (1e-8), and the same displacement field (each rank's Newton residual fetches only
    the displacements its supports need)."""
    data = variant(PUNCH, **{"displacement": [{"set": "bottom", "ux": 0.0, "uy": 0.0}, {"set": "axis", "ux": 0.0},
                                              {"set": "contact", "ux": 0.0, "uy": -2.0}],
                             "nonlinear.steps": 4})
    path = write_case(tmp_path, data)
    forces, fields = {}, {}
    for n in (1, 2, 3):
        proc = run_cli(path, n, ["--output", str(tmp_path / f"o{n}"), "--quiet"])
        assert proc.returncode == 0, proc.stderr
        with h5py.File(tmp_path / f"o{n}" / "fs_punch.h5") as f:
            forces[n] = np.array(f["steps/reaction_contact"])[:, 1]
            fields[n] = np.array(f["fields/displacement"])
            assert np.allclose(np.array(f["steps/displacement"]), [-0.5, -1.0, -1.5, -2.0])
    for n in (2, 3):
        assert np.abs(forces[1] - forces[n]).max() < 1e-8 * np.abs(forces[1]).max(), forces
        assert np.abs(fields[1] - fields[n]).max() < 1e-8 * np.abs(fields[1]).max()


def test_a_step_that_does_not_converge_is_cut_back(tmp_path):
    """The 50% stretch in one step with at most 3 Newton iterations per step fails
    and is halved until it converges; the final state is the same."""
    data = variant(PATCH, **{"nonlinear": {"steps": 1, "max_it": 3}})
    res = run_in_process(write_case(tmp_path, data), tmp_path / "out")
    assert len(res["steps"]) > 1
    assert np.isclose(res["steps"][-1]["t"], 1.0)
    x = res["fields"]["coordinates"]
    assert np.allclose(res["fields"]["displacement"][:, 0], (STRETCH - 1.0) * x[:, 0], atol=1e-9)


def test_after_a_cut_back_the_steps_grow_back_to_the_nominal_grid():
    """Nominal step 0.25, the step to 0.75 halved once: 0.625 and 0.75 at 0.125, then
    0.25 again (1.0); halved twice at 0.5: 0.5625, 0.625 (grid of 0.125 regained), 0.75
    (grid of 0.25 regained), 1.0."""
    from rpim_par.parallel.load_steps import step_after_success

    def schedule(cuts):
        t, dt, ts = 0.0, 0.25, []
        while t < 1.0 - 1e-12:
            if round((t + dt) * 16) in cuts:  # the step to this t fails once per size: halve
                cuts = cuts - {round((t + dt) * 16)}
                dt *= 0.5
                continue
            t += dt
            ts.append(t)
            dt = step_after_success(t, dt, 0.25)
        return ts

    assert schedule({12}) == [0.25, 0.5, 0.625, 0.75, 1.0]
    assert schedule({12, 10}) == [0.25, 0.5, 0.5625, 0.625, 0.75, 1.0]


def test_a_load_that_cannot_be_rescued_ends_in_exit_4(tmp_path):
    data = variant(PATCH, **{"nonlinear": {"steps": 1, "max_it": 1, "max_cutbacks": 1}})
    proc = run_cli(write_case(tmp_path, data), 2, ["--output", str(tmp_path / "o")])
    assert proc.returncode == 4, proc.stderr
    lines = [line for line in proc.stderr.strip().splitlines() if line.strip()]
    assert len(lines) == 1 and "load step 1" in lines[0] and "did not converge" in lines[0], proc.stderr
    assert "Traceback" not in proc.stderr
    assert not (tmp_path / "o").exists() or not any((tmp_path / "o").iterdir())



def test_a_run_that_fails_after_converged_steps_writes_them_marked_incomplete(tmp_path):
    """The grid patch squeezed to nothing in 20 steps, 2 ranks: the first steps
    converge, then the compression is too much (measured: step 6, at t = 0.3, fails
    and its cut-back too).  Exit 4 with one line naming the step; the HDF5 file holds
    the converged steps, their fields finite (held in parts, written range by range),
    with complete = False and the reason."""
    data = variant(PATCH, **{"nodes": {"generator": "grid", "n": [11, 11]},
                             "sets": {"left": {"side": "left"}, "right": {"side": "right"}},
                             "displacement": [{"set": "left", "ux": 0.0, "uy": 0.0}, {"set": "right", "ux": -1.0}],
                             "traction": [], "nonlinear": {**PATCH["nonlinear"], "steps": 20, "max_cutbacks": 1}})
    proc = run_cli(write_case(tmp_path, data), 2, ["--output", str(tmp_path / "o")])
    assert proc.returncode == 4, proc.stderr
    lines = [line for line in proc.stderr.strip().splitlines() if line.strip()]
    assert len(lines) == 1 and "did not converge" in lines[0] and "Traceback" not in proc.stderr, proc.stderr
    assert "converged steps (incomplete: " in proc.stdout
    with h5py.File(tmp_path / "o" / "fs_patch.h5", "r") as f:
        assert not f["results"].attrs["complete"] and "did not converge" in f["results"].attrs["incomplete"]
        loads = np.array(f["steps/load_factor"])
        x, u = np.array(f["nodes/coordinates"]), np.array(f["fields/displacement"])
        stress = np.array(f["fields/stress"])
    assert 1 <= len(loads) < 20 and np.all(np.diff(loads) > 0)
    np.testing.assert_allclose(loads, 0.05 * np.arange(1, len(loads) + 1))  # no cut-back before the failure
    assert len(u) == 121 and np.all(np.isfinite(u)) and np.all(np.isfinite(stress))
    right = np.isclose(x[:, 0], 1.0)
    np.testing.assert_allclose(u[right, 0], -loads[-1], atol=1e-12)  # the last converged step's fields


TUBE = {
    "name": "fs_tube",
    "model": "axisymmetric",
    "geometry": {"type": "rectangle", "x": [5.2, 8.0], "y": [0.0, 2.0]},
    "nodes": {"generator": "grid", "n": [15, 11]},
    "material": {"E": 1.0, "nu": 0.45, "law": "neo_hookean"},
    "rpim": {"support": "nearest", "n_support": 12},
    "quadrature": {"cells": [14, 10], "scheme": "smoothed", "subcells": 2, "edge_order": 2},
    "sets": {"outer": {"side": "right"}, "bottom": {"side": "bottom"}, "inner": {"side": "left"}},
    "displacement": [{"set": "outer", "ux": -0.5}, {"set": "bottom", "uy": 0.0}],
    "nonlinear": {"steps": 4},
    "output": {"vtk": False},
}
WALL = {"set": "inner", "radius": 5.0, "face_y": 1.1, "travel": 0.0, "penalty": 1e3}  # no node at z = 1.1


def test_side_wall_contact_keeps_nodes_out_of_the_punch(tmp_path):
    """A tube squeezed 0.5 mm inward at its outer face: without contact its inner face
    (r = 5.2) moves inside r = 5; with a rigid punch r < 5 above z = 1.1, the inner-face
    nodes above it stay out (augmented Lagrangian: penetration below 1e-4 of the
    radius, measured 6.6e-7 mm), are pushed back radially, and those below move
    inside r = 5.2."""
    free = run_in_process(write_case(tmp_path, TUBE, "free.toml"), tmp_path / "free")
    walled = run_in_process(write_case(tmp_path, variant(TUBE, contact=WALL), "wall.toml"), tmp_path / "wall")
    x = free["fields"]["coordinates"]
    inner = free["sets"]["inner"]
    upper = inner[x[inner, 1] > 1.1]
    r_free = x[upper, 0] + free["fields"]["displacement"][upper, 0]
    r_wall = x[upper, 0] + walled["fields"]["displacement"][upper, 0]
    assert r_free.min() < 4.9  # without the wall they go well inside
    assert r_wall.min() > 5.0 - 1e-3, r_wall.min()
    last = walled["steps"][-1]["contact"]
    assert last["active"] >= 1 and last["radial_force"] > 0.0 and last["penetration"] < 5e-4
    assert len(walled["steps"]) == 4  # no cut-back: the augmented Lagrangian's active set settles
    lower = inner[x[inner, 1] < 1.0]
    assert np.all(x[lower, 0] + walled["fields"]["displacement"][lower, 0] < 5.2)


def test_the_punch_with_a_rounded_edge_keeps_the_surface_out(tmp_path):
    """The coarse punch with cases/indentation_neohookean_contact.toml's contact: the
    flat face bonded to r = 4, the free top surface in frictionless contact with the
    edge rounded to 1 mm, 1 mm of travel.  The surface nodes stay outside the rounded
    punch (augmented Lagrangian: to 1e-4 of the radius), the edge pushes some of them
    where they touch it, and its force has an axial part (it pushes the surface down).
    Taking the predicted state's penetration into the multiplier with a one-sided
    stopping test held a node 0.066 mm off the edge by a multiplier 600 times its force."""
    data = variant(PUNCH, **{"sets.contact.x_max": 4.0, "nonlinear.steps": 2})
    data["sets"]["surface"] = {"y": 80.0, "x_min": 4.001}
    data["displacement"][2]["uy"] = -1.0
    data["contact"] = {"set": "surface", "radius": 5.0, "face_y": 80.0, "travel": -1.0, "edge_radius": 1.0,
                       "penalty": 100.0}
    res = run_in_process(write_case(tmp_path, data, "edge.toml"), tmp_path / "edge")
    x, u = res["fields"]["coordinates"], res["fields"]["displacement"]
    surface = res["sets"]["surface"]
    p = x[surface] + u[surface]
    centre = np.array([4.0, 79.0 + 1.0])  # the edge's centre at 1 mm of travel
    beside = (p[:, 0] > centre[0]) & (p[:, 1] < centre[1])
    depth = np.where(beside, 1.0 - np.linalg.norm(p - centre, axis=1), np.where(p[:, 1] >= centre[1], 5.0 - p[:, 0],
                                                                                p[:, 1] - 79.0))
    last = res["steps"][-1]["contact"]
    print("largest depth", depth.max(), "contact", last)
    assert depth.max() < 5e-4, depth.max()
    assert np.abs(depth).min() < 5e-4  # the edge pushes where it touches (no node held off the surface)
    assert last["active"] >= 1 and last["axial_force"] < 0.0 and last["penetration"] < 5e-4
    assert len(res["steps"]) == 2  # no cut-back


def test_the_sharp_punch_keeps_the_surface_out_of_its_side_wall(tmp_path):
    """The coarse punch with cases/indentation_neohookean_contact.toml's contact as
    shipped: the paper's sharp punch, its face bonded, the free top surface in contact
    with the side wall r = 5 above the face, 6 mm of travel.  The surface wraps around
    the edge: nodes that would enter the punch rest on the wall (to 1e-4 of the radius),
    the wall's force is radial (frictionless), and no step is cut back."""
    data = variant(PUNCH, **{"nonlinear.steps": 12})
    data["sets"]["surface"] = {"y": 80.0, "x_min": 5.01}
    data["displacement"][2]["uy"] = -6.0
    data["contact"] = {"set": "surface", "radius": 5.0, "face_y": 80.0, "travel": -6.0, "penalty": 100.0}
    res = run_in_process(write_case(tmp_path, data, "sharp.toml"), tmp_path / "sharp")
    x, u = res["fields"]["coordinates"], res["fields"]["displacement"]
    surface = res["sets"]["surface"]
    p = x[surface] + u[surface]
    above = p[:, 1] > 80.0 - 6.0
    last = res["steps"][-1]["contact"]
    print("contact", last, "smallest radius above the face", p[above, 0].min())
    assert p[above, 0].min() > 5.0 - 5e-4
    assert last["active"] >= 1 and last["radial_force"] > 0.0 and last["axial_force"] == 0.0
    assert len(res["steps"]) == 12
    # 2 ranks (each holds its own candidates): the same forces of every step to 1e-8
    proc = run_cli(write_case(tmp_path, data, "sharp2.toml"), 2, ["--output", str(tmp_path / "two"), "--quiet"])
    assert proc.returncode == 0, proc.stderr
    with h5py.File(tmp_path / "two" / "fs_punch.h5", "r") as f:
        face, wall = np.array(f["steps/reaction_contact"]), np.array(f["steps/contact_radial_force"])
    one_face = np.array([s["reactions"]["contact"] for s in res["steps"]])
    one_wall = np.array([s["contact"]["radial_force"] for s in res["steps"]])
    print("1 vs 2 ranks: face", np.abs(face - one_face).max(), "wall", np.abs(wall - one_wall).max())
    assert np.allclose(face, one_face, rtol=1e-8, atol=1e-12) and np.allclose(wall, one_wall, rtol=1e-8, atol=1e-12)


def test_the_shipped_contact_case_takes_the_first_touch_in_a_few_newton_steps(tmp_path):
    """cases/indentation_neohookean_contact.toml (3,125 nodes) to 3 mm in steps of 0.25 mm
    (half the case's), 2 ranks: the first node touches the side wall at 2.75 mm, and those steps
    take at most 5 Newton iterations each without a cut-back (measured: 3), the
    penetration below 1e-4 of the radius (the step of the first touch is where the
    contact used to fail)."""
    data = load_toml("indentation_neohookean_contact.toml")
    data["displacement"][2]["uy"] = -3.0
    data["contact"]["travel"] = -3.0
    data["nonlinear"]["steps"] = 12
    data["output"] = {"vtk": False}
    proc = run_cli(write_case(tmp_path, data), 2, ["--output", str(tmp_path / "o"), "--quiet"], timeout=400)
    assert proc.returncode == 0, proc.stderr
    with h5py.File(tmp_path / "o" / "indentation_neohookean_contact.h5", "r") as f:
        its = np.array(f["steps/newton_iterations"])
        active = np.array(f["steps/contact_active"])
        pen = np.array(f["steps/contact_penetration"])
        inverted = np.array(f["steps/inverted_nodes"])
        stress = np.array(f["fields/stress"])
    print("Newton iterations per step", its, "active", active, "penetration", pen, "inverted", inverted)
    assert np.all(np.isfinite(stress)) and len(inverted) == 12
    assert len(its) == 12 and active[-1] >= 1
    assert its.max() <= 5 and pen.max() < 5e-4


def test_the_shipped_contact_case_has_a_finite_stress_where_the_nodal_gradient_inverts(tmp_path):
    """cases/indentation_neohookean_contact.toml as shipped, 2 ranks: at 10 mm the
    nodal F of a few bonded nodes by the punch edge has det F <= 0; they are counted,
    the summary says so, and their stress comes from the nearest integration units'
    F, so no stress is NaN; the force is the README's 0.8371952 N."""
    data = load_toml("indentation_neohookean_contact.toml")
    data["output"] = {"vtk": False}
    proc = run_cli(write_case(tmp_path, data), 2, ["--output", str(tmp_path / "o")], timeout=400)
    assert proc.returncode == 0, proc.stderr
    assert "node(s) have det F <= 0" in proc.stdout
    with h5py.File(tmp_path / "o" / "indentation_neohookean_contact.h5", "r") as f:
        inverted = np.array(f["steps/inverted_nodes"])
        stress = np.array(f["fields/stress"])
        force = f["results"].attrs["reaction_contact"][1]
    print("inverted nodes per step", inverted, "force", force)
    assert inverted[-1] >= 1 and np.all(np.isfinite(stress))
    assert abs(force + 0.8371952) < 1e-6


def test_the_force_is_proportional_to_the_modulus(tmp_path):
    """At a fixed nu the neo-Hookean energy is proportional to E, so with prescribed
    displacements every force is too, also far from the small-strain limit: the modulus
    that reproduces a measured force is E * F_measured / F_computed (a 1 mm
    indentation, E and 2.5 E: the ratio to 1e-9)."""
    base = variant(PUNCH, displacement=[{"set": "bottom", "ux": 0.0, "uy": 0.0}, {"set": "axis", "ux": 0.0},
                                        {"set": "contact", "ux": 0.0, "uy": -1.0}], **{"nonlinear.steps": 2})
    forces = []
    for k, E in enumerate((6.96e-3, 2.5 * 6.96e-3)):
        res = run_in_process(write_case(tmp_path, variant(base, **{"material.E": E}), f"e{k}.toml"), tmp_path / f"e{k}")
        forces.append(res["reactions"]["contact"][1])
    assert abs(forces[1] / forces[0] - 2.5) < 2.5e-9, forces


def test_without_the_side_wall_the_surface_wraps_into_the_punch(tmp_path):
    """The coarse punch without [contact], 5 mm: the free surface next to the bonded
    edge turns past the vertical and its nodes enter the punch (r < 5 above the face),
    which is why cases/indentation_neohookean.toml has no force at 10 mm and the
    contact case is the physical model (benchmarks/bonded_edge.py: the first segment's
    rotation grows with refinement, 102.7 / 114.0 / 138.7 degrees at 4 mm)."""
    data = variant(PUNCH, **{"nonlinear.steps": 10})
    data["displacement"][2]["uy"] = -5.0
    res = run_in_process(write_case(tmp_path, data), tmp_path / "o")
    x, u = res["fields"]["coordinates"], res["fields"]["displacement"]
    p = x + u
    top = np.where(np.abs(x[:, 1] - 80.0) < 1e-9)[0]
    edge = top[np.argmin(np.abs(x[top, 0] - 5.0))]
    free = top[x[top, 0] > 5.0 + 1e-9]
    first = free[np.argmin(x[free, 0])]
    rotation = np.degrees(np.arctan2(*(p[first] - p[edge])[::-1]))
    above = free[p[free, 1] > p[edge, 1]]
    print("first surface segment at", rotation, "deg; smallest radius above the face", p[above, 0].min())
    assert rotation > 90.0 and p[above, 0].min() < 5.0 - 0.05
