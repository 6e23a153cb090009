"""The paper's indentation case: runs on 1 and 2 ranks with the same punch force,
and writes the half section, its mirror and a ParaView collection."""

import os

import numpy as np
import pytest

from helpers import CASES, cli_runs, read_results

pytestmark = pytest.mark.mpi


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    return {n: d for n, (d, _) in cli_runs(f"{CASES}/indentation.toml", tmp_path_factory, "ind").items()}


def test_punch_force_is_the_same_on_one_and_two_ranks(runs):
    u1, a1 = read_results(runs[1] / "indentation.h5")
    u2, a2 = read_results(runs[2] / "indentation.h5")
    f1, f2 = -a1["reaction_contact"][1], -a2["reaction_contact"][1]
    assert abs(f1 - f2) < 1e-8 * abs(f1)
    assert np.linalg.norm(u1 - u2) < 1e-8 * np.linalg.norm(u1)
    # Equilibrium: the bottom carries what the punch pushes (these two sets hold every
    # node with a prescribed u_z; corner nodes also count in the axis set)
    assert abs(a1["reaction_bottom"][1] + a1["reaction_contact"][1]) < 1e-8
    # Sneddon's half-space value is 0.928 N; this discretisation gives 0.9747442 N (693
    # nodes, measured; postprocess/results/indentation_convergence.csv): the only run of
    # the Gauss-integrated axisymmetric path on a real case, held to 1e-6 so that any
    # change of that path (weights 2 pi r, hoop strain, supports, d_c) shows
    assert abs(f1 - 0.9747442) < 1e-6


def test_mirrored_section_and_collection(runs):
    import pyvista as pv  # a required dependency: its absence must fail, not skip

    d = runs[2]
    half = pv.read(str(d / "indentation.vtu"))
    mirror = pv.read(str(d / "indentation_mirror.vtu"))
    assert np.allclose(mirror.points[:, 0], -half.points[:, 0])
    assert np.allclose(mirror.point_data["displacement"][:, 0], -half.point_data["displacement"][:, 0])
    assert half.point_data["stress"].shape[1] == 4  # rr, zz, tt, rz
    both = pv.read(str(d / "indentation.pvd"))
    assert both.n_blocks == 2
    # the top nodes sit at z = 80 only to round-off (80.00000000000001): select with a tolerance
    top = np.isclose(half.points[:, 1], 80.0, rtol=0, atol=1e-9)
    contact = top & (half.points[:, 0] <= 5.0 + 1e-9)
    assert contact.sum() == 5  # the case's [sets.contact]: r <= 5 on the top face
    # prescribed values are rows of the iterative solve (GMRES, rtol 1e-10): measured 5.8e-10 off
    assert np.allclose(half.point_data["displacement"][contact, 1], -10.0, rtol=0, atol=1e-8)
    assert np.allclose(half.point_data["displacement"][contact, 0], 0.0, rtol=0, atol=1e-8)
    assert np.array_equal(half.point_data["set_contact"].astype(bool), contact)
    assert not any(".tmp" in name for name in os.listdir(d))
