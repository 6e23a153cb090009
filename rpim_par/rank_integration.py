"""The integration each rank does: the case's Gauss points or smoothing cells
(core.integration), the volumetric cells (groups) of the projected formulation, and
the units of both that this rank integrates (collective: the smoothing refinement
splits its spacing queries over the ranks)."""

from dataclasses import dataclass

import numpy as np

from .core import octree, smoothing, volumetric
from .core.integration import ConsistentGaussIntegration, GaussIntegration, SmoothedIntegration
from .core.node_tree import NodeTree
from .core.ordering import hilbert_keys
from .core.quadrature import cell_quadrature
from .core.support import characteristic_length, spacing_neighbours
from .parallel import comm


@dataclass(frozen=True)
class VolumetricGroups:
    """The volumetric cells of this rank (projected formulation): of_unit (nunits,) the
    local group (0..len(ids)-1) of each of the rank's integration units; ids the global
    ids of the rank's groups; centres (len(ids), dim)."""

    of_unit: np.ndarray
    ids: np.ndarray
    centres: np.ndarray

    def __len__(self):
        return len(self.ids)


def rank_integration(case, pts, tree, curve, rank, projected):
    """(this rank's integration, in Hilbert order; its VolumetricGroups or None; the
    number of units over all ranks; collective); curve the partition's
    core.partition.Curve.  Smoothing cells: a rank refines the
    level-0 cells its own leaves can be in and their neighbours (rank_roots), keeps
    the leaves it owns and builds their edges; the loads' boundary rule is each
    rank's share (integration.boundary)."""
    qs = case.quadrature
    if qs.scheme == "gauss":
        full = GaussIntegration(cell_quadrature(case.geometry, qs.cells, qs.order), case.geometry,
                                qs.cells, qs.edge_order)
        where = full.locations
        group_all, group_centres = volumetric_groups(case, pts, tree, where, None) if projected else (None, None)
        mine = _in_curve_order(curve, where, np.flatnonzero(_owner(curve, where, group_all, group_centres) == rank))
        integration = full.subset(mine, share=lambda points: curve.owner_of_points(points) == rank)
        return integration, _groups(group_all, group_centres, mine), len(full)
    roots = rank_roots(case, curve, rank)
    leaves = smoothing_cells(case, pts, tree, roots=roots)
    where = leaves.centres
    group_all, group_centres = (volumetric_groups(case, pts, tree, where, leaves, roots) if projected
                                else (None, None))
    mine = _in_curve_order(curve, where, np.flatnonzero(_owner(curve, where, group_all, group_centres) == rank))
    own = np.sort(mine)
    build = octree.build_tree_cells if case.geometry.dim == 3 else smoothing.build_cells
    cells = build(case.geometry, qs.cells, ids=own, leaves=leaves)
    chosen = np.searchsorted(own, mine)  # the own cells (numbered as `own`) in curve order
    if qs.scheme == "smoothed":
        integration, per_cell = SmoothedIntegration(cells, case.geometry, qs.edge_order, chosen), 1
    else:
        integration = ConsistentGaussIntegration(cells, case.geometry, qs.order, qs.edge_order, chosen)
        per_cell = integration.points_per_cell
    unit_groups = None if group_all is None else np.repeat(group_all[mine], per_cell)
    return integration, _groups(unit_groups, group_centres), per_cell * comm.sum_over_ranks(len(mine))


def rank_roots(case, curve, rank):
    """The level-0 smoothing cells (bool, the grid of [quadrature] cells x subcells, or
    x 1 when refined) whose leaves this rank needs: those that may hold a leaf it
    owns, and their neighbours (their leaves decide how its cells' edges are cut)."""
    qs = case.quadrature
    grid = np.asarray(qs.cells) * (qs.subcells if qs.refine_to is None else 1)
    box = case.geometry
    return curve.grid_cells_reaching(rank, np.asarray(box.lower, dtype=float), box.lengths / grid, grid)


def _groups(group_of_unit, centres, units=None):
    """VolumetricGroups of a rank's units (group_of_unit[units] if units is given), or
    None without volumetric cells."""
    if group_of_unit is None:
        return None
    ids, of_unit = np.unique(group_of_unit if units is None else group_of_unit[units], return_inverse=True)
    return VolumetricGroups(of_unit, ids, centres[ids])


def smoothing_cells(case, pts, tree=None, refine_to=None, roots=None):
    """The leaves (core.smoothing.Leaves) of the case's smoothing cells, in the level-0
    cells `roots` (bool; default all): background cells split into sub-cells, or
    refined until no larger than refine_to (default: [quadrature] refine_to) times
    the local nodal spacing."""
    qs = case.quadrature
    refine_to = refine_to or qs.refine_to
    leaves = octree.tree_leaves if case.geometry.dim == 3 else smoothing.quadtree_leaves
    if refine_to is None:
        return leaves(case.geometry, qs.cells, qs.subcells, roots=roots)
    tree = tree or NodeTree(pts)
    cover = getattr(tree, "cover", lambda centres, radii: None)
    dim = pts.shape[1]
    k = min(spacing_neighbours(dim), getattr(tree, "total_nodes", tree.n))
    box = case.geometry

    def target(centres):
        """refine_to x the spacing at each centre (the same on every rank that refines it).
        The centres are searched in Hilbert order (a level's cells come child type by
        child type, spread over the whole region): measured on all levels of
        indentation_1000k's cells, 2,074,268 queries, 5.84 s in the sweep's order
        against 3.06 s sorted (+0.57 s for the sort); the distances do not depend on it."""
        if len(centres) == 0:  # a rank that refines no level-0 cell
            return np.zeros(0)
        order = np.argsort(hilbert_keys(centres, np.asarray(box.lower, float), np.asarray(box.upper, float)))
        d_k = np.empty(len(centres))
        d_k[order] = tree.query(centres[order], k=k)[0].reshape(len(centres), -1)[:, -1]
        cover(centres, d_k)  # in the partition stage: the held nodes must hold these balls (ghost_layer)
        return refine_to * characteristic_length(d_k, k, dim)

    return leaves(case.geometry, qs.cells, 1, target, roots)


def volumetric_groups(case, pts, tree, points, leaves, roots=None):
    """(group of each integration point or smoothing cell, group centres) of the projected
    formulation, or (None, None): a uniform grid of volumetric cells, or a quadtree
    refined to [formulation] refine_to x the local spacing that the smoothing cells
    (`leaves`, one per point, in the level-0 cells `roots`) refine."""
    fs = case.formulation
    if fs.type != "projected":
        return None, None
    if fs.refine_to is None:
        return (volumetric.background_cell_of(points, case.geometry, fs.cells),
                volumetric.background_cell_centres(case.geometry, fs.cells))
    coarse = smoothing_cells(case, pts, tree, fs.refine_to, roots)
    return smoothing.containing_cell(coarse, leaves), coarse.centres


def _in_curve_order(curve, points, ids):
    """`ids` sorted along the partition's Hilbert curve by their `points`, so that
    consecutive chunks of them are compact in space."""
    keys = hilbert_keys(points[ids], curve.lower, curve.upper)
    return ids[np.argsort(keys, kind="stable")]


def _owner(curve, points, groups, group_centres):
    """Rank integrating each point: by its own position, or (projected formulation) by
    its volumetric group's centre, so that each group lives on one rank."""
    if groups is None:
        return curve.owner_of_points(points)
    return curve.owner_of_points(group_centres)[groups]
