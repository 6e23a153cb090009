"""Malformed case files: one sentence naming the file and key on stderr, exit code 2
on every rank, no traceback, no hang, no output written."""

import os

import pytest

from helpers import load_toml, run_cli, variant, write_case

BASE = load_toml("cantilever.toml")


def _case(tmp_path, **changes):
    data = variant(BASE, **changes)
    data["output"] = {"directory": str(tmp_path / "out")}
    return write_case(tmp_path, data)


def _nodes_csv(tmp_path, rows):
    p = tmp_path / "nodes.csv"
    p.write_text("x,y\n" + "\n".join(f"{a},{b}" for a, b in rows) + "\n")
    return str(p)


BAD = {
    "misspelled key": ({"rpim.alpah_c": 2.0}, r"unknown key \[rpim\] alpah_c"),
    "wrong type": ({"material.E": "soft"}, r"\[material\] E must be a number"),
    "E not positive": ({"material.E": -1.0}, r"\[material\] E must be > 0"),
    "nu at 0.5": ({"material.nu": 0.5}, r"\[material\] nu must lie in \(-1, 0.5\)"),
    "empty node set": ({"sets.clamped": {"x": 50.0}}, r"\[sets.clamped\] selects no node"),
    "missing node file": ({"nodes": {"generator": "file", "file": "nowhere.csv"}}, r"\[nodes\] file 'nowhere.csv' not found"),
    "support too small": ({"rpim.n_support": 2}, r"\[rpim\] n_support = 2 cannot hold"),
    "missing table": ({"geometry": None}, r"missing required key geometry"),
    "unknown set": ({"displacement": [{"set": "wall", "exact": True}]}, r"set 'wall' is not a node set"),
    "bad choice": ({"model": "plane_stres"}, r"model must be one of"),
    "bad list length": ({"nodes.n": [41]}, r"\[nodes\] n must have 2 entries"),
    "condensed bulk negative": ({"model": "plane_strain", "formulation": {"type": "projected", "solve": "mixed",
                                 "condensed_bulk": -1.0}}, r"\[formulation\] condensed_bulk must be >= 0"),
    "contact in a linear case": ({"contact": {"set": "clamped", "radius": 5.0, "face_y": 0.0, "travel": -1.0}},
                                 r"\[contact\] needs \[material\] law"),
    "contact edge wider than the punch": (
        {"model": "axisymmetric", "material.law": "neo_hookean", "exact": None, "traction": None,
         "displacement": [{"set": "clamped", "ux": 0.0, "uy": 0.0}], "contact": {"set": "clamped", "radius": 5.0, "face_y": 0.0, "travel": -1.0, "edge_radius": 5.0}},
        r"\[contact\] edge_radius must lie in \[0, radius\)"),
}


def _check(proc, pattern, tmp_path):
    import re

    assert proc.returncode == 2, (proc.returncode, proc.stderr)
    assert "Traceback" not in proc.stderr
    lines = [l for l in proc.stderr.splitlines() if l.strip()]
    assert len(lines) == 1, proc.stderr  # one sentence, printed once (by rank 0)
    assert lines[0].startswith("error: ")
    assert re.search(pattern, lines[0]), lines[0]
    assert not os.path.exists(tmp_path / "out")


@pytest.mark.parametrize("name", sorted(BAD))
def test_bad_case_one_rank(tmp_path, name):
    changes, pattern = BAD[name]
    path = _case(tmp_path, **changes)
    proc = run_cli(path, 1, timeout=60)
    _check(proc, pattern, tmp_path)
    assert "case.toml" in proc.stderr


@pytest.mark.mpi
@pytest.mark.parametrize("name", ["misspelled key", "nu at 0.5", "empty node set", "missing node file"])
def test_bad_case_two_ranks(tmp_path, name):
    changes, pattern = BAD[name]
    proc = run_cli(_case(tmp_path, **changes), 2, timeout=60)
    _check(proc, pattern, tmp_path)


@pytest.mark.mpi
def test_coincident_nodes_two_ranks(tmp_path):
    csv = _nodes_csv(tmp_path, [(x * 4.0, y * 3.0 - 6.0) for x in range(13) for y in range(5)] + [(4.0, -3.0)])
    path = _case(tmp_path, nodes={"generator": "file", "file": csv}, **{"quadrature.cells": [12, 4]})
    proc = run_cli(path, 2, timeout=60)
    _check(proc, r"\[nodes\] nodes \d+ and \d+ coincide at \(4, -3\)", tmp_path)


def _nodes_hdf5(tmp_path, rows, name="nodes.h5"):
    import h5py
    import numpy as np

    p = tmp_path / name
    with h5py.File(p, "w") as f:
        f["nodes"] = np.asarray(rows, dtype=float)
    return str(p)


def test_coincident_nodes_of_an_hdf5_file_read_in_parts(tmp_path):
    """Each of 3 ranks reads its rows of an HDF5 node file; the coincident pair (rows 6
    and 65, read by ranks 0 and 2) is found among the nodes they hold."""
    rows = [(x * 4.0, y * 3.0 - 6.0) for x in range(13) for y in range(5)] + [(4.0, -3.0)]
    path = _case(tmp_path, nodes={"generator": "file", "file": _nodes_hdf5(tmp_path, rows)},
                 **{"quadrature.cells": [12, 4]})
    _check(run_cli(path, 3, timeout=60), r"\[nodes\] nodes 6 and 65 coincide at \(4, -3\)", tmp_path)


def test_a_short_hdf5_node_dataset(tmp_path):
    path = _case(tmp_path, nodes={"generator": "file", "file": _nodes_hdf5(tmp_path, [(0.0, 0.0), (1.0, 0.0)])})
    _check(run_cli(path, 2, timeout=60), r"\[nodes\] must give at least 3 points", tmp_path)


def test_invalid_toml(tmp_path):
    p = tmp_path / "case.toml"
    p.write_text("name = 'x'\n[geometry\n")
    _check(run_cli(str(p), 1, timeout=60), r"case.toml: not valid TOML", tmp_path)


def test_missing_case_file(tmp_path):
    _check(run_cli(str(tmp_path / "absent.toml"), 1, timeout=60), r"absent.toml: case file not found", tmp_path)


def test_help():
    proc = run_cli("--help", 1, timeout=60)
    assert proc.returncode == 0 and "usage: python -m rpim_par CASE.toml" in proc.stdout


def test_xdmf_without_hdf5(tmp_path):
    data = variant(BASE)
    data["output"] = {"directory": str(tmp_path / "out"), "hdf5": False, "xdmf": True}
    proc = run_cli(write_case(tmp_path, data), 1, timeout=60)
    _check(proc, r"case\.toml: \[output\] xdmf = true needs hdf5 = true", tmp_path)


@pytest.mark.mpi
def test_a_bad_row_of_a_csv_node_file_read_in_parts(tmp_path):
    """The bad row lies in rank 1's share of the rows: the sentence names its line
    in the file, on every rank."""
    rows = [f"{x * 4.0},{y * 3.0 - 6.0}" for x in range(13) for y in range(5)]
    rows[50] = "4.0,abc"
    p = tmp_path / "nodes.csv"
    p.write_text("x,y\n" + "\n".join(rows) + "\n")
    path = _case(tmp_path, nodes={"generator": "file", "file": str(p)}, **{"quadrature.cells": [12, 4]})
    proc = run_cli(path, 2, timeout=60)
    _check(proc, r"\[nodes\] file '.*nodes\.csv' could not be read \(line 52: '4\.0,abc' is not 2 numbers\)",
           tmp_path)
