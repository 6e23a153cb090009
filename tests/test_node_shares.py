"""The node generators made in parts (issue #14): the ranks' shares of a quadtree's
(core.nodes.quadtree_share) and an octree's (core.octree.graded_share) corners are
the whole tree's corners, each in one share, with the same coordinates to the bit,
on 1 to 8 parts and for strongly graded and coarse trees; in_curve_order puts the
whole set in the order in which the distributed partition numbers the shares (the
case order, the same on any number of ranks); and a range of a tensor grid (grid,
jittered, graded, expanding) is those rows of the whole, jitter included."""

import numpy as np
import pytest

from rpim_par.core import nodes, octree
from rpim_par.core.geometry import Box, Rectangle
from rpim_par.core.partition import make_partition

TREES = {"graded": (Rectangle(0, 40, 0, 80), 0.15, 0.03, [[5.0, 80.0]], None),
         "coarse": (Rectangle(0, 2, 0, 1), 0.05, 0.4, [[2.0, 1.0]], 0.3),
         "graded 3D": (Box((0.0, 0.0, 0.0), (10.0, 10.0, 20.0)), 0.4, 0.25, [[2.0, 0.0, 20.0]], None),
         "coarse 3D": (Box((0.0, 0.0, 0.0), (3.0, 2.0, 1.0)), 0.2, 0.6, [[3.0, 2.0, 1.0]], 0.5)}


def _whole_and_shares(tree, parts):
    args = TREES[tree]
    if len(args[0].lower) == 2:
        return nodes.quadtree(*args), [nodes.quadtree_share(*args, rank, parts)[0] for rank in range(parts)]
    return octree.graded_nodes(*args), [octree.graded_share(*args, rank, parts) for rank in range(parts)]


@pytest.mark.parametrize("tree", sorted(TREES))
@pytest.mark.parametrize("parts", [1, 2, 3, 8])
def test_the_shares_are_the_whole_tree_split(tree, parts):
    box = TREES[tree][0]
    whole, shares = _whole_and_shares(tree, parts)
    points = np.concatenate(shares)
    lattice = np.round((points - box.lower) / (1e-9 * box.size)).astype(np.int64)
    assert len(points) == len(whole) and len(np.unique(lattice, axis=0)) == len(points)  # each corner once
    key = np.round((whole - box.lower) / (1e-9 * box.size)).astype(np.int64)
    assert np.array_equal(whole[np.lexsort(key.T)], points[np.lexsort(lattice.T)])  # the same coordinates
    if tree.startswith("graded"):  # the dense part spread over the parts: none has twice its share
        assert max(len(p) for p in shares) < 2 * len(whole) / parts


@pytest.mark.parametrize("tree", ["graded", "graded 3D"])
def test_the_case_order_is_the_partition_order(tree):
    """in_curve_order: make_partition of the ordered set numbers the nodes in order."""
    whole, _ = _whole_and_shares(tree, 1)
    ordered = nodes.in_curve_order(TREES[tree][0], whole)
    assert np.array_equal(make_partition(ordered, 3).order, np.arange(len(ordered)))


TENSORS = {"grid 2D": ("grid", (Rectangle(0, 3, -1, 1), (7, 5))),
           "grid 3D": ("grid", (Box((0.0, 0.0, 0.0), (2.0, 1.0, 3.0)), (4, 3, 5))),
           "jittered 2D": ("jittered", (Rectangle(0, 3, -1, 1), (9, 6), 0.3, 4)),
           "jittered 3D": ("jittered", (Box((0.0, 0.0, 0.0), (2.0, 1.0, 3.0)), (4, 5, 3), 0.4, 2)),
           "graded": ("graded", (Rectangle(0, 3, -1, 1), (8, 7), (3.0, 4.0), ("right", "top"), 0.2, 3)),
           "expanding": ("expanding", (Rectangle(0, 3, -1, 1), (0.1, 0.2), (0.5, 0.4), (1.3, 1.2), ("left",), 0.25, 9))}


@pytest.mark.parametrize("name", sorted(TENSORS))
def test_a_range_of_a_tensor_grid_is_those_rows_of_the_whole(name):
    """Each rank makes an equal range of a tensor grid's nodes (problem.rank_problem):
    the jittered offsets of a range are the seeded generator's draws for those nodes."""
    fn, args = TENSORS[name]
    whole = getattr(nodes, fn)(*args)
    cuts = [0, 1, 7, len(whole) // 2, len(whole) - 1, len(whole)]
    parts = [getattr(nodes, fn)(*args, rows=(lo, hi)) for lo, hi in zip(cuts[:-1], cuts[1:])]
    assert np.array_equal(np.concatenate(parts), whole)
