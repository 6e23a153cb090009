"""Node partition over ranks along a Hilbert curve (pure numpy; the same on every rank).

The solver numbers nodes in Hilbert order: node k of the case gets solver index
order[k]; rank r owns solver indices ranges[r]:ranges[r+1] (a contiguous DOF range).
A point (e.g. a quadrature point) belongs to the rank whose Hilbert-key interval
contains its key, so the points a rank integrates lie among the nodes it owns.
"""

from dataclasses import dataclass

import numpy as np

from .ordering import balanced_ranges, hilbert_keys


@dataclass(frozen=True)
class Partition:
    """order: (N,) solver index of each node; node_of: (N,) inverse permutation;
    ranges: (nparts + 1,) solver-index offsets; key_bounds: (nparts - 1,) Hilbert-key
    thresholds between parts; lower/upper: box of the keys."""

    order: np.ndarray
    node_of: np.ndarray
    ranges: np.ndarray
    key_bounds: np.ndarray
    lower: np.ndarray
    upper: np.ndarray

    def owned_nodes(self, part):
        """Node ids (case order) owned by `part`, in solver order."""
        return self.node_of[self.ranges[part]:self.ranges[part + 1]]

    def owner_of_points(self, points):
        """Part (npoints,) that integrates each point."""
        keys = hilbert_keys(points, self.lower, self.upper)
        return np.searchsorted(self.key_bounds, keys, side="right")


def make_partition(nodes, nparts):
    """Hilbert-order partition of nodes (N, 2) into nparts contiguous, equal parts."""
    lower, upper = nodes.min(axis=0), nodes.max(axis=0)
    keys = hilbert_keys(nodes, lower, upper)
    node_of = np.argsort(keys, kind="stable")
    order = np.empty_like(node_of)
    order[node_of] = np.arange(len(nodes))
    ranges = balanced_ranges(len(nodes), nparts)
    sorted_keys = keys[node_of]
    key_bounds = sorted_keys[np.minimum(ranges[1:-1], len(nodes) - 1)]
    return Partition(order, node_of, ranges, key_bounds, lower, upper)
