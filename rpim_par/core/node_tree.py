"""The k-d tree over nodes that the support searches use: scipy's cKDTree (ball
queries, the tree's arrays), with its k-nearest queries answered by pykdtree where
that is installed.  pykdtree finds the same distances to the last bit (the sum of
squared differences axis by axis, then the square root, as scipy does) and only
breaks ties at the k-th distance in another order, which the supports' tie rule
makes irrelevant (core.support.nearest_nodes): the same supports either way
(tests/test_support_ties.py).  Measured (`benchmarks/support_ties.py --trees
cases/scaling/indentation_0200k.toml cases/scaling_3d/punch3d_0086k.toml`: the
k + margin query on the smoothing-cell edge points): 620,994 points, k = 12, 0.993 s
by cKDTree against 0.611 s; 349,872 points, k = 24, 1.419 against 0.986 s."""

import os

import numpy as np
from .spatial import cKDTree

_FAST = []  # [pykdtree's KDTree class or None], once per process


def fast_tree_class():
    """pykdtree.kdtree.KDTree, or None where it does not import.  Its queries run on
    OMP_NUM_THREADS threads: one per rank unless the variable is set."""
    if not _FAST:
        os.environ.setdefault("OMP_NUM_THREADS", "1")
        try:
            from pykdtree.kdtree import KDTree
        except ImportError:
            KDTree = None
        _FAST.append(KDTree)
    return _FAST[0]


class NodeTree(cKDTree):
    """cKDTree over nodes (n, dim) whose query(points (m, dim), k) for 1 <= k <= n,
    without other options, goes to pykdtree (fast=False: never).  total_nodes: the
    number of nodes of the problem (n here; more in a tree over a rank's share:
    rpim_par/ghost_layer.CoveredTree)."""

    def __init__(self, data, leafsize=16, fast=True):
        super().__init__(data, leafsize=leafsize)
        cls = fast_tree_class() if fast else None
        self.fast = None if cls is None or self.n == 0 else cls(self.data, leafsize=leafsize)
        self.total_nodes = self.n

    def holds(self, centres, radii):
        """bool (n,): whether the tree holds every node of each ball (centres (n, dim),
        radii (n,)) that the tree over all nodes holds: here always."""
        return np.ones(len(centres), dtype=bool)

    def cover(self, centres, radii):
        """Nothing to record: the tree holds every node (holds)."""

    def query(self, x, k=1, **options):
        """cKDTree.query; (dist, index as intp) from pykdtree where it answers the same."""
        if self.fast is None or options or not isinstance(k, (int, np.integer)) or not 1 <= k <= self.n:
            return super().query(x, k=k, **options)
        x = np.ascontiguousarray(x, dtype=np.float64)
        if x.ndim != 2 or x.shape[1] != self.m:
            return super().query(x, k=k, **options)
        dist, index = self.fast.query(x, k=int(k))
        return dist, index.astype(np.intp)
