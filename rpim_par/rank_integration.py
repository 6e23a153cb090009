"""The integration each rank does: the case's Gauss points or smoothing cells
(core.integration), the volumetric cells (groups) of the projected formulation, and
the units of both that this rank integrates (collective: the smoothing refinement
splits its spacing queries over the ranks)."""

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from .core import octree, smoothing, volumetric
from .core.integration import ConsistentGaussIntegration, GaussIntegration, SmoothedIntegration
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


def rank_integration(case, pts, tree, part, rank, projected):
    """(this rank's integration, in Hilbert order; its VolumetricGroups or None; the
    number of units over all ranks)."""
    qs = case.quadrature
    if qs.scheme == "gauss":
        full = GaussIntegration(cell_quadrature(case.geometry, qs.cells, qs.order), case.geometry,
                                qs.cells, qs.edge_order)
        cells = None
    else:
        cells = smoothing_cells(case, pts, tree)
        if qs.scheme == "smoothed":
            full = SmoothedIntegration(cells, case.geometry, qs.edge_order)
        else:
            full = ConsistentGaussIntegration(cells, case.geometry, qs.order, qs.edge_order)
    where = full.locations
    group_all, group_centres = volumetric_groups(case, pts, tree, where, cells) if projected else (None, None)
    mine = _in_curve_order(part, where, np.flatnonzero(_owner(part, where, group_all, group_centres) == rank))
    groups = None
    if projected:
        ids, of_unit = np.unique(group_all[mine], return_inverse=True)
        groups = VolumetricGroups(of_unit, ids, group_centres[ids])
    return full.subset(mine), groups, len(full)


def smoothing_cells(case, pts, tree=None, refine_to=None):
    """The smoothing cells of the case: background cells split into sub-cells, or
    refined until no larger than refine_to (default: [quadrature] refine_to) times
    the local nodal spacing."""
    qs = case.quadrature
    refine_to = refine_to or qs.refine_to
    build = octree.build_tree_cells if case.geometry.dim == 3 else smoothing.build_cells
    if refine_to is None:
        return build(case.geometry, qs.cells, qs.subcells)
    tree = tree or cKDTree(pts)
    dim = pts.shape[1]
    k = min(spacing_neighbours(dim), len(pts))

    def target(centres):
        """refine_to x the spacing at each centre; the k-d tree queries are split
        over the ranks (every rank builds the same cells)."""
        share = np.array_split(np.arange(len(centres)), comm.size())[comm.rank()]
        d, _ = tree.query(centres[share], k=k)
        spacing = np.concatenate(comm.allgather(characteristic_length(d.reshape(len(share), -1)[:, -1], k, dim)))
        return refine_to * spacing

    return build(case.geometry, qs.cells, 1, target)


def volumetric_groups(case, pts, tree, points, cells):
    """(group of each integration point or smoothing cell, group centres) of the projected
    formulation, or (None, None): a uniform grid of volumetric cells, or a quadtree
    refined to [formulation] refine_to x the local spacing that the smoothing cells refine."""
    fs = case.formulation
    if fs.type != "projected":
        return None, None
    if fs.refine_to is None:
        return (volumetric.background_cell_of(points, case.geometry, fs.cells),
                volumetric.background_cell_centres(case.geometry, fs.cells))
    coarse = smoothing_cells(case, pts, tree, fs.refine_to)
    of_cell = smoothing.containing_cell(coarse, cells)
    if len(points) != cells.ncells:  # units are points inside the cells (consistent Gauss)
        of_cell = np.repeat(of_cell, len(points) // cells.ncells)
    return of_cell, coarse.centres


def _in_curve_order(part, points, ids):
    """`ids` sorted along the partition's Hilbert curve by their `points`, so that
    consecutive chunks of them are compact in space."""
    keys = hilbert_keys(points[ids], part.lower, part.upper)
    return ids[np.argsort(keys, kind="stable")]


def _owner(part, points, groups, group_centres):
    """Rank integrating each point: by its own position, or (projected formulation) by
    its volumetric group's centre, so that each group lives on one rank."""
    if groups is None:
        return part.owner_of_points(points)
    return part.owner_of_points(group_centres)[groups]
