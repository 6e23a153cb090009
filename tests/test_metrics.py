"""The --metrics JSON that postprocess/scaling.py reads: present, consistent with the
HDF5 results, and a bad path refused before anything runs."""

import json
import os

import pytest
from helpers import CASES, read_results, run_cli


@pytest.mark.mpi
def test_metrics_file_matches_the_run(tmp_path):
    path = tmp_path / "m.json"
    proc = run_cli(os.path.join(CASES, "cantilever.toml"), 2,  # GAMG: a solve model of several levels
                   ["--output", str(tmp_path), "--quiet", "--metrics", str(path), "-rpim_pc_type", "gamg"])
    assert proc.returncode == 0, proc.stderr
    m = json.loads(path.read_text())
    _, attrs = read_results(tmp_path / "cantilever.h5")
    assert m["n_ranks"] == 2 and m["n_nodes"] == attrs["n_nodes"] == 697
    assert m["nonzeros"] == attrs["nonzeros"] and m["iterations"] == attrs["iterations"]
    # smoothed cells: every cell has >= 4 edge points (2 per side), so more evaluations than cells
    assert m["n_evaluation_points"] > m["n_quadrature_points"] == attrs["n_quadrature_points"]
    assert len(m["peak_rss_mb"]) == 2 and all(50 < x < 4000 for x in m["peak_rss_mb"])
    assert m["matvec"]["bytes"] == 12 * m["nonzeros"] + 20 * m["n_dofs"]
    assert m["matvec"]["gbytes_per_second"] > 0
    levels = m["solve_model"]["levels"]
    assert levels[0] == {"rows": m["n_dofs"], "nonzeros": m["nonzeros"]} and len(levels) >= 2
    assert m["solve_model"]["bytes_per_iteration"] > 3 * m["matvec"]["bytes"]  # V-cycle > 3 fine MatMults
    assert set(m["timings"]) >= {"shape_functions", "assembly", "solver_setup", "solve"}
    assert m["wall_seconds"] >= sum(m["timings"].values())
    # what each rank holds: its own nodes and units add up, a few ghost nodes, its share of the matrix
    held = m["holdings"]
    assert sum(h["owned_nodes"] for h in held) == 697 and all(0 < h["ghost_nodes"] < 200 for h in held)
    assert sum(h["integration_units"] for h in held) == m["n_quadrature_points"]
    # after the partition stage no whole-node array: its own nodes (case number 8 B and
    # coordinates 16 B each, and the positions of its set members), not all 697
    owned_bytes = "owned nodes (case numbers, points, set members)"
    assert all(not any("all" in name for name in h["bytes"]) for h in held)
    assert all(24 * h["owned_nodes"] <= h["bytes"][owned_bytes] < 32 * h["owned_nodes"] for h in held)
    # the nodes its supports can reach: its own and some of the other rank's, at most all
    assert all(h["owned_nodes"] < h["support_nodes"] <= 697 for h in held)
    # in the partition stage: its own nodes and the others' in the cells around its region
    assert all(h["support_nodes"] <= h["held_nodes"] <= 697 and h["ghost_rings"] >= 1 for h in held)
    assert sum(h["bytes"]["matrix"] for h in held) >= 12 * m["nonzeros"]
    assert all(len(v) == 2 and 0 < min(v) for v in m["resident_after_stage_mb"].values())
    # the pages shared with the other processes (libraries): part of each rank's peak
    assert len(m["shared_mb"]) == 2 and all(10 < s < p for s, p in zip(m["shared_mb"], m["peak_rss_mb"]))
    assert m["heap"] == "compact (mmap threshold 1 MB, trim threshold 32 MB)"  # the command line's default


@pytest.mark.parametrize("variable,value,heap", [("RPIM_PAR_HEAP", "glibc", "glibc's defaults (RPIM_PAR_HEAP=glibc)"),
                                                 ("MALLOC_MMAP_THRESHOLD_", "4194304",
                                                  "the environment's (MALLOC_MMAP_THRESHOLD_)")])
def test_metrics_name_the_heap_settings_a_user_chose(tmp_path, monkeypatch, variable, value, heap):
    monkeypatch.setenv(variable, value)
    path = tmp_path / "m.json"
    proc = run_cli(os.path.join(CASES, "cantilever.toml"), 1, ["--output", str(tmp_path), "--quiet", "--metrics",
                                                                str(path)])
    assert proc.returncode == 0, proc.stderr
    assert json.loads(path.read_text())["heap"] == heap


def test_metrics_in_a_missing_directory_is_refused(tmp_path):
    proc = run_cli(os.path.join(CASES, "cantilever.toml"), 1,
                   ["--output", str(tmp_path / "out"), "--metrics", str(tmp_path / "no" / "m.json")])
    assert proc.returncode == 2
    assert "does not exist" in proc.stderr and "Traceback" not in proc.stderr
    assert not (tmp_path / "out").exists()


@pytest.mark.mpi
def test_smallest_scaling_case_keeps_gamg_effective(tmp_path):
    """The scaling family's CG + GAMG iterations stay low (measured 31 at 12,505 nodes
    and at 999,767 with the drop threshold 0.02; 27 and 31 with 0.05; 24 and 28 with the
    squared graph on the aggressive level): they rise to hundreds if GAMG loses the radial modes of the
    axisymmetric near-nullspace (175 here with the axial translation only; checked
    by mutation) or the aggressive-coarsening/Chebyshev defaults."""
    path = tmp_path / "m.json"
    proc = run_cli(os.path.join(CASES, "scaling", "indentation_0012k.toml"), 2,
                   ["--output", str(tmp_path), "--quiet", "--metrics", str(path)])
    assert proc.returncode == 0, proc.stderr
    m = json.loads(path.read_text())
    assert m["n_nodes"] == 12505 and m["converged_reason"] == "CONVERGED_RTOL"
    assert m["iterations"] <= 40
    force = -m["reactions"]["contact"][1]
    assert abs(force - 0.782) < 0.01  # 0.7817 at 10^6 nodes (nu = 0.3, sticking punch)


def _scaling_tool():
    """postprocess/scaling.py as a module (it is a script, not part of the package)."""
    import importlib.util

    path = os.path.join(os.path.dirname(CASES), "postprocess", "scaling.py")
    spec = importlib.util.spec_from_file_location("scaling_tool", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _memory_run(ranks, peaks, ghosts=0):
    return {"status": "ok", "case_file": "cases/x.toml", "case": "x", "ranks": ranks, "n_nodes": 1000,
            "peak_rss_mb": peaks, "holdings": [{"ghost_nodes": ghosts}] * ranks}


def test_memory_targets_less_the_per_process_baseline():
    """The scaling tool's issue-#14 rows on the memory that grows with the problem:
    peaks of b + d / R per rank are the ideal (1.00x, pass) however large the fixed b;
    one rank holding d / 2 more fails both rows; the baseline is (R p_R - p_1) / (R - 1)."""
    tool = _scaling_tool()
    b, d, R = 250.0, 800.0, 8
    one = _memory_run(1, [b + d])
    ideal = _memory_run(R, [b + d / R] * R)
    baseline = {"status": "ok", "case_file": "cases/small.toml", "ranks": R, "baseline_mb": b}
    rows = {r[0]: r for r in tool.memory_targets([one, ideal], baseline)}
    total = next(r for t, r in rows.items() if "less the per-process baseline) total" in t)
    per_rank = next(r for t, r in rows.items() if "less the per-process baseline) per-rank" in t)
    assert total[1].startswith("1.00x") and total[2] == "pass" and per_rank[2] == "pass"
    as_written = next(r for t, r in rows.items() if t.startswith("(#14) total peak"))
    assert as_written[2] == "FAIL"  # (8 b + d) / (b + d) = 2.71x: the fixed part counted 8 times
    heavy = _memory_run(R, [b + d / R + d / 2] + [b + d / R] * (R - 1))
    rows = {r[0]: r for r in tool.memory_targets([one, heavy], baseline)}
    assert [r[2] for t, r in rows.items() if "less the per-process baseline" in t] == ["FAIL", "FAIL"]
    assert len(tool.memory_targets([one, ideal])) == 3  # without a baseline: the rows as written only


def test_per_process_baseline_from_two_runs(monkeypatch):
    """measure_baseline's fit peak = b + d / R: from a small case's 1-rank peak and its
    R-rank peaks it recovers b."""
    tool = _scaling_tool()
    b, d, R = 264.0, 63.0, 8
    runs = {1: _memory_run(1, [b + d]), R: _memory_run(R, [b + d / R] * R)}
    monkeypatch.setattr(tool, "run_case", lambda args, case, ranks, env=None: runs[ranks])

    class Args:
        baseline = "cases/small.toml"

    record = tool.measure_baseline(Args(), R)
    assert record["status"] == "ok" and abs(record["baseline_mb"] - b) < 1e-9
