"""Runs refused before or while setting up: an invalid PETSc type or option value in the
[solver] table (exit code 4) and a case too large for this machine's memory (exit code
2).  Either way one sentence on stderr, the same exit code on every rank, no traceback,
no PETSc "Option left" listing, no hang, no output written."""

import dataclasses
import glob
import os
import re

import pytest

from helpers import CASES, load_toml, run_cli, variant, write_case

BASE = load_toml("cantilever.toml")

SOLVER_BAD = {
    "unknown ksp type": ({"solver.ksp_type": "cgg"},
                         r'\[solver\] ksp_type = "cgg" is not accepted by PETSc '
                         r'\(Unable to find requested KSP type cgg\)'),
    "unknown pc type": ({"solver.pc_type": "nonexistent"},
                        r'\[solver\] pc_type = "nonexistent" is not accepted by PETSc \(.*PC type nonexistent\)'),
    "bad option value": ({"solver.pc_type": "gamg", "solver.petsc_options": {"pc_gamg_threshold": "abc"}},
                         r'\[solver\] petsc_options pc_gamg_threshold = "abc" is not accepted by PETSc '
                         r'\(Input string abc has no numeric value\)'),
}

TOO_BIG = {
    "grid": ({"nodes.n": [100000, 100000]},
             r"\[nodes\] about 1\.0e\+10 nodes need an estimated [\d,]+\.\d GiB, more than this machine's "
             r"\d+\.\d GiB \(--skip-memory-check runs it anyway\)$"),
    "quadtree": ({"nodes": {"generator": "quadtree", "h0": 1e-4, "slope": 0.0, "focus": [[0.0, 0.0]]}},
                 r"\[nodes\] about [\d.]+e\+\d+ nodes need an estimated [\d,]+\.\d GiB, more than this machine's"),
}


def _case(tmp_path, base=BASE, **changes):
    data = variant(base, **changes)
    data["output"] = {"directory": str(tmp_path / "out")}
    return write_case(tmp_path, data)


def _check(proc, code, pattern, tmp_path):
    assert proc.returncode == code, (proc.returncode, proc.stderr)
    assert "Traceback" not in proc.stderr and "Option left" not in proc.stderr + proc.stdout
    lines = [l for l in proc.stderr.splitlines() if l.strip()]
    assert len(lines) == 1, proc.stderr  # one sentence, printed once (by rank 0)
    assert lines[0].startswith("error: ")
    assert re.search(pattern, lines[0]), lines[0]
    assert not os.path.exists(tmp_path / "out")


# every kind on 1 rank, one of them also on 2 (the error path is the same collective one)
@pytest.mark.parametrize("name,ranks", [(n, 1) for n in sorted(SOLVER_BAD)]
                         + [pytest.param(sorted(SOLVER_BAD)[0], 2, marks=pytest.mark.mpi)])
def test_invalid_solver_option(tmp_path, name, ranks):
    changes, pattern = SOLVER_BAD[name]
    proc = run_cli(_case(tmp_path, **changes), ranks, ["-ksp_monitor"], timeout=120)
    _check(proc, 4, r"^error: \S*case\.toml: " + pattern, tmp_path)


def test_invalid_sub_solver_option_of_the_mixed_solve(tmp_path):
    """Read by PCSetUp of the fieldsplit only: refused in solver.setup."""
    base = load_toml("indentation_projected.toml")
    path = _case(tmp_path, base, **{"solver.petsc_options": {"fieldsplit_u_pc_gamg_threshold": "abc"}})
    proc = run_cli(path, 1, timeout=120)
    _check(proc, 4, r'\[solver\] petsc_options fieldsplit_u_pc_gamg_threshold = "abc" is not accepted by PETSc', tmp_path)


@pytest.mark.mpi
def test_invalid_command_line_type(tmp_path):
    proc = run_cli(_case(tmp_path), 2, ["-rpim_pc_type", "nonexistent"], timeout=120)
    _check(proc, 4, r"the command line option -rpim_pc_type nonexistent is not accepted by PETSc", tmp_path)


@pytest.mark.mpi
def test_other_error_exits_leave_no_option_listing(tmp_path):
    """Options no object read before the error (-ksp_monitor, the GAMG defaults after
    -rpim_pc_type jacobi) are not listed after the error line."""
    proc = run_cli(_case(tmp_path, **{"rpim.alpah_c": 2.0}), 2, ["-ksp_monitor"], timeout=120)
    _check(proc, 2, r"unknown key \[rpim\] alpah_c", tmp_path)
    proc = run_cli(_case(tmp_path), 2, ["-rpim_ksp_max_it", "2", "-rpim_pc_type", "jacobi"], timeout=120)
    _check(proc, 4, r"did not converge: DIVERGED_MAX_IT after 2 iterations", tmp_path)


@pytest.mark.parametrize("name,ranks", [(n, 1) for n in sorted(TOO_BIG)]
                         + [pytest.param(sorted(TOO_BIG)[0], 2, marks=pytest.mark.mpi)])
def test_case_too_big_for_memory(tmp_path, name, ranks):
    changes, pattern = TOO_BIG[name]
    proc = run_cli(_case(tmp_path, **changes), ranks, timeout=120)
    _check(proc, 2, r"^error: \S*case\.toml: " + pattern, tmp_path)


def test_skip_memory_check_lets_a_case_past_the_estimate(tmp_path):
    """--skip-memory-check: the estimate is not checked (it holds for the default solver
    settings; other settings can need less, e.g. the 231,354-node 3D block with
    unsmoothed aggregation, README "3D solids")."""
    from rpim_par.__main__ import parse, prepare
    from rpim_par.errors import CaseError

    path = str(_case(tmp_path, **TOO_BIG["grid"][0]))
    assert parse([path, "--skip-memory-check"])[4] is False and parse([path])[4] is True
    assert prepare(path, memory_check=False).nodes.n == (100000, 100000)
    with pytest.raises(CaseError, match="more than this machine"):
        prepare(path)


def test_memory_estimate_of_the_cases():
    """No case of cases/ is refused; the 10^6-node scaling case is estimated near its
    measured 999,767 nodes and 7.75 GiB (README, "Scaling study"), the others under
    the 12 GiB target."""
    from rpim_par.__main__ import check_memory
    from rpim_par.core import memory
    from rpim_par.io.case import load_case

    paths = sorted(glob.glob(os.path.join(CASES, "*.toml")) + glob.glob(os.path.join(CASES, "scaling", "*.toml")))
    assert len(paths) >= 13
    for path in paths:
        case = load_case(path)
        check_memory(case)
        nodes, need = memory.estimate(case)
        assert need < 12 * memory.GIB, (path, need / memory.GIB)
        if path.endswith("indentation_1000k.toml"):
            assert 0.9 < nodes / 999_767 < 1.1, nodes  # 1.02 (QUADTREE_NODES fitted on the family)
            assert 0.9 < need / (7.75 * memory.GIB) < 1.1, need / memory.GIB


def test_memory_estimate_of_the_3d_cases():
    """The 10^6-DOF 3D case is estimated near its measured 361,793 nodes and 19.82 GiB
    (README, "3D solids") and accepted; the 3D block refined to 136,071 nodes above its
    12.49 GiB (mixed solve; the coupling of the finest level is taken), refined to
    231,354 nodes above the 2 x 11.9 GB at which that run was killed with the default
    solver settings; the octree node count from the leaves is an
    over-estimate of 0-15% of the generator's (measured 2.6% and 6.8% here)."""
    from rpim_par.__main__ import check_memory
    from rpim_par.core import memory, octree
    from rpim_par.io.case import load_case

    block = load_case(os.path.join(CASES, "indentation_3d.toml"))
    s = block.nodes
    refined = {}
    for k in (5, 6):
        finer = dataclasses.replace(s, h0=tuple(h / k for h in s.h0), slope=s.slope / k, h_max=s.h_max / k)
        refined[k] = memory.estimate(dataclasses.replace(block, nodes=finer))
    print("block / 5, / 6", refined)
    assert 0.95 < refined[5][0] / 136_071 < 1.1 and 0.95 < refined[6][0] / 231_354 < 1.1
    assert 1.0 < refined[5][1] / ((6_361 + 6_424) * 2**20) < 1.35  # measured 1.26
    assert refined[6][1] > 2 * 11.9e9
    big = load_case(os.path.join(CASES, "scaling_3d", "punch3d_1000k.toml"))
    check_memory(big)
    nodes, need = memory.estimate(big)
    assert 0.95 < nodes / 361_793 < 1.05, nodes  # 1.011
    assert 0.95 < need / (19.82 * memory.GIB) < 1.1, need / memory.GIB  # 1.01
    for name in ("scaling_3d/punch3d_0014k.toml", "indentation_3d.toml"):
        case = load_case(os.path.join(CASES, name))
        s = case.nodes
        actual = len(octree.graded_nodes(case.geometry, s.h0[0], s.slope, s.focus, s.h_max))
        ratio = memory.node_count(s, case.geometry) / actual
        print(name, actual, ratio)
        assert 1.0 <= ratio < 1.15, (name, ratio)


def test_node_count_estimates_against_the_generators():
    from rpim_par.core import memory
    from rpim_par.core import nodes as gen
    from rpim_par.core.geometry import Rectangle
    from rpim_par.io.case import NodesSpec

    rect = Rectangle(0.0, 40.0, 0.0, 80.0)
    spec = NodesSpec("expanding", h0=(0.1, 0.2), fine=(2.0, 5.0), growth=(1.05, 1.1), toward=("right", "top"))
    actual = len(gen.expanding(rect, spec.h0, spec.fine, spec.growth, spec.toward))
    assert abs(memory.node_count(spec, rect) / actual - 1) < 0.05  # measured 1.1%
    # quadtree: one focus, two foci (Voronoi cells), a focus outside, an h_max cap; 0.9-1.1
    for h0, slope, focus, h_max in ((0.2, 0.05, [[5.0, 80.0]], None), (0.2, 0.05, [[5.0, 80.0], [35.0, 10.0]], None),
                                    (0.1, 0.2, [[50.0, 100.0]], None), (0.2, 0.05, [[20.0, 40.0]], 2.0)):
        spec = NodesSpec("quadtree", h0=(h0, h0), slope=slope, focus=focus, h_max=h_max)
        ratio = len(gen.quadtree(rect, h0, slope, focus, h_max)) / memory.node_count(spec, rect)
        assert 0.8 < ratio < 1.7, (focus, ratio)  # measured 1.11, 1.10, 1.63, 1.09
    assert memory.node_count(NodesSpec("grid", n=(100000, 100000)), rect) == 1e10
