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
from .core.support import characteristic_length, spacing_neighbours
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


def initial_rings(case, total):
    """Rings of cells that should hold the supports of a rank's points: the ball of
    core.support.support_reach about a unit of half-diagonal a (a subcell's without
    refinement, about h with it, none for Gauss points), with the k-th neighbour at
    the radius that holds k nodes at the mean nodal spacing h of `total` nodes in the
    box, 1.5 times that for jittered and graded nodes.  A first guess only: the checks
    widen the layer where it is short (driver.partitioned).  Measured on 2 ranks:
    cantilever_100k, 12 rings, one pass of the partition stage, 3.0 s (2.5 s with the
    tree over all nodes; 5.3-5.9 s in two passes from 1 ring, widened to 14);
    scaling/indentation_1000k, 1 ring; the shipped small cases 2-14, one pass."""
    rp, qs, box = case.rpim, case.quadrature, case.geometry
    grid = region_grid(case)
    dim = len(grid.shape)
    h = (float(np.prod(box.lengths)) / max(total, 1)) ** (1.0 / dim)
    ball = (np.pi, 4.0 * np.pi / 3.0)[dim - 2]  # the unit ball's volume

    def d(k):  # the radius that holds k nodes at spacing h
        return h * (k / ball) ** (1.0 / dim)

    a = 0.0 if qs.scheme == "gauss" else (0.5 * float(np.linalg.norm(grid.size)) if qs.refine_to is None else h)
    reach = d(rp.n_support) + 2 * a
    if rp.support == "radius":
        k_near = spacing_neighbours(dim)
        reach = max(reach, rp.alpha_s * characteristic_length(1.0, k_near, dim) * (d(k_near) + a) + a)
    return max(1, int(np.ceil(1.5 * reach / grid.size.min())))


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
    """NodeTree over HeldNodes: `escaped` becomes True when a ball given to `cover`
    (the smoothing refinement's k-nearest balls, rank_integration.smoothing_cells;
    the support balls, support_nodes) reaches a cell whose nodes are not all held,
    or when fewer nodes are held than a query may ask for; total_nodes is the
    problem's node count.  A query itself is not checked: on a subset of the nodes a
    k-th distance can only come out larger, which makes a support ball safe (it holds
    more), and what must be exact is covered.  `settle()` ends the checks."""

    def __init__(self, held, total, n_support):
        super().__init__(held.points)
        self.grid, self.mask, self.total_nodes = held.grid, held.mask, int(total)
        self.checking = not held.complete
        wanted = 4 * max(n_support, spacing_neighbours(held.points.shape[1]))  # k + margins of any query
        self.escaped = self.checking and self.n < min(self.total_nodes, wanted)
        self.reach = 0.0  # the largest radius of a ball that reached out

    def holds(self, centres, radii):
        """bool (n,): whether each ball (centres (n, dim), radii (n,)) lies in the held
        cells (all True once settled or when every node is held)."""
        if not self.checking:
            return np.ones(len(centres), dtype=bool)
        return self.grid.balls_inside(self.mask, centres, radii)

    def cover(self, centres, radii):
        """Record whether the balls (centres (n, dim), radii (n,)) lie in the held cells,
        and the largest radius of those that do not."""
        if self.checking and len(centres):
            out = ~self.holds(centres, radii)
            if out.any():
                self.escaped = True
                self.reach = max(self.reach, float(np.max(np.asarray(radii)[out])))

    def rings_needed(self):
        """Rings of cells that would hold every ball that reached out (its centre in
        the rank's cells or the probes'), or 0."""
        return int(np.ceil(self.reach / self.grid.size.min())) + 1 if self.escaped else 0

    def settle(self):
        """Stop checking (the partition stage is over)."""
        self.checking = False
