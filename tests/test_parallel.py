"""The CLI on 1 and 2 MPI ranks: identical displacements, the command line
overriding the case file's solver table, and the output files."""

import os

import numpy as np
import pytest

from helpers import CASES, cli_runs, read_results, run_cli

pytestmark = pytest.mark.mpi


@pytest.fixture(scope="module")
def cantilever_runs(tmp_path_factory):
    return cli_runs(f"{CASES}/cantilever.toml", tmp_path_factory, "np")


def test_one_and_two_ranks_give_the_same_displacements(cantilever_runs):
    u1, a1 = read_results(cantilever_runs[1][0] / "cantilever.h5")
    u2, a2 = read_results(cantilever_runs[2][0] / "cantilever.h5")
    assert a1["n_ranks"] == 1 and a2["n_ranks"] == 2
    rel = np.linalg.norm(u1 - u2) / np.linalg.norm(u1)
    print(f"1 vs 2 ranks: relative displacement difference {rel:.2e}")
    assert rel < 1e-8
    load = 1000.0  # the reactions balance the tip load P; compare relative to it
    assert np.allclose(a1["reaction_clamped"], a2["reaction_clamped"], rtol=0, atol=1e-8 * load)


def test_summary_reports_stages_iterations_and_reactions(cantilever_runs):
    text = cantilever_runs[2][1].stdout
    for word in ("697 nodes", "1394 DOFs", "2 rank(s)", "support_search", "solve", "iterations",
                 "CONVERGED_RTOL", "clamped", "wrote"):
        assert word in text, word


def test_no_option_goes_unused(cantilever_runs):
    """The defaults set only options the configured solver reads (CG + block Jacobi /
    ICC here: no GAMG, so none of GAMG's), so PETSc reports none unused."""
    for n, (_, proc) in cantilever_runs.items():
        assert "unused database option" not in proc.stdout + proc.stderr, n


def test_a_preconditioner_given_on_the_command_line_leaves_no_default_unused(tmp_path):
    """-rpim_pc_type bjacobi replaces a case's GAMG, and GAMG's defaults are then not set
    (PETSc used to warn that three of them went unused)."""
    proc = run_cli(f"{CASES}/scaling/indentation_0012k.toml", 1, ["--output", str(tmp_path), "--quiet", "-rpim_pc_type",
                                                                   "bjacobi"])
    assert proc.returncode == 0, proc.stderr
    assert "were not used" not in proc.stdout + proc.stderr and "Option left" not in proc.stdout + proc.stderr


def test_a_direct_solve_leaves_no_tolerance_unused(tmp_path):
    """-rpim_ksp_type preonly -rpim_pc_type lu: PETSc reads no tolerances for preonly,
    so the case's rtol, atol and max_it are not set (PETSc used to warn that all three
    went unused)."""
    proc = run_cli(f"{CASES}/lame.toml", 1, ["--output", str(tmp_path), "--quiet", "-rpim_ksp_type", "preonly",
                                             "-rpim_pc_type", "lu"])
    assert proc.returncode == 0, proc.stderr
    assert "Option left" not in proc.stdout + proc.stderr


def test_hdf5_layout(cantilever_runs):
    import h5py

    with h5py.File(cantilever_runs[2][0] / "cantilever.h5") as f:
        assert f["nodes/coordinates"].shape == (697, 2)
        assert f["fields/displacement"].shape == (697, 2)
        assert f["fields/stress"].shape == (697, 3)
        assert list(f["fields/stress"].attrs["components"].astype(str)) == ["xx", "yy", "xy"]
        assert len(f["nodes/sets/clamped"]) == 17
        attrs = f["results"].attrs
        assert attrs["reaction_clamped"].shape == (2,)
        for key in ("iterations", "residual_norm", "n_ranks", "case", "time_solve", "time_assembly"):
            assert key in attrs, key


def test_vtu_opens_in_pyvista_with_the_fields(cantilever_runs):
    import pyvista as pv  # a required dependency: its absence must fail, not skip

    d = cantilever_runs[2][0]
    mesh = pv.read(str(d / "cantilever.vtu"))
    u, _ = read_results(d / "cantilever.h5")
    assert mesh.n_points == 697
    assert np.allclose(mesh.point_data["displacement"][:, :2], u)
    assert mesh.point_data["stress"].shape == (697, 3)
    assert "von_mises" in mesh.point_data
    warped = mesh.warp_by_vector("displacement")
    assert np.allclose(warped.points[:, :2], mesh.points[:, :2] + u)
    assert not any(name.endswith(".tmp") or ".tmp" in name for name in os.listdir(d))


def test_xdmf_opens_in_vtk_with_the_hdf5_fields(cantilever_runs):
    """The .xdmf beside the HDF5 file (written on 2 ranks, each holding a range of the
    case order) reads in VTK's XDMF reader as the nodes in case order, the
    displacement padded to a 3-vector, each stress component and von Mises."""
    import h5py
    from vtk import vtkXdmfReader
    from vtk.util.numpy_support import vtk_to_numpy

    from rpim_par.case_nodes import build_nodes
    from rpim_par.io.case import load_case

    d = cantilever_runs[2][0]
    reader = vtkXdmfReader()
    reader.SetFileName(str(d / "cantilever.xdmf"))
    reader.Update()
    grid = reader.GetOutputDataObject(0)
    data = grid.GetPointData()
    read = {data.GetArrayName(i): vtk_to_numpy(data.GetArray(i)) for i in range(data.GetNumberOfArrays())}
    with h5py.File(d / "cantilever.h5") as f:
        x, u, stress, vm = (f[k][()] for k in ("nodes/coordinates", "fields/displacement", "fields/stress",
                                                "fields/von_mises"))
    assert np.array_equal(x, build_nodes(load_case(f"{CASES}/cantilever.toml")))  # the case order
    assert np.array_equal(vtk_to_numpy(grid.GetPoints().GetData())[:, :2], x)
    assert np.array_equal(read["displacement"], np.column_stack([u, np.zeros(len(u))]))
    for k, name in enumerate(("xx", "yy", "xy")):
        assert np.array_equal(read[f"stress_{name}"], stress[:, k])
    assert np.array_equal(read["von_mises"], vm)


def test_a_result_file_that_cannot_be_written_fails_on_every_rank_and_leaves_nothing(tmp_path):
    (tmp_path / "cantilever.h5").mkdir()  # the rename onto it fails after the fields were streamed
    proc = run_cli(f"{CASES}/cantilever.toml", 2, ["--output", str(tmp_path)])
    assert proc.returncode == 2, proc.stderr
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and "Traceback" not in proc.stderr, proc.stderr
    assert "cannot write results" in lines[0]
    assert sorted(os.listdir(tmp_path)) == ["cantilever.h5"]  # no temporary file, nothing else


def test_command_line_options_win_over_the_case_file(tmp_path):
    proc = run_cli(f"{CASES}/cantilever.toml", 2,
                   ["--output", str(tmp_path), "-rpim_ksp_type", "gmres", "-rpim_pc_type", "gamg",
                    "-rpim_ksp_rtol", "1e-8", "-ksp_monitor"])  # (GMRES(30) to 1e-12 can break down here)
    assert proc.returncode == 0, proc.stderr
    _, attrs = read_results(tmp_path / "cantilever.h5")
    assert attrs["ksp_type"] == "gmres" and attrs["pc_type"] == "gamg"  # the case file says cg + bjacobi
    assert "KSP Residual norm" in proc.stdout  # unprefixed -ksp_monitor reached the solver


def test_non_converging_solve_fails_on_every_rank(tmp_path):
    proc = run_cli(f"{CASES}/cantilever.toml", 2,
                   ["--output", str(tmp_path), "-rpim_ksp_max_it", "2", "-rpim_pc_type", "jacobi"])
    assert proc.returncode == 4
    assert "did not converge" in proc.stderr and "Traceback" not in proc.stderr
    assert not os.path.exists(tmp_path / "cantilever.h5")
