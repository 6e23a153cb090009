"""Node partition over ranks along a Hilbert curve (pure numpy; the same on every rank).

The solver numbers nodes in Hilbert order: node k of the case gets solver index
order[k]; rank r owns solver indices ranges[r]:ranges[r+1] (a contiguous DOF range).
A point (e.g. a quadrature point) belongs to the rank whose Hilbert-key interval
contains its key, so the points a rank integrates lie among the nodes it owns.
The Curve (the ranges and key bounds: O(ranks)) outlives the partition stage; the
permutation (order, node_of: O(N)) does not (rpim_par.rank_nodes).
"""

from dataclasses import dataclass

import numpy as np

import itertools

from .cell_grid import dilated
from .ordering import balanced_ranges, bits_per_axis, hilbert_keys, lattice_hilbert_keys


@dataclass(frozen=True)
class Curve:
    """The split of the Hilbert curve over the parts: ranges (nparts + 1,) solver-index
    offsets; key_bounds (nparts - 1,) Hilbert-key thresholds between parts;
    lower/upper (dim,) the box of the keys."""

    ranges: np.ndarray
    key_bounds: np.ndarray
    lower: np.ndarray
    upper: np.ndarray

    def owner_of_points(self, points):
        """Part (npoints,) that integrates each point."""
        keys = hilbert_keys(points, self.lower, self.upper)
        return np.searchsorted(self.key_bounds, keys, side="right")

    def key_range(self, part):
        """[first, end) of the Hilbert keys of the points `part` integrates."""
        bounds = np.concatenate([[np.iinfo(np.int64).min], self.key_bounds, [np.iinfo(np.int64).max]])
        return int(bounds[part]), int(bounds[part + 1])

    def grid_cells_reaching(self, part, lower, cell_size, grid):
        """Cells of a grid (grid (dim,) cells of size cell_size from `lower`) that may
        hold a point `part` integrates, and every cell next to one of those: bool
        (grid) in C order.  Conservative: a cell is taken when a cell of a coarse
        Hilbert grid that overlaps it has a key range meeting the part's, so that a
        rank refines the cells its leaves can be in, and their neighbours."""
        grid = np.asarray(grid, dtype=np.int64)
        dim = len(grid)
        bits = bits_per_axis(dim)
        side = 1 << bits
        span = np.where(self.upper > self.lower, self.upper - self.lower, 1.0)
        shift = bits - min(bits, int(np.ceil(np.log2(max(int(grid.max()), 2)))))  # coarse cells <~ grid cells
        index = np.stack(np.meshgrid(*[np.arange(n) for n in grid], indexing="ij"), axis=-1).reshape(-1, dim)

        def coarse(x):  # the coarse Hilbert cell (per axis) of points x, as hilbert_keys quantises them
            return np.clip(((x - self.lower) / span * (side - 1)).astype(np.int64), 0, side - 1) >> shift

        first = coarse(lower + index * cell_size)
        last = coarse(lower + (index + 1) * cell_size)
        k_lo, k_hi = self.key_range(part)
        width = dim * shift
        hit = np.zeros(len(index), dtype=bool)
        for offset in itertools.product(*[range(int(np.max(last - first, initial=0)) + 1)] * dim):
            c = first + np.asarray(offset)
            valid = np.all(c <= last, axis=1)
            key = lattice_hilbert_keys(c << shift) >> width << width  # the start of its key range
            hit |= valid & (key < k_hi) & (key + (1 << width) > k_lo)
        return dilated(hit.reshape(tuple(grid)))  # and the cells next to them (diagonals included)


@dataclass(frozen=True)
class Partition:
    """order: (N,) solver index of each node; node_of: (N,) inverse permutation;
    curve: the Curve (ranges, key bounds)."""

    order: np.ndarray
    node_of: np.ndarray
    curve: Curve

    @property
    def ranges(self):
        return self.curve.ranges

    def owned_nodes(self, part):
        """Node ids (case order) owned by `part`, in solver order."""
        return self.node_of[self.ranges[part]:self.ranges[part + 1]]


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
    return Partition(order, node_of, Curve(ranges, key_bounds, lower, upper))
