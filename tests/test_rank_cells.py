"""Each rank builds only its own smoothing cells (rank_integration, smoothing.Leaves):
the edges (3D: faces) a subset of the leaves gets are those of the same cells in the
whole tree, in the same relative order; and runs on 1, 3 and 4 ranks agree (refined
smoothing cells with volumetric cells, tractions on smoothing cells and on Gauss
points)."""

import h5py
import numpy as np
import pytest

from helpers import cli_runs, load_toml, read_results, variant, write_case

from rpim_par.core import octree, smoothing
from rpim_par.core.geometry import Box, Rectangle
from rpim_par.core.partition import make_partition


def _incidences(cells, c):
    """(segment starts, ends, normals) of cell c's edges, in the cell's order."""
    rows = cells.incidences(np.array([c]))
    seg = cells.inc_seg[rows]
    return cells.seg_start[seg], cells.seg_end[seg], cells.inc_normal[rows]


def _graded_target(focus):
    """A refinement target that grades the tree towards `focus` (so that cells of
    several levels meet, with hanging edges)."""
    return lambda centres: 0.05 + 0.3 * np.linalg.norm(centres - focus, axis=1)


@pytest.mark.parametrize("dim", [2, 3])
def test_own_cells_have_the_whole_trees_edges(dim):
    """Each of 3 ranks refines only the level-0 cells it needs (grid_cells_reaching):
    it finds the leaves it owns in the whole tree's order, and their edges are the
    whole tree's."""
    if dim == 2:
        box, grid = Rectangle(0.0, 2.0, 0.0, 1.0), (4, 2)
        target = _graded_target(np.array([0.7, 1.0]))
        tree_leaves, build = smoothing.quadtree_leaves, smoothing.build_cells
    else:
        box, grid = Box((0.0, 0.0, 0.0), (2.0, 1.0, 1.0)), (2, 1, 1)
        target = _graded_target(np.array([0.7, 1.0, 0.5]))
        tree_leaves, build = octree.tree_leaves, octree.build_tree_cells
    leaves = tree_leaves(box, grid, 1, target)
    whole = build(box, grid, leaves=leaves)
    assert len(np.unique(leaves.level)) >= 3  # several levels: hanging edges between ranks
    rng = np.random.default_rng(dim)
    nodes = np.asarray(box.lower) + rng.uniform(size=(400, dim)) * box.lengths
    part = make_partition(np.vstack([nodes, box.lower, box.upper]), 3)
    owner = part.curve.owner_of_points(leaves.centres)
    n_boundary = 0
    for rank in range(3):
        roots = part.curve.grid_cells_reaching(rank, np.asarray(box.lower, dtype=float), box.lengths / grid, grid)
        local = tree_leaves(box, grid, 1, target, roots)
        mine = np.flatnonzero(part.curve.owner_of_points(local.centres) == rank)
        own = np.flatnonzero(owner == rank)
        assert np.array_equal(local.level[mine], leaves.level[own]) and np.array_equal(local.index[mine],
                                                                                      leaves.index[own])
        cells = build(box, grid, ids=mine, leaves=local)
        assert cells.ncells == len(own) and np.array_equal(cells.centres, whole.centres[own])
        assert np.array_equal(cells.areas, whole.areas[own])
        for c_local, c in enumerate(own):
            for got, want in zip(_incidences(cells, c_local), _incidences(whole, c)):
                assert np.array_equal(got, want)
        _, counts = np.unique(cells.inc_seg, return_counts=True)
        n_boundary += int(np.sum(counts == 1))
    # the edges no two cells of one rank share: the domain boundary's and the ranks' interfaces
    _, counts = np.unique(whole.inc_seg, return_counts=True)
    assert n_boundary > int(np.sum(counts == 1))


@pytest.mark.parametrize("ranks", [3, 8])
def test_a_rank_refines_part_of_a_large_grid(ranks):
    """On a 20 x 40 grid each rank refines a part of the level-0 cells, every cell is
    refined by some rank, and every point lies in a cell its owner refines."""
    box, grid = Rectangle(0.0, 40.0, 0.0, 80.0), np.array([20, 40])
    rng = np.random.default_rng(ranks)
    nodes = rng.uniform(size=(5000, 2)) * box.lengths
    part = make_partition(np.vstack([nodes, box.lower, box.upper]), ranks)
    roots = [part.curve.grid_cells_reaching(r, np.asarray(box.lower, dtype=float), box.lengths / grid, grid)
             for r in range(ranks)]
    shares = [r.sum() / r.size for r in roots]
    print(f"{ranks} ranks: shares of the level-0 cells {np.round(shares, 2)}")
    assert np.all(np.any(roots, axis=0)) and max(shares) < (0.8 if ranks == 3 else 0.4)
    points = rng.uniform(size=(20000, 2)) * box.lengths
    cell = np.minimum((points / (box.lengths / grid)).astype(int), grid - 1)
    owner = part.curve.owner_of_points(points)
    assert all(roots[o][i, j] for o, (i, j) in zip(owner, cell))


def _coarse_projected():
    """cases/indentation_projected.toml on a coarser node set (refined smoothing
    cells and volumetric cells, mixed u-p solve)."""
    return variant(load_toml("indentation_projected.toml"),
                   **{"nodes.h0": 1.0, "nodes.slope": 0.3, "solver.rtol": 1e-12, "output.vtk": False})


def _lame():
    """The thick cylinder under internal pressure: a traction on smoothing cells."""
    return variant(load_toml("lame.toml"), **{"output.vtk": False})


def _cantilever_gauss():
    """The cantilever with the paper's Gauss points: a traction on the line rule."""
    return variant(load_toml("cantilever.toml"), **{"quadrature.scheme": "gauss", "quadrature.order": 4,
                                                     "quadrature.subcells": None,
                                                     "output.vtk": False})


@pytest.mark.parametrize("name,make,ranks", [("projected", _coarse_projected, (1, 3, 4)),
                                             ("lame", _lame, (1, 3)), ("gauss", _cantilever_gauss, (1, 3))])
def test_one_three_and_four_ranks_agree(tmp_path, tmp_path_factory, name, make, ranks):
    data = make()
    runs = cli_runs(write_case(tmp_path, data, name + ".toml"), tmp_path_factory, name, ranks=ranks)
    results = {n: read_results(d / (data["name"] + ".h5")) for n, (d, _) in runs.items()}
    stress = {}
    for n, (d, _) in runs.items():
        with h5py.File(d / (data["name"] + ".h5")) as f:
            stress[n] = np.array(f["fields/stress"])
    u1, attrs1 = results[1]
    for n in ranks[1:]:
        u, attrs = results[n]
        rel = np.abs(u - u1).max() / np.abs(u1).max()
        rel_s = np.abs(stress[n] - stress[1]).max() / np.abs(stress[1]).max()
        print(f"{name}: 1 vs {n} ranks, relative displacement difference {rel:.2e}, stress {rel_s:.2e}")
        assert attrs["n_ranks"] == n and rel < 1e-8 and rel_s < 1e-8
        for key in (k for k in attrs1 if k.startswith("reaction_")):
            assert np.allclose(attrs[key], attrs1[key], rtol=1e-8, atol=1e-10 * np.abs(attrs1[key]).max()), key


@pytest.mark.parametrize("suffix", ["h5", "csv"])
def test_a_node_file_read_in_parts_gives_the_generated_nodes_results(tmp_path, tmp_path_factory, suffix):
    """The cantilever's jittered nodes written to an HDF5 or a CSV file (a header, a
    comment and a blank line among the rows): read by 3 ranks, each its rows
    (case_nodes.node_share), the displacements are those of the generator on 3
    ranks, bit for bit (the same nodes, case order and partition)."""
    from rpim_par.io.case import load_case
    from rpim_par.problem import make_problem

    data = variant(load_toml("cantilever.toml"), **{"output.vtk": False})
    generated = write_case(tmp_path, data, "generated.toml")
    path = tmp_path / f"nodes.{suffix}"
    nodes = make_problem(load_case(generated)).nodes
    if suffix == "h5":
        with h5py.File(path, "w") as f:
            f["nodes"] = nodes
    else:
        rows = [f"{x!r},{y!r}" for x, y in nodes.tolist()]
        path.write_text("x,y\n" + "\n".join(rows[:300] + ["# a comment", ""] + rows[300:]) + "\n")
    from_file = write_case(tmp_path, variant(data, nodes={"generator": "file", "file": str(path)}), "file.toml")
    u = {}
    for name, case_path in (("generated", generated), ("file", from_file)):
        (d, _), = cli_runs(case_path, tmp_path_factory, name, ranks=(3,)).values()
        u[name] = read_results(d / (data["name"] + ".h5"))[0]
    assert np.array_equal(u["generated"], u["file"])
