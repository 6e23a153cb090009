"""core.cell_grid: the cells of points, grown masks and the test that a ball lies in
a mask's cells, each against a brute-force count, in 2D and 3D; and
ghost_layer.CoveredTree, which flags a query whose ball leaves the held cells."""

import itertools

import numpy as np
import pytest

from rpim_par.core.cell_grid import CellGrid
from rpim_par.ghost_layer import CoveredTree, HeldNodes


def _grid(dim):
    return CellGrid(np.zeros(dim), np.full(dim, 0.5), (7, 5, 4)[:dim])


@pytest.mark.parametrize("dim", [2, 3])
def test_balls_inside_counts_every_cell_the_box_of_a_ball_meets(dim):
    grid = _grid(dim)
    rng = np.random.default_rng(dim)
    mask = rng.uniform(size=grid.shape) < 0.8
    centres = rng.uniform(-0.5, 4.0, size=(400, dim))
    radii = rng.uniform(0.0, 1.2, size=400)
    got = grid.balls_inside(mask, centres, radii)
    index = np.array(list(itertools.product(*[range(n) for n in grid.shape])))
    cell_lo, cell_hi = index * grid.size, (index + 1) * grid.size
    for c, r, ok in zip(centres, radii, got):
        top = np.array(grid.shape) * grid.size - 1e-12  # points beyond the box belong to its edge cells
        lo, hi = np.clip(c - r, 0, top), np.clip(c + r, 0, top)
        meets = np.all((cell_hi > lo) & (cell_lo <= hi), axis=1)
        assert ok == bool(mask[tuple(index[meets].T)].all())
    assert 0 < got.sum() < len(got)


@pytest.mark.parametrize("dim", [2, 3])
def test_dilated_adds_the_cells_within_the_rings(dim):
    grid = _grid(dim)
    mask = np.zeros(grid.shape, dtype=bool)
    mask[(1,) * dim] = True
    grown = grid.dilated(mask, 2)
    index = np.array(list(itertools.product(*[range(n) for n in grid.shape])))
    want = np.max(np.abs(index - 1), axis=1) <= 2
    assert np.array_equal(grown[tuple(index.T)], want)


def test_cells_of_clips_points_beyond_the_box_to_its_edge_cells():
    grid = _grid(2)
    cells = grid.cells_of(np.array([[-1.0, -1.0], [0.6, 0.1], [99.0, 99.0]]))
    assert list(cells) == [0, 5, 7 * 5 - 1]


def _covered(tree, point, k=8):
    """tree.cover the ball of a k-nearest query at point (as the refinement does)."""
    d, _ = tree.query(np.array([point]), k=k)
    tree.cover(np.array([point]), d[:, -1])


def test_a_ball_that_leaves_the_held_cells_is_flagged():
    """Nodes on a lattice; the left half of the cells held: the ball of a query near
    the cut reaches beyond it, one deep inside does not; reach and rings_needed say
    how far."""
    grid = CellGrid(np.zeros(2), np.array([1.0, 1.0]), (8, 8))
    x = (np.arange(32) + 0.5) / 4.0
    nodes = np.array([(a, b) for a in x for b in x])
    mask = np.zeros(grid.shape, dtype=bool)
    mask[:4] = True
    held = nodes[nodes[:, 0] < 4.0]
    tree = CoveredTree(HeldNodes(held, np.arange(len(held)), np.arange(len(held)), grid, mask, False),
                       len(nodes), 8)
    _covered(tree, [1.5, 4.0])
    assert not tree.escaped and tree.rings_needed() == 0
    _covered(tree, [3.9, 4.0])
    assert tree.escaped and 0 < tree.reach < 1.0 and tree.rings_needed() == 2
    settled = CoveredTree(HeldNodes(held, np.arange(len(held)), np.arange(len(held)), grid, mask, False),
                          len(nodes), 8)
    settled.settle()
    _covered(settled, [3.9, 4.0])
    assert not settled.escaped
