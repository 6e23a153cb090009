"""The nodes a rank holds through the partition stage (issue #14): its own and every
other rank's in the cells around its region, so that the smoothing cells'
refinement and the support-node search (support_nodes.py) run on a k-d tree over
these nodes and no rank holds all of them.

The cells are those of the level-0 smoothing grid (the background cells of a Gauss
scheme) that may hold a point the rank integrates, with the cells next to them
(core.partition.Curve.grid_cells_reaching), grown by `rings` cells; on rank 0 also
the cells of the probes.  Every node in these cells is held, so a k-nearest query
whose ball (of its k-th distance) lies in them finds what the tree over all nodes
finds, and so does a support ball that lies in them: CoveredTree checks each, and
where one reaches out the partition stage takes a wider layer (driver.partitioned)."""

from dataclasses import dataclass

import numpy as np

from .core.cell_grid import CellGrid
from .core.node_tree import NodeTree
from .core.support import spacing_neighbours
from .parallel.cell_exchange import points_in_cells


@dataclass(frozen=True)
class HeldNodes:
    """points (n, dim) sorted by their case indices ids (n,); order (n,) their solver
    indices; grid and mask the cells all of whose nodes are held; complete: every
    node of the problem is held."""

    points: np.ndarray
    ids: np.ndarray
    order: np.ndarray
    grid: CellGrid
    mask: np.ndarray
    complete: bool


def region_grid(case):
    """The CellGrid of the region's cells: the level-0 smoothing cells ([quadrature]
    cells x subcells, x 1 when refined), or a Gauss scheme's background cells."""
    qs, box = case.quadrature, case.geometry
    cells = np.asarray(qs.cells) * (qs.subcells if qs.refine_to is None and qs.scheme != "gauss" else 1)
    lower = np.asarray(box.lower, dtype=float)
    return CellGrid(lower, box.lengths / cells, tuple(int(n) for n in cells))


def held_nodes(case, curve, rank, rings, mine, probes=None):
    """The HeldNodes of `rank` (RankNodes `mine`) with the region grown by `rings`
    cells; probes (m, dim) points whose supports the rank also evaluates
    (collective)."""
    grid = region_grid(case)
    reaching = curve.grid_cells_reaching(rank, grid.lower, grid.size, grid.shape)
    mask = grid.dilated(reaching, rings)
    if probes is not None and len(probes):
        at = np.zeros(grid.shape, dtype=bool)
        at.flat[grid.cells_of(probes)] = True
        mask |= grid.dilated(at, rings + 1)
    solver = mine.first + np.arange(len(mine.ids), dtype=np.int64)
    points, (ids, order) = points_in_cells(grid, mask, mine.points, [mine.ids, solver])
    ids, order = np.concatenate([mine.ids, ids]), np.concatenate([solver, order])
    points = np.concatenate([mine.points, points])
    by_id = np.argsort(ids)
    complete = bool(mask.all()) or len(ids) == mine.total
    return HeldNodes(points[by_id], ids[by_id], order[by_id], grid, mask, complete)


class CoveredTree(NodeTree):
    """NodeTree over HeldNodes that checks its queries: `escaped` becomes True when a
    k-nearest query's ball or a ball given to `cover` reaches a cell whose nodes are
    not all held (or when fewer nodes are held than a query may ask for);
    total_nodes is the problem's node count.  `settle()` ends the checks."""

    def __init__(self, held, total, n_support):
        super().__init__(held.points)
        self.grid, self.mask, self.total_nodes = held.grid, held.mask, int(total)
        self.checking = not held.complete
        wanted = 4 * max(n_support, spacing_neighbours(held.points.shape[1]))  # k + margins of any query
        self.escaped = self.checking and self.n < min(self.total_nodes, wanted)

    def query(self, x, k=1, **options):
        dist, index = super().query(x, k=k, **options)
        x = np.asarray(x, dtype=float)
        if self.checking and x.ndim == 2 and len(x):
            self.cover(x, np.asarray(dist).reshape(len(x), -1)[:, -1])
        return dist, index

    def holds(self, centres, radii):
        """bool (n,): whether each ball (centres (n, dim), radii (n,)) lies in the held
        cells (all True once settled or when every node is held)."""
        if not self.checking:
            return np.ones(len(centres), dtype=bool)
        return self.grid.balls_inside(self.mask, centres, radii)

    def cover(self, centres, radii):
        """Record whether the balls (centres (n, dim), radii (n,)) lie in the held cells."""
        if self.checking and not self.escaped and len(centres):
            self.escaped = not bool(np.all(self.holds(centres, radii)))

    def settle(self):
        """Stop checking (the partition stage is over)."""
        self.checking = False
