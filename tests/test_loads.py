"""Traction loads: a bar in uniform tension (constant traction value on one side), and an
axisymmetric tube in uniform axial tension (the ring weight 2 pi r of the load)."""

import numpy as np

import pytest

from helpers import run_in_process, variant, write_case

SIGMA, E, NU = 2.0, 1000.0, 0.25
BAR = {
    "name": "tension",
    "model": "plane_stress",
    "geometry": {"type": "rectangle", "x": [0.0, 4.0], "y": [0.0, 1.0]},
    "nodes": {"generator": "jittered", "n": [21, 6], "jitter": 0.3, "seed": 2},
    "material": {"E": E, "nu": NU},
    "quadrature": {"cells": [16, 4], "scheme": "smoothed"},
    "sets": {"left": {"side": "left"}, "pin": {"x": 0.0, "y": 0.0}},
    "exact": {"type": "linear", "ux": [0.0, SIGMA / E, 0.0], "uy": [0.0, 0.0, -NU * SIGMA / E]},
    "displacement": [{"set": "left", "ux": 0.0}, {"set": "pin", "uy": 0.0}],
    "traction": [{"side": "right", "value": [SIGMA, 0.0]}],
    "solver": {"rtol": 1e-12},
    "output": {"vtk": False, "probes": [[4.0, 0.5]]},
}


def test_uniform_tension(tmp_path):
    res = run_in_process(write_case(tmp_path, BAR), tmp_path / "out")
    # global equilibrium: the wall carries the applied resultant sigma * height
    assert np.allclose(res["reactions"]["left"], [-SIGMA * 1.0, 0.0], atol=1e-9)
    assert abs(res["reactions"]["pin"][1]) < 1e-9
    # u_x(L) = sigma L / E; imposing u_x = 0 at the left nodes only (not between
    # them) costs some accuracy: measured 8.8e-4 at the probe, 5.0e-3 nodal overall
    ux = res["probe_displacement"][0, 0]
    assert abs(ux - SIGMA * 4.0 / E) / (SIGMA * 4.0 / E) < 1e-3
    assert res["error_displacement"] < 6e-3


CYLINDER = {
    "name": "axial",
    "model": "axisymmetric",
    "geometry": {"type": "rectangle", "x": [1.0, 3.0], "y": [0.0, 1.0]},
    "nodes": {"generator": "jittered", "n": [13, 7], "jitter": 0.3, "seed": 3},
    "material": {"E": E, "nu": NU},
    "sets": {"bottom": {"side": "bottom"}},
    "displacement": [{"set": "bottom", "uy": 0.0}],
    "traction": [{"side": "top", "value": [0.0, SIGMA]}],
    "solver": {"rtol": 1e-12},
    "output": {"vtk": False},
}
# measured relative nodal displacement errors against u_r = -nu sigma r / E,
# u_z = sigma z / E (u_z imposed at the bottom nodes only, not between them)
AXIAL_ERROR = {"smoothed": 6.7e-3, "gauss": 1.09e-2}


@pytest.mark.parametrize("scheme", sorted(AXIAL_ERROR))
def test_axisymmetric_tube_in_uniform_axial_tension(tmp_path, scheme):
    """A tube 1 <= r <= 3 pulled by a uniform axial traction on its top ring: the load
    is sigma times the ring area pi (b^2 - a^2), i.e. the line integral weighted by
    2 pi r along a face where r varies (the Lame case loads r = 1 only, where a missing
    r cannot show)."""
    data = variant(CYLINDER, **{"quadrature": {"cells": [12, 6], "scheme": scheme}})
    res = run_in_process(write_case(tmp_path, data), tmp_path / "out")
    ring = np.pi * (3.0**2 - 1.0**2)
    assert np.allclose(res["reactions"]["bottom"], [0.0, -SIGMA * ring], rtol=1e-9, atol=1e-9)
    pts, u = res["fields"]["coordinates"], res["fields"]["displacement"]
    exact = np.column_stack([-NU * SIGMA * pts[:, 0] / E, SIGMA * pts[:, 1] / E])
    err = np.linalg.norm(u - exact) / np.linalg.norm(exact)
    print(scheme, "axial tension error", err)
    assert err < 1.5 * AXIAL_ERROR[scheme]
