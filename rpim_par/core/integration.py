"""Integration strategies: Gauss points on background cells (the paper's scheme) or
strain smoothing cells, behind one interface (pure numpy/scipy).

An integration is a set of *units* (Gauss points, or smoothing cells), each with a
location (the point, or the cell centre) by which the partition assigns it to a rank.
`subset(ids)` keeps a rank's units (in Hilbert order, so that chunks are compact);
`prepare(disc)` does what must precede the chunks (the support search of Gauss
points); `chunks(disc)` yields the strain operators of consecutive units, with
their weights (including the ring weight 2 pi r in axisymmetry), which the assembly
multiplies into stiffness rows or an internal force (core.assembly); the list of
chunks can be kept and reused (a nonlinear loop: see assembly.cache_chunks).
`boundary(side)` is this integration's share of the line quadrature of a side that
it balances (the patch test of smoothing cells needs their own edge points): the
edges of its own cells, or the line points its rank owns, so that the ranks' shares
sum to the whole rule.
"""

import time
from dataclasses import dataclass

import numpy as np

from . import smoothing
from .quadrature import Quadrature, side_quadrature
from .strain_operators import corrected_gauss_operator, event, gauss_strain_operator, smoothed_strain_operator

# Budget of one chunk, in sum over its points of (support size)^2 (smoothing cells:
# the expected support size squared per edge point), by dimension: bounds a chunk's
# shape functions, strain operator and product (~25 MB for 2D smoothing cells; the
# numpy shape functions work in blocks of core.shape.BLOCK points anyway).  Measured
# (rank 0's share of 2 ranks in one process, best of 3, seconds for shape functions +
# local matrices + row summation, `benchmarks/rank_stiffness.py CASE --budget B`;
# 2^20 .. 2^24): indentation_1000k 10.05 / 9.39 /
# 9.10 / 8.56 / 8.64, again 2^22 / 2^23 / 2^25: 8.84 / 8.69 / 8.75: fewer, larger
# chunks sum fewer shared rows twice and make fewer calls, and a 2D run peaks later
# (GAMG's set-up).  punch3d_0086k (2^21 .. 2^24) 6.01 / 5.47 / 5.13 / 5.19, but a 3D
# run peaks with its chunks in flight: on 2 ranks 684 -> 752 MB from 2^22 to 2^23, for
# 6.03 -> 5.60 s; 3D keeps 2^22.
CHUNK_BUDGET = {2: 1 << 23, 3: 1 << 22}


@dataclass
class Chunk:
    """The strain operator of consecutive units of a rank's integration.

    units: positions (within the rank's subset) of the chunk's units, (nunits,)
    b: CSR (k nunits, ndof + 1), column ndof the dummy column of padded supports
    weights: (nunits,) integration weights times the ring weight (area, or volume of
        revolution); volume_rows: CSR (nunits, ndof + 1) of int (ring weight) div u
        dA per unit when the scheme computes it itself (smoothing cells), else None
    seconds: time in support search and shape functions; evaluations: points at
        which shape functions were evaluated."""

    units: np.ndarray
    b: object
    weights: np.ndarray
    volume_rows: object = None
    seconds: float = 0.0
    evaluations: int = 0


def _budget(disc, budget):
    """A chunk's budget: `budget`, or None: CHUNK_BUDGET of the problem's dimension."""
    return CHUNK_BUDGET[disc.dim] if budget is None else budget


def chunks_by_cost(counts, budget):
    """Consecutive slices of points whose sum of counts^2 stays within `budget`."""
    cost = np.cumsum(np.asarray(counts, dtype=np.int64) ** 2)
    start = 0
    while start < len(cost):
        base = cost[start - 1] if start else 0
        stop = max(int(np.searchsorted(cost, base + budget, side="right")), start + 1)
        yield slice(start, stop)
        start = stop


class GaussIntegration:
    """Tensor Gauss points on the background cells: quad (core.quadrature.Quadrature);
    cells (nx, ny) and edge_order define the boundary line rule; share(points) ->
    bool mask: the line points this integration's rank owns (None: all of them)."""

    label = "Gauss points"
    scheme = "gauss"

    def __init__(self, quad, geometry, cells, edge_order, share=None):
        self.quad, self.geometry, self.cells, self.edge_order = quad, geometry, cells, edge_order
        self.share = share
        self.supports = None

    def __len__(self):
        return len(self.quad)

    @property
    def locations(self):
        """(nunits, dim) where each unit is."""
        return self.quad.points

    def subset(self, ids, share=None):
        """The points `ids`; share: as in the constructor (this subset's rank)."""
        return GaussIntegration(Quadrature(self.quad.points[ids], self.quad.weights[ids]),
                                self.geometry, self.cells, self.edge_order, share)

    def prepare(self, disc):
        """Find the supports of all points (the chunks are cut by their sizes)."""
        self.supports = disc.find(self.quad.points)

    def chunks(self, disc, volume_rows=False, budget=None, events=None, gradient=False, cell_blocks=False):
        """Chunks of points, by support size within `budget` (volume rows are formed
        from b by the assembly: volume_rows is ignored); gradient: b is the
        displacement-gradient operator (finite strain) instead of the strain operator;
        b is a CSR matrix (cell_blocks is ignored)."""
        if self.supports is None:
            self.prepare(disc)
        kin = disc.kin
        for sl in chunks_by_cost(self.supports.count, _budget(disc, budget)):
            sup = self.supports.subset(sl)
            x = self.quad.points[sl]
            t0 = time.perf_counter()
            with event(events, "RPIM shape functions"):
                sf = disc.shape_functions(x, sup)
            seconds = time.perf_counter() - t0
            b = gauss_strain_operator(kin, sf.grad, disc.local_dofs(sup.index), disc.ndof, sf.phi, x[:, 0],
                                      gradient)
            yield Chunk(np.arange(sl.start, sl.stop), b, self.quad.weights[sl] * kin.ring_weight(x),
                        None, seconds, len(x))

    def boundary(self, side):
        """Gauss rule on a side: one segment (3D: face) per background cell along it
        (the points of `share`)."""
        axis = self.geometry.side_coordinate(side)[0]
        along = [self.cells[a] for a in range(self.geometry.dim) if a != axis]
        quad = side_quadrature(self.geometry, side, along if len(along) > 1 else along[0], self.edge_order)
        if self.share is None:
            return quad
        keep = self.share(quad.points)
        return Quadrature(quad.points[keep], quad.weights[keep], quad.normals[keep])


class SmoothedIntegration:
    """Strain smoothing cells (core.smoothing.SmoothingCells) `cells`, of which this
    integration holds `chosen` (all of them until subset; a rank's integration is
    made of its own cells only: rank_integration); edge_order Gauss points per edge
    segment.  support_size: the expected support size, for the chunk size."""

    label = "smoothing cells"
    scheme = "smoothed"

    def __init__(self, cells, geometry, edge_order, chosen=None, support_size=16):
        self.cells, self.geometry, self.edge_order = cells, geometry, edge_order
        self.chosen = np.arange(cells.ncells) if chosen is None else chosen
        self.support_size = support_size

    def __len__(self):
        return len(self.chosen)

    @property
    def locations(self):
        return self.cells.centres[self.chosen]

    def subset(self, ids):
        return SmoothedIntegration(self.cells, self.geometry, self.edge_order, self.chosen[ids],
                                   self.support_size)

    def prepare(self, disc):
        """Nothing: each chunk searches the supports of its own edge points."""

    def chunks(self, disc, volume_rows=False, budget=None, events=None, gradient=False, cell_blocks=False):
        """Chunks of cells (sorted within a chunk, so that shared edges are found
        once); volume_rows: also the exact volume integral of div u per cell;
        gradient: the smoothed displacement gradient instead of the smoothed strain;
        cell_blocks: each chunk's b as core.cell_blocks.CellBlocks where the kernels
        are in use (for products only: core.assembly.stiffness_rows)."""
        per_cell = 2 * disc.dim * smoothing.facet_points(self.edge_order, disc.dim) * self.support_size**2
        step = max(1, _budget(disc, budget) // per_cell)
        for start in range(0, len(self.chosen), step):
            sort = np.argsort(self.chosen[start:start + step])
            ids = self.chosen[start:start + step][sort]
            out = smoothed_strain_operator(disc, self.cells, ids, self.edge_order, volumetric_rows=volume_rows,
                                           events=events, gradient=gradient, cell_blocks=cell_blocks)
            weights = self.cells.areas[ids] * disc.kin.ring_weight(self.cells.centres[ids])
            yield Chunk(start + sort, out[0], weights, out[2] if volume_rows else None, out[1], out[-1])

    def boundary(self, side):
        """Gauss line rule on the cells' own edge segments along a side (each boundary
        segment is an edge of one cell only)."""
        return smoothing.side_quadrature(self.cells, self.geometry, side, self.edge_order)


class ConsistentGaussIntegration:
    """Gauss points (order x order per cell) on the smoothing cells `cells`, with the
    shape-function gradients corrected cell by cell so that the points integrate
    them as the cell's edges do (core.strain_operators.corrected_gauss_operator):
    the patch test passes exactly, as with smoothing cells, while each point keeps
    its own strain.  Units are the Gauss points (cell by cell); they are assigned to
    ranks by their cell's centre, so a cell's points stay together.  `chosen`: the
    cells this integration holds."""

    label = "consistent Gauss points"
    scheme = "consistent_gauss"

    def __init__(self, cells, geometry, order, edge_order, chosen=None, support_size=16):
        self.cells, self.geometry, self.order, self.edge_order = cells, geometry, order, edge_order
        self.chosen = np.arange(cells.ncells) if chosen is None else chosen
        self.support_size = support_size

    @property
    def points_per_cell(self):
        return self.order**self.cells.dim

    def __len__(self):
        return len(self.chosen) * self.points_per_cell

    @property
    def locations(self):
        """(nunits, dim): the centre of each point's cell (ownership keeps cells whole)."""
        return np.repeat(self.cells.centres[self.chosen], self.points_per_cell, axis=0)

    def subset(self, ids):
        """The points `ids`, which must be whole cells, each cell's points consecutive
        (a stable sort of the repeated cell locations keeps them so)."""
        nq = self.points_per_cell
        ids = np.asarray(ids)
        cells = ids[::nq] // nq
        if len(ids) != nq * len(cells) or np.any(ids != (nq * cells[:, None] + np.arange(nq)).ravel()):
            raise ValueError("a subset of consistent Gauss points must hold whole cells")
        return ConsistentGaussIntegration(self.cells, self.geometry, self.order, self.edge_order,
                                          self.chosen[cells], self.support_size)

    def prepare(self, disc):
        """Nothing: each chunk searches the supports of its own points."""

    def chunks(self, disc, volume_rows=False, budget=None, events=None, gradient=False, cell_blocks=False):
        """Chunks of cells (sorted within a chunk); volume rows are formed from b by the
        assembly (exact, since the corrected gradients satisfy the divergence identity);
        b is a CSR matrix (cell_blocks is ignored)."""
        nq = self.points_per_cell
        per_cell = (2 * disc.dim * smoothing.facet_points(self.edge_order, disc.dim) + nq) * self.support_size**2
        step = max(1, _budget(disc, budget) // per_cell)
        kin = disc.kin
        hoop = None if kin.hoop is None else (len(kin.gradients) - 1 if gradient else kin.hoop)
        for start in range(0, len(self.chosen), step):
            sort = np.argsort(self.chosen[start:start + step])
            ids = self.chosen[start:start + step][sort]
            b_cells, seconds, n_edge = smoothed_strain_operator(disc, self.cells, ids, self.edge_order,
                                                                events=events, gradient=gradient)
            x, w = smoothing.cell_gauss_points(self.cells, ids, self.order)
            t0 = time.perf_counter()
            with event(events, "RPIM shape functions"):
                sup = disc.find(x)
                sf = disc.shape_functions(x, sup)
            seconds += time.perf_counter() - t0
            b_points = gauss_strain_operator(kin, sf.grad, disc.local_dofs(sup.index), disc.ndof, sf.phi,
                                             x[:, 0], gradient)
            b = corrected_gauss_operator(b_points, b_cells, w, self.cells.areas[ids], nq, hoop)
            units = ((start + sort) * nq)[:, None] + np.arange(nq)
            yield Chunk(units.ravel(), b, w * kin.ring_weight(x), None, seconds, n_edge + len(x))

    def boundary(self, side):
        """Gauss line rule on the cells' own edge segments along a side (each boundary
        segment is an edge of one cell only)."""
        return smoothing.side_quadrature(self.cells, self.geometry, side, self.edge_order)
