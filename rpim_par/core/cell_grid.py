"""A uniform grid of cells over a box, and sets of its cells as masks: the region
whose nodes a rank holds through the partition stage (rpim_par/ghost_layer.py).
Pure numpy, any dimension."""

import itertools
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class CellGrid:
    """shape (dim,) cells of size `size` (dim,) from `lower` (dim,); a mask is a bool
    array of `shape` (C order).  Points outside the box belong to its edge cells."""

    lower: np.ndarray
    size: np.ndarray
    shape: tuple

    def _index(self, x):
        """Integer cell coordinates (n, dim) of points x (n, dim), clipped to the grid
        (computed in floating point first, so that infinite x clip too)."""
        q = np.floor((np.asarray(x, dtype=float) - self.lower) / self.size)
        return np.clip(q, 0, np.asarray(self.shape) - 1).astype(np.int64)

    def cells_of(self, points):
        """Flat (C order) cell index (n,) of each of points (n, dim)."""
        return np.ravel_multi_index(tuple(self._index(points).T), self.shape) if len(points) else \
            np.zeros(0, dtype=np.int64)

    def dilated(self, mask, rings):
        """mask with every cell within `rings` cells of one of its cells (diagonals
        included) added."""
        return dilated(np.asarray(mask, dtype=bool).reshape(self.shape), rings)

    def balls_inside(self, mask, centres, radii):
        """bool (n,): whether every cell that the bounding box of the ball (centre,
        radius) meets is in mask, so that the ball holds no point of a cell outside
        it."""
        centres = np.asarray(centres, dtype=float).reshape(-1, len(self.shape))
        r = np.asarray(radii, dtype=float).reshape(-1, 1)
        lo, hi = self._index(centres - r), self._index(centres + r) + 1  # [lo, hi) per axis
        return self._masked(mask, lo, hi) == np.prod(hi - lo, axis=1)

    def boxes_meet(self, mask, lower, upper):
        """bool (n,): whether the box [lower, upper] (n, dim) meets a cell of mask."""
        lo, hi = self._index(lower), self._index(upper) + 1
        return self._masked(mask, lo, hi) > 0

    def _masked(self, mask, lo, hi):
        """(n,) the number of mask's cells in the index boxes [lo, hi) (n, dim), by a
        summed-area table: a box over many cells costs no more than one cell."""
        if len(lo) == 0:
            return np.zeros(0, dtype=np.int64)
        table = np.asarray(mask, dtype=np.int64).reshape(self.shape)
        for axis in range(table.ndim):
            table = np.cumsum(table, axis=axis)
        table = np.pad(table, [(1, 0)] * table.ndim)  # table[i] = cells of mask below i
        count = np.zeros(len(lo), dtype=np.int64)
        for corner in itertools.product((0, 1), repeat=table.ndim):
            at = tuple(np.where(c, hi[:, a], lo[:, a]) for a, c in enumerate(corner))
            count += (-1) ** (table.ndim - sum(corner)) * table[at]
        return count


# Regions per rank of rank_regions: many small regions dealt out in turn spread a
# graded node set's dense part over the ranks.  Measured (indentation_1000k's
# quadtree, 8 ranks, one process each in turn): 64 per rank, 17,101-46,891 of a mean
# 31,437 nodes at 251,492 nodes; 256 per rank, 24,478-40,297 (and 97,476-160,111 of
# 124,971 at 999,767 nodes, 0.11 s at most per rank against 0.74 s for the whole tree).
REGIONS_PER_RANK = 256


def rank_regions(box, rank, nranks):
    """(CellGrid of REGIONS_PER_RANK x nranks regions over box, mask of this rank's):
    the regions dealt out to the ranks in turn, in a fixed random order (not in
    stripes); every region is one rank's."""
    grid = region_grid(box, REGIONS_PER_RANK * nranks)
    mask = np.zeros(grid.shape, dtype=bool)
    dealt = np.random.default_rng(0).permutation(mask.size)
    mask.flat[dealt[rank::nranks]] = True
    return grid, mask


def dilated(mask, rings=1):
    """The bool array mask (any dimension) with every cell within `rings` cells of
    one of its cells (diagonals included) added."""
    out = mask
    for _ in range(int(rings)):
        grown = out.copy()
        for offset in itertools.product((-1, 0, 1), repeat=mask.ndim):
            src = tuple(slice(max(0, -o), n - max(0, o)) for o, n in zip(offset, mask.shape))
            dst = tuple(slice(max(0, o), n - max(0, -o)) for o, n in zip(offset, mask.shape))
            grown[dst] |= out[src]
        out = grown
    return out


def region_grid(box, nregions):
    """A CellGrid of about nregions nearly square cells over box (core.geometry.Box)."""
    lengths = box.lengths
    per_axis = lengths * (nregions / np.prod(lengths)) ** (1.0 / len(lengths))
    shape = tuple(int(n) for n in np.maximum(1, np.round(per_axis)))
    return CellGrid(np.asarray(box.lower, dtype=float), lengths / np.asarray(shape), shape)
