"""3D solid (model = "solid"): the linear patch test on hexahedral smoothing cells and
consistent Gauss points, pure bending of a bar against its exact solution with a
convergence rate, 1 vs 2 ranks, and the case-file checks of 3D keys.

Measured (jittered nodes, linear basis, MQ a_c 2, q 1.03; patch tests nearest 20 nodes,
the bar the 3D default, nearest 16):
  patch test, 7 x 4 x 5 nodes, tractions on all six faces, 6 DOFs fixed:
    smoothed (2x2x2 sub-cells, 2x2 face points) 3.2e-13 / 6.3e-13 (displacement / stress),
    consistent Gauss 2x2x2                       4.7e-13 / 8.6e-13,
    plain Gauss 4x4x4                            5.8e-2  / 4.9e-1 (it cannot pass: README "Integration");
  bent bar 4 x 1 x 1 (consistent Gauss, one cell per spacing), displacement errors
    7.8e-3 / 2.4e-3 / 1.0e-3 at 13x4x4 / 25x7x7 / 49x13x13 nodes.
"""

import numpy as np
import pytest

from helpers import read_results, run_cli, run_in_process, variant, write_case

U = {"ux": [0.1, 0.01, 0.02, -0.03], "uy": [-0.2, 0.015, -0.01, 0.005], "uz": [0.05, -0.02, 0.03, 0.01]}


def _linear(c, x, y, z):
    return c[0] + c[1] * x + c[2] * y + c[3] * z


PATCH = {
    "name": "patch3d",
    "model": "solid",
    "geometry": {"type": "box", "x": [0.0, 2.0], "y": [0.0, 1.0], "z": [0.0, 1.5]},
    "nodes": {"generator": "jittered", "n": [7, 4, 5], "jitter": 0.3, "seed": 2},
    "material": {"E": 1000.0, "nu": 0.3},
    "rpim": {"support": "nearest", "n_support": 20},
    "quadrature": {"cells": [4, 2, 3], "scheme": "smoothed", "subcells": 2, "edge_order": 2},
    # three corners remove the six rigid-body modes; tractions on every face
    "sets": {"a": {"x": 0.0, "y": 0.0, "z": 0.0}, "b": {"x": 2.0, "y": 0.0, "z": 0.0},
             "c": {"x": 0.0, "y": 1.0, "z": 0.0}},
    "exact": {"type": "linear", **U},
    "displacement": [{"set": "a", "exact": True},
                     {"set": "b", "uy": _linear(U["uy"], 2, 0, 0), "uz": _linear(U["uz"], 2, 0, 0)},
                     {"set": "c", "uz": _linear(U["uz"], 0, 1, 0)}],
    "traction": [{"side": s, "exact": True} for s in ("left", "right", "front", "back", "bottom", "top")],
    "solver": {"rtol": 1e-14},
    "output": {"vtk": False},
}

BAR = {
    "name": "bar3d",
    "model": "solid",
    "geometry": {"type": "box", "x": [0.0, 4.0], "y": [-0.5, 0.5], "z": [-0.5, 0.5]},
    "nodes": {"generator": "jittered", "n": [13, 4, 4], "jitter": 0.2, "seed": 1},
    "material": {"E": 1000.0, "nu": 0.3},
    "rpim": {},  # the 3D default: nearest 16
    "quadrature": {"cells": [12, 3, 3], "scheme": "consistent_gauss", "order": 2, "subcells": 1},
    "sets": {"clamped": {"side": "left"}},
    "exact": {"type": "bending", "curvature": 0.01},
    "displacement": [{"set": "clamped", "exact": True}],
    "traction": [{"side": "right", "exact": True}],
    "output": {"vtk": False, "probes": [[4.0, 0.0, 0.0]]},
}


@pytest.mark.parametrize("quadrature", [
    {"scheme": "smoothed", "subcells": 2, "edge_order": 2},
    {"scheme": "smoothed", "subcells": 2, "edge_order": 1},
    {"scheme": "consistent_gauss", "order": 2, "subcells": 1},
])
def test_3d_patch_test_is_exact(tmp_path, quadrature):
    data = variant(PATCH, quadrature={"cells": [4, 2, 3], **quadrature})
    res = run_in_process(write_case(tmp_path, data), tmp_path / "out")
    print("3D patch", quadrature, res["error_displacement"], res["error_stress"])
    assert res["error_displacement"] < 1e-10
    assert res["error_stress"] < 1e-10
    for reaction in res["reactions"].values():  # self-equilibrated tractions
        assert np.all(np.abs(reaction) < 1e-9)


@pytest.mark.parametrize("quadrature", [
    {"scheme": "smoothed", "refine_to": 0.5, "edge_order": 2},
    {"scheme": "consistent_gauss", "refine_to": 1.0, "order": 2},
])
def test_3d_patch_test_on_octree_nodes_and_refined_cells(tmp_path, quadrature):
    """Octree-graded nodes toward a corner and octree smoothing cells refined to the
    local spacing: faces cut where the cell across is finer, so the patch test still
    holds exactly across levels (measured 1.5e-12 / 4.4e-12 in displacement)."""
    data = variant(PATCH, nodes={"generator": "octree", "h0": 0.15, "slope": 0.4, "focus": [[0.0, 0.0, 1.5]]},
                   quadrature={"cells": [4, 2, 3], **quadrature})
    res = run_in_process(write_case(tmp_path, data), tmp_path / "out")
    print("3D octree patch", quadrature, res["n_nodes"], res["error_displacement"], res["error_stress"])
    assert res["n_nodes"] == 268
    assert res["error_displacement"] < 1e-10
    assert res["error_stress"] < 1e-10


def test_3d_plain_gauss_misses_the_patch_test(tmp_path):
    """The paper's scheme in 3D: the same integration-constraint miss as in 2D."""
    data = variant(PATCH, quadrature={"cells": [4, 2, 3], "scheme": "gauss", "order": 4})
    res = run_in_process(write_case(tmp_path, data), tmp_path / "out")
    assert res["error_displacement"] > 1e-3  # measured 5.8e-2


def test_bent_bar_converges(tmp_path):
    """Pure bending (a quadratic field) on refined jittered nodes: error falls at a
    rate >= 1.5 in h (measured 1.61 from 13x4x4 to 25x7x7 nodes); tip deflection
    k L^2 / 2 = 0.08 and a moment-only clamped end (zero net force)."""
    errors = []
    for k in (3, 6):
        data = variant(BAR, **{"nodes.n": [4 * k + 1, k + 1, k + 1], "quadrature.cells": [4 * k, k, k]})
        res = run_in_process(write_case(tmp_path, data, f"bar{k}.toml"), tmp_path / f"out{k}")
        errors.append(res["error_displacement"])
        tip = res["probe_displacement"][0]
        print("bent bar", k, res["error_displacement"], res["error_stress"], tip)
        assert abs(tip[1] - 0.08) < 0.02 * 0.08
        assert np.all(np.abs(res["reactions"]["clamped"]) < 1e-6)
    rate = np.log2(errors[0] / errors[1])
    print("bent bar rate", rate)
    assert errors[1] < 1.5e-3  # measured 1.06e-3
    assert rate > 1.5


def test_3d_one_and_two_ranks_agree(tmp_path):
    path = write_case(tmp_path, variant(BAR, **{"output.vtk": True, "output.mirror": ["front", "bottom"]}))
    out = {}
    for n in (1, 2):
        proc = run_cli(path, n, ["--output", str(tmp_path / f"o{n}")])
        assert proc.returncode == 0, proc.stderr
        out[n] = read_results(tmp_path / f"o{n}" / "bar3d.h5")
    (u1, a1), (u2, a2) = out[1], out[2]
    assert u1.shape[1] == 3
    assert np.max(np.abs(u1 - u2)) < 1e-8 * np.max(np.abs(u1))
    assert abs(a1["error_displacement"] - a2["error_displacement"]) < 1e-8
    vtu = (tmp_path / "o2" / "bar3d.vtu").read_text()
    full = (tmp_path / "o2" / "bar3d_full.vtu").read_text()  # the bar reflected across two planes: 4 copies
    assert f'NumberOfPoints="{len(u1)}"' in vtu and f'NumberOfPoints="{4 * len(u1)}"' in full


def test_3d_projected_mixed_formulation_does_not_lock(tmp_path):
    """Nu sweep on the bent bar (13 x 4 x 4 nodes): the projected formulation, solved
    mixed (FGMRES + fieldsplit), keeps its error flat up to nu = 0.49999 and its
    iterations bounded; the displacement-only one locks.  Measured: mixed 1.18e-2 at
    nu = 0.3, 4.96e-3 at 0.49999 (58 iterations); displacement-only 0.165 at 0.4999."""
    def run(nu, formulation):
        data = variant(BAR, **{"material.nu": nu, "formulation": formulation})
        return run_in_process(write_case(tmp_path, data, f"b{nu}{formulation['type']}.toml"), tmp_path / "o")

    mixed = {"type": "projected", "solve": "mixed"}
    base, stiff = run(0.3, mixed), run(0.49999, mixed)
    print("3D locking, mixed", base["error_displacement"], stiff["error_displacement"], stiff["iterations"])
    assert stiff["error_displacement"] < 1.1 * base["error_displacement"]
    assert stiff["error_stress"] < 1.1 * base["error_stress"]
    assert stiff["iterations"] < 120
    locked = run(0.4999, {"type": "displacement"})
    print("3D locking, displacement-only at 0.4999", locked["error_displacement"])
    assert locked["error_displacement"] > 10 * stiff["error_displacement"]


def _punch_3d(L=50.0, h0=1.0, slope=0.15, h_max=5.0):
    """The frictionless flat punch (a = 5 mm, 10 mm, nu = 0.3) on a quarter box L x L x L
    (the full box 2L x 2L x L), bonded base, symmetry planes x = 0 and y = 0."""
    arc = [[5.0 * np.cos(t), 5.0 * np.sin(t), L] for t in np.linspace(0.0, np.pi / 2, 9)]
    return {
        "name": "punch3d", "model": "solid",
        "geometry": {"type": "box", "x": [0.0, L], "y": [0.0, L], "z": [0.0, L]},
        "nodes": {"generator": "octree", "h0": h0, "slope": slope, "h_max": h_max, "focus": arc},
        "material": {"E": 6.96e-3, "nu": 0.3},
        "rpim": {"support": "nearest", "n_support": 16},
        "quadrature": {"cells": [10, 10, 10], "scheme": "consistent_gauss", "order": 2, "refine_to": 1.0},
        "sets": {"bottom": {"side": "bottom"}, "sx": {"side": "left"}, "sy": {"side": "front"},
                 "contact": {"z": L, "r_max": 5.0}},
        "displacement": [{"set": "bottom", "ux": 0.0, "uy": 0.0, "uz": 0.0}, {"set": "sx", "ux": 0.0},
                         {"set": "sy", "uy": 0.0}, {"set": "contact", "uz": -10.0}],
        "solver": {"rtol": 1e-8},
        "output": {"vtk": False, "symmetry_factor": 4.0},
    }


def test_3d_flat_punch_matches_the_axisymmetric_cylinder(tmp_path):
    """The 3D code against the axisymmetric one on the same indentation: the flat punch
    of tests/test_flat_punch.py on a square block (half-width L = 50 = 10 a, depth
    50) against the cylinder R = L, H = L (cases/flat_punch.toml resized).  The square
    contains the circle, so the block is slightly stiffer; measured: 3D 0.8120 N
    (4,723 nodes) / 0.8231 N (19,905 nodes, h0 = 0.5, slope 0.1, h_max 2.5), against
    0.8168 N for the R = 50 cylinder and 0.8315 N for the equal-area R = 56.4 one
    (3,388-3,672-node 2D runs); CG + GAMG 34 iterations (W-cycles; 39 with V-cycles,
    28-29 with smoothed aggregation).  Sneddon's half-space 0.7648 N lies below both by the finite-size
    allowance of tests/test_flat_punch.py (+6.8% at L = 50)."""
    from helpers import load_toml

    res = run_in_process(write_case(tmp_path, _punch_3d()), tmp_path / "o3")
    force_3d = -res["reactions_full"]["contact"][2]
    axi = variant(load_toml("flat_punch.toml"), **{
        "geometry.x": [0.0, 50.0], "geometry.y": [0.0, 50.0], "sets.contact.y": 50.0,
        "nodes.focus": [[5.0, 50.0]], "output.vtk": False})
    force_axi = -run_in_process(write_case(tmp_path, axi, "axi.toml"), tmp_path / "o2")["reactions"]["contact"][1]
    print("3D flat punch", force_3d, "axisymmetric", force_axi, "iterations", res["iterations"])
    assert abs(force_3d - force_axi) < 0.03 * force_axi  # measured -0.6%
    assert res["iterations"] < 50  # measured 34 (unsmoothed aggregation, W-cycles; 39 with V)


def test_the_3d_block_case_runs_and_reports_the_full_block(tmp_path):
    """cases/indentation_3d.toml (the quarter block, nu = 0.4999, mixed) on 2 ranks:
    the full block's force (4 x the quarter's) is printed and stored, the whole block
    is written as a VTU.  The force is a regression value of this coarse node set
    (measured 0.8992 N, 389 FGMRES iterations; 0.9022 N with cKDTree's own ties at the
    16th node, core/support.py; finer levels: README "3D solids")."""
    import os

    from helpers import CASES

    proc = run_cli(os.path.join(CASES, "indentation_3d.toml"), 2, ["--output", str(tmp_path)])
    assert proc.returncode == 0, proc.stderr
    assert "reaction forces of the full body (4 x the model's, N)" in proc.stdout
    _, attrs = read_results(tmp_path / "indentation_3d.h5")
    assert np.allclose(attrs["reaction_full_contact"], 4.0 * attrs["reaction_contact"])
    force = -attrs["reaction_full_contact"][2]
    print("3D block force", force, attrs["iterations"])
    assert abs(force - 0.8992) < 0.01 * 0.8992
    assert attrs["iterations"] < 600
    assert (tmp_path / "indentation_3d_full.vtu").exists()


@pytest.mark.parametrize("change,message", [
    ({"geometry": {"type": "rectangle", "x": [0.0, 4.0], "y": [0.0, 1.0], "z": [0.0, 1.0]}},
     r"type = 'rectangle' does not fit a 3D model"),
    ({"nodes.n": [13, 4]}, r"\[nodes\] n must have 3 entries"),
    ({"nodes": {"generator": "quadtree", "h0": 0.1, "slope": 0.1, "focus": [[0.0, 0.0]]}},
     r"generator 'quadtree' is 2D only"),
    ({"nodes": {"generator": "octree", "h0": 0.1, "slope": 0.1, "focus": [[0.0, 0.0]]}},
     r"\[nodes\] focus must have 3 entries"),
    ({"formulation": {"type": "projected", "cells": [2, 2]}}, r"\[formulation\] cells must have 3 entries"),
    ({"traction": [{"side": "right", "value": [1.0, 0.0]}]}, r"value must have 3 entries"),
])
def test_3d_case_errors(tmp_path, change, message):
    import re

    data = variant(BAR, **change)
    data["output"] = {"directory": str(tmp_path / "out")}
    proc = run_cli(write_case(tmp_path, data))
    assert proc.returncode == 2, proc.stderr
    assert "Traceback" not in proc.stderr
    assert re.search(message, proc.stderr), proc.stderr


def test_2d_case_rejects_3d_keys(tmp_path):
    from helpers import load_toml

    data = variant(load_toml("cantilever.toml"), **{"sets.clamped": {"side": "front"}})
    data["output"] = {"directory": str(tmp_path / "out")}
    proc = run_cli(write_case(tmp_path, data))
    assert proc.returncode == 2 and "[sets.clamped] side must be one of" in proc.stderr, proc.stderr


def test_octree_node_count_estimate():
    """core.memory counts an octree's nodes from its leaves (the corners are not made):
    within 0.9-1.35x of the generated count (measured 1.01 / 1.21 at 1,622 / 10,174
    nodes; 1.32 at 71,403), and a 3D grid as nx ny nz."""
    from rpim_par.core import memory, octree
    from rpim_par.core.geometry import Box
    from rpim_par.io.case_spec import NodesSpec

    box = Box((0.0, 0.0, 0.0), (40.0, 35.0, 80.0))
    arc = [[5.0 * np.cos(t), 5.0 * np.sin(t), 80.0] for t in np.linspace(0.0, np.pi / 2, 9)]
    for c in (1.0, 0.5):
        spec = NodesSpec("octree", h0=(2.0 * c, 2.0 * c), slope=0.3 * c, focus=arc, h_max=5.0 * c)
        made = len(octree.graded_nodes(box, 2.0 * c, 0.3 * c, arc, 5.0 * c))
        ratio = memory.node_count(spec, box) / made
        print("octree estimate", made, ratio)
        assert 0.9 < ratio < 1.35
    assert memory.node_count(NodesSpec("grid", n=(3, 4, 5)), box) == 60


def test_octree_nodes_from_integer_keys_equal_those_from_every_corner():
    """octree.distinct_corners (one int64 lattice key per corner, only the kept corners
    formed) gives the nodes of the reference that forms every corner and rounds
    its coordinates (distinct_corner_rows), in the same order, bit for bit, on a
    graded tree of 7 levels and a tree whose cells are not cubes."""
    from rpim_par.core import octree
    from rpim_par.core.geometry import Box

    arc = [[5.0 * np.cos(t), 5.0 * np.sin(t), 80.0] for t in np.linspace(0.0, np.pi / 2, 9)]
    for box, h0, slope, h_max in ((Box((0.0, 0.0, 0.0), (40.0, 35.0, 80.0)), 0.5, 0.3, 5.0),
                                  (Box((-1.0, 2.0, 0.5), (2.0, 3.0, 4.0)), 0.1, 0.5, None)):
        leaves = octree.graded_leaves(box, h0, slope, arc if h_max else [[0.0, 2.5, 4.0]], h_max)
        assert len(leaves) >= 5 and len(leaves[0][0]) > 1
        fast, rows = octree.distinct_corners(box, leaves), octree.distinct_corner_rows(box, leaves)
        assert fast.shape == rows.shape and fast.tobytes() == rows.tobytes()


def test_tree_cells_equal_the_2d_quadtree_and_meet_the_divergence_identity():
    """core.octree.build_tree_cells in 2D makes the cells of the quadtree of
    core.smoothing (same centres, same edge pieces); in 3D, refined toward a corner,
    every cell's face rule integrates n and x n exactly (sum w n = 0, sum w x n^T / V
    = I: the divergence identity behind the patch test), and each face piece belongs
    to one cell (boundary) or two."""
    from rpim_par.core import octree, smoothing
    from rpim_par.core.geometry import Box, Rectangle

    def target(x):
        return 0.05 + 0.5 * np.linalg.norm(x, axis=1)

    rect = Rectangle(0.0, 2.0, 0.0, 1.0)
    tree, quad = octree.build_tree_cells(rect, (4, 2), 1, target), smoothing.build_cells(rect, (4, 2), 1, target)
    a, b = np.lexsort(quad.centres.T), np.lexsort(tree.centres.T)
    assert tree.ncells == quad.ncells == 29 and len(tree.seg_start) == len(quad.seg_start)
    assert np.allclose(quad.centres[a], tree.centres[b]) and np.allclose(quad.areas[a], tree.areas[b])
    cells = octree.build_tree_cells(Box((0.0, 0.0, 0.0), (2.0, 1.0, 1.0)), (2, 1, 1), 1, target)
    assert len(np.unique(cells.level)) > 2  # refined over several levels
    p, w = smoothing.segment_points(cells, np.arange(len(cells.seg_start)), 2)
    W, P, N, c = w[cells.inc_seg], p[cells.inc_seg], cells.inc_normal, cells.inc_cell
    flux = np.zeros((cells.ncells, 3))
    np.add.at(flux, c, W.sum(1)[:, None] * N)
    moment = np.zeros((cells.ncells, 3, 3))
    np.add.at(moment, c, np.einsum("ig,iga,ib->iab", W, P, N))
    assert np.abs(flux).max() < 1e-14
    assert np.abs(moment / cells.areas[:, None, None] - np.eye(3)).max() < 1e-12
    assert set(np.bincount(cells.inc_seg)) == {1, 2}
    assert np.isclose(cells.areas.sum(), 2.0)
