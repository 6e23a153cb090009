"""The nodes a rank's supports can reach (issue #14, docs/architecture.md "Next:
rank-local nodes"): each rank's discretisation keeps a k-d tree over these nodes
only, and finds the same supports as the tree over all nodes (core.support's tie
rule makes a support independent of the tree and of the nodes' numbering).

What a rank evaluates shape functions at: its integration units (smoothing cells,
their edge and Gauss points, or Gauss points), the boundary-load points of its share,
its owned nodes (stress recovery, finite-strain fields) and, on rank 0, the probes.
These are grouped into blocks of BLOCK consecutive ones (in curve order, so a block
is compact), and each block's bounding box gives a ball that holds every support of
any point in it (core.support.support_reach); the nodes in the balls are the rank's.
"""

import numpy as np
from .core.spatial import cKDTree

from .core.support import nodes_within, support_reach

# Units or points per ball: fewer balls for a thicker ghost layer.  Measured on
# scaling/indentation_0200k, 2 ranks (owned 99,998 each; with other runs on the
# machine): 64 per ball, 111,343 nodes held in 0.50 s; 16, 106,039 in 0.60-0.70 s;
# 4, 103,171 nodes (3.1 s, measured when every ball was still searched).
BLOCK = 32


def block_boxes(lower, upper, block=BLOCK):
    """(centres, half-diagonals) of the bounding boxes of consecutive `block` boxes
    [lower, upper] (n, dim)."""
    n = len(lower)
    if n == 0:
        return np.zeros((0, lower.shape[1])), np.zeros(0)
    starts = np.arange(0, n, block)
    lo, hi = np.minimum.reduceat(lower, starts, axis=0), np.maximum.reduceat(upper, starts, axis=0)
    return 0.5 * (lo + hi), 0.5 * np.linalg.norm(hi - lo, axis=1)


def cell_boxes(cells, chosen):
    """(lower, upper) (len(chosen), dim) of the smoothing cells `chosen` (in that
    order), from the ends of their boundary segments (faces in 3D)."""
    order = np.argsort(chosen, kind="stable")
    ids = chosen[order]
    inc = cells.incidences(ids)
    seg = cells.inc_seg[inc]
    lo = np.minimum(cells.seg_start[seg], cells.seg_end[seg])
    hi = np.maximum(cells.seg_start[seg], cells.seg_end[seg])
    starts = np.searchsorted(cells.inc_cell[inc], ids)
    lower, upper = np.empty((len(ids), cells.dim)), np.empty((len(ids), cells.dim))
    lower[order], upper[order] = np.minimum.reduceat(lo, starts, axis=0), np.maximum.reduceat(hi, starts, axis=0)
    return lower, upper


def unit_boxes(integration):
    """(lower, upper) of the integration's units: the cells of a smoothing or
    consistent-Gauss integration, the points of a Gauss one (zero-size boxes)."""
    cells = getattr(integration, "cells", None)
    if cells is not None and hasattr(cells, "incidences"):
        return cell_boxes(cells, integration.chosen)
    points = integration.locations
    return points, points


def _cover(case, tree, boxes, balls, radii):
    """In the partition stage (tree a ghost_layer.CoveredTree): record whether the held
    nodes hold every support of the boxes (a list of (lower, upper), each (n, dim)),
    whose blocks of BLOCK have the balls (centres, _) and `radii` (all lists' balls
    in order).  A block whose ball reaches out is checked box by box: a box's own
    ball is smaller than its block's."""
    rp = case.rpim
    first = 0
    for (lo, hi), (centres, _) in zip(boxes, balls):
        out = np.flatnonzero(~tree.holds(centres, radii[first:first + len(centres)]))
        first += len(centres)
        if len(out):
            units = (out[:, None] * BLOCK + np.arange(BLOCK)).ravel()
            units = units[units < len(lo)]
            c, a = 0.5 * (lo[units] + hi[units]), 0.5 * np.linalg.norm(hi[units] - lo[units], axis=1)
            tree.cover(c, support_reach(tree, c, a, rp.support, rp.n_support, rp.alpha_s))


def support_nodes(case, disc, integration, points, owned):
    """Sorted ids (into disc's nodes) of every node that a support of this rank can
    hold: of its integration units, of its share of the boundary loads' points and of
    `points` (a list of (npoints, dim)): its owned nodes, and on rank 0 the probes
    (the driver's);
    owned: the positions (into disc's nodes) of its owned nodes, which are kept.  Only the balls that reach
    a node of another rank are searched, on a tree over those nodes near the rank."""
    rp = case.rpim
    boxes = [unit_boxes(integration)] + [(p, p) for p in points]
    for side in sorted({t.side for t in case.tractions}):
        quad = integration.boundary(side)
        boxes.append((quad.points, quad.points))
    boxes = [(np.asarray(lo, float), np.asarray(hi, float)) for lo, hi in boxes]
    balls = [block_boxes(lo, hi) for lo, hi in boxes]
    centres = np.concatenate([c for c, _ in balls])
    half = np.concatenate([a for _, a in balls])
    radii = support_reach(disc.tree, centres, half, rp.support, rp.n_support, rp.alpha_s)
    _cover(case, disc.tree, boxes, balls, radii)
    nodes = disc.nodes
    foreign = np.ones(len(nodes), dtype=bool)
    foreign[owned] = False
    if len(centres):
        lo, hi = (centres - radii[:, None]).min(axis=0), (centres + radii[:, None]).max(axis=0)
        foreign &= np.all((nodes >= lo) & (nodes <= hi), axis=1)
    foreign = np.flatnonzero(foreign)
    if len(foreign) == 0 or len(centres) == 0:
        return np.sort(owned)
    near = cKDTree(nodes[foreign])
    reaches_out = near.query(centres, k=1)[0] <= radii
    ghosts = foreign[nodes_within(near, centres[reaches_out], radii[reaches_out])]
    return np.union1d(owned, ghosts)
