"""core.nodes.quadtree_share: the ranks' shares of a quadtree's corners are the whole
tree's corners, each in one share, with the same coordinates to the bit, on 1 to 8
parts and for a strongly graded and a coarse tree; and in_curve_order puts the whole
set in the order that the distributed partition numbers the shares (the case order,
the same on any number of ranks)."""

import numpy as np
import pytest

from rpim_par.core import nodes
from rpim_par.core.geometry import Rectangle
from rpim_par.core.partition import make_partition

TREES = {"graded": (Rectangle(0, 40, 0, 80), 0.15, 0.03, [[5.0, 80.0]], None),
         "coarse": (Rectangle(0, 2, 0, 1), 0.05, 0.4, [[2.0, 1.0]], 0.3)}


@pytest.mark.parametrize("tree", sorted(TREES))
@pytest.mark.parametrize("parts", [1, 2, 3, 8])
def test_the_shares_are_the_whole_tree_split(tree, parts):
    args = TREES[tree]
    whole = nodes.quadtree(*args)
    shares = [nodes.quadtree_share(*args, rank, parts) for rank in range(parts)]
    points = np.concatenate([p for p, _ in shares])
    keys = np.concatenate([k for _, k in shares])
    assert len(points) == len(whole) and len(np.unique(keys)) == len(keys)
    assert np.array_equal(keys, nodes.lattice_keys(args[0], points))
    want = nodes.lattice_keys(args[0], whole)
    assert np.array_equal(whole[np.argsort(want)], points[np.argsort(keys)])
    if tree == "graded":  # the dense part spread over the parts: none has twice its share
        assert max(len(p) for p, _ in shares) < 2 * len(whole) / parts


def test_the_case_order_is_the_partition_order():
    """in_curve_order: make_partition of the ordered set numbers the nodes in order."""
    args = TREES["graded"]
    ordered = nodes.in_curve_order(args[0], nodes.quadtree(*args))
    assert np.array_equal(make_partition(ordered, 3).order, np.arange(len(ordered)))
