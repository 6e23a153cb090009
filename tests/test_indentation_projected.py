"""The locking-free indentation case, cases/indentation_projected.toml, as shipped:
quadtree nodes, strain smoothing on cells refined to the local spacing, volumetric
cells as a quadtree ([formulation] refine_to = 2), the mixed u-p solve.  On 1 and 2
ranks: the same force (each volumetric cell lives on one rank), equilibrium, the
force against its measured value and Sneddon, a smooth compressive pressure under
the punch."""

import h5py
import numpy as np
import pytest

from helpers import CASES, cli_runs, read_results

pytestmark = pytest.mark.mpi

SNEDDON = 2 * 5.0 * 6.96e-3 * 10.0 / (1 - 0.4999**2)  # 0.928 N, half-space


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    # rtol 1e-12 (the case has 1e-10): the 1 vs 2 ranks comparison below is of the
    # discretisation, not of two GAMG hierarchies (at 1e-10 the forces differ by 1.4e-8)
    return {n: d for n, (d, _) in cli_runs(f"{CASES}/indentation_projected.toml", tmp_path_factory, "proj",
                                           extra=["-rpim_ksp_rtol", "1e-12"]).items()}


def test_force_on_one_and_two_ranks(runs):
    u1, a1 = read_results(runs[1] / "indentation_projected.h5")
    u2, a2 = read_results(runs[2] / "indentation_projected.h5")
    assert int(a1["n_nodes"]) == 3125
    f1, f2 = -a1["reaction_contact"][1], -a2["reaction_contact"][1]
    print("projected indentation forces", f1, f2, "iterations", a1["iterations"], a2["iterations"])
    # iterative (FGMRES, rtol 1e-12) on both: equal to the solver tolerance
    print("1 vs 2 ranks: displacement difference", np.linalg.norm(u1 - u2) / np.linalg.norm(u1))
    assert abs(f1 - f2) < 1e-9 * f1
    assert np.linalg.norm(u1 - u2) < 1e-8 * np.linalg.norm(u1)
    # the bottom carries what the punch pushes
    assert abs(a1["reaction_bottom"][1] + a1["reaction_contact"][1]) < 1e-8
    # below Sneddon's half-space value (sticking punch on a finite block converges to
    # about 0.902 N, README); this node set gives 0.8863428 N (measured;
    # 0.8863459 N with cKDTree's own ties, core/support.py)
    assert abs(f1 - 0.8863428) < 2e-6
    assert 0.85 * SNEDDON < f1 < SNEDDON


def test_pressure_under_the_punch_is_compressive_and_smooth(runs):
    with h5py.File(runs[2] / "indentation_projected.h5") as f:
        centres = np.array(f["cells/centres"])
        pressure = np.array(f["cells/pressure"])
        coords = np.array(f["nodes/coordinates"])
        stress = np.array(f["fields/stress"])
    under = (centres[:, 0] < 4.0) & (centres[:, 1] > 70.0)
    print("cell pressure under the punch: min", pressure[under].min(), "max", pressure[under].max(),
          "cells", under.sum(), "of", len(pressure))
    assert under.sum() > 10
    assert np.all(pressure[under] > 0)  # compression: p = -tr(sigma)/3 > 0
    # mean stress at the nodes follows the cell pressure (hoop stress included)
    mean = stress[:, :3].mean(axis=1)
    near = (coords[:, 0] < 4.0) & (coords[:, 1] > 70.0)
    assert np.all(mean[near] < 0)
    # the contact stress -sigma_zz on the punch face, integrated over the face (2 pi r dr,
    # trapezoid over the top nodes with r <= 5), gives the punch force; the edge
    # singularity is under-resolved by nodal values, and the 22 face nodes' supports
    # depend on how ties at the 12th node are broken (a lattice node has 4 nodes at the
    # distance of its 10th-13th nearest, of which the support takes 3): measured
    # 0.8373 N (5.5% below the reaction) with core/support.py's tie order, 0.8430-0.8673 N
    # with four scrambles of the node numbers, 0.8521 N with every tied node taken,
    # 0.8991 N (1.4% above) with cKDTree's own ties
    face = np.isclose(coords[:, 1], 80.0, rtol=0, atol=1e-9) & (coords[:, 0] <= 5.0 + 1e-9)
    r = coords[face, 0]
    order = np.argsort(r)
    r, szz = r[order], stress[face, 1][order]
    force = float(np.sum(0.5 * (r[1:] - r[:-1]) * (-szz[1:] * 2 * np.pi * r[1:] - szz[:-1] * 2 * np.pi * r[:-1])))
    _, attrs = read_results(runs[2] / "indentation_projected.h5")
    print("face integral of -sigma_zz", force, "reaction", -attrs["reaction_contact"][1])
    assert abs(force / -attrs["reaction_contact"][1] - 1.0) < 0.07
