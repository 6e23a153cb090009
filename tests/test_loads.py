"""Traction loads: a bar in uniform tension (constant traction value on one side)."""

import numpy as np

from helpers import run_in_process, write_case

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
