"""Node-set generators on a box (core.geometry.Box; grid and jittered in 2D and 3D,
the graded ones in 2D; node files are read by io/node_files.py).
Every generator is deterministic (seeded), so all ranks build the same node set in
the same order; the tensor grids (grid, jittered, graded, expanding) also any range
of it (rows), the trees (quadtree, octree) a rank's share of the regions."""

import numpy as np

from .cell_grid import rank_regions
from .ordering import hilbert_keys
from .spatial import cKDTree
from .support import tie_order


def tensor_rows(axes, rows=None):
    """Nodes rows[0]..rows[1]-1 (default all) of the tensor grid of `axes` (each
    (n_a,) coordinates), x varying fastest, then y (then z): (count, dim)."""
    counts = [len(a) for a in axes]
    lo, hi = (0, int(np.prod(counts))) if rows is None else rows
    i = np.arange(lo, hi, dtype=np.int64)
    out = np.empty((hi - lo, len(axes)))
    for a, axis in enumerate(axes):
        out[:, a] = axis[i % counts[a]]
        i = i // counts[a]
    return out


def tensor_count(axes):
    """The number of nodes of the tensor grid of `axes`."""
    return int(np.prod([len(a) for a in axes]))


def grid_axes(box, n):
    """The axes of the regular n[0] x n[1] (x n[2]) grid."""
    return [np.linspace(lo, hi, count) for lo, hi, count in zip(box.lower, box.upper, n)]


def grid(box, n, rows=None):
    """Regular n[0] x n[1] (x n[2]) grid; x varies fastest, then y (then z); rows
    (lo, hi): only nodes lo..hi-1 of it (tensor_rows)."""
    return tensor_rows(grid_axes(box, n), rows)


def graded(rectangle, n, ratio, toward, jitter=0.0, seed=0, rows=None):
    """Tensor grid whose spacing shrinks geometrically toward the sides named in
    `toward` (e.g. ('right', 'top')): along axis i the spacing next to that side is
    1/ratio[i] times the spacing at the opposite side.  With jitter > 0 every node
    moves by up to `jitter` times its smaller adjacent spacing (boundary nodes
    along their side only, corners not at all); rows as grid's."""
    return _jittered_rows(graded_axes(rectangle, n, ratio, toward), rectangle, jitter, seed, rows)


def graded_axes(rectangle, n, ratio, toward):
    """The axes of graded's tensor grid."""
    axes = []
    for axis, (lo, hi) in enumerate(((rectangle.x0, rectangle.x1), (rectangle.y0, rectangle.y1))):
        count, r = n[axis], ratio[axis]
        low_side, high_side = ("left", "right") if axis == 0 else ("bottom", "top")
        t = np.linspace(0.0, 1.0, count)
        if r != 1.0 and count > 2 and (low_side in toward or high_side in toward):
            g = r ** (-1.0 / (count - 2))  # ratio of successive spacings
            h = g ** np.arange(count - 1)
            t = np.concatenate([[0.0], np.cumsum(h)]) / h.sum()
            if low_side in toward:
                t = 1.0 - t[::-1]
        axes.append(lo + (hi - lo) * t)
    return axes


def _jittered_rows(axes, box, jitter, seed, rows):
    """tensor_rows(axes, rows), each moved by up to jitter times its smaller adjacent
    spacing (_perturb) where jitter > 0."""
    pts = tensor_rows(axes, rows)
    if jitter > 0.0:
        pts = _perturb(pts, _local_spacing(axes, rows), box, jitter, seed, 0 if rows is None else rows[0])
    return pts


def _perturb(pts, spacing, box, jitter, seed, first=0):
    """Move points by uniform offsets of up to jitter * spacing (npoints, dim) or
    (dim,); points on a side move only along it.  pts are the nodes first, first + 1,
    ... of a node set: their offsets are the seeded generator's draws for them (it is
    advanced past the earlier nodes' dim draws each), so a part of the set moves as
    it does in the whole."""
    rng = np.random.default_rng(seed)
    rng.bit_generator.advance(int(first) * pts.shape[1])  # one 64-bit draw per uniform double
    offset = rng.uniform(-jitter, jitter, size=pts.shape) * spacing
    tol = 1e-12 * box.size
    for axis in range(pts.shape[1]):
        on = (np.abs(pts[:, axis] - box.lower[axis]) < tol) | (np.abs(pts[:, axis] - box.upper[axis]) < tol)
        offset[on, axis] = 0.0
    return pts + offset


def expanding_axis(lo, hi, h0, fine, growth, from_high):
    """1D node coordinates on [lo, hi]: spacing h0 over a distance `fine` from one end
    (the high end if from_high), then growing by the factor `growth` per interval;
    the last interval is merged into its neighbour when shorter than half of it."""
    steps, pos, h = [], 0.0, h0
    length = hi - lo
    while pos < length - 1e-12 * length:
        steps.append(h)
        pos += h
        if pos >= fine - 1e-12 * length:
            h *= growth
    t = np.concatenate([[0.0], np.cumsum(steps)])
    if t[-1] - length > 0.5 * steps[-1] and len(t) > 2:
        t = t[:-1]
    t = t * (length / t[-1])
    x = lo + t
    return hi - t[::-1] if from_high else x


def expanding(rectangle, h0, fine, growth, toward, jitter=0.0, seed=0, rows=None):
    """Tensor grid fine (spacing h0[i]) within fine[i] of the sides in `toward`, coarsening
    geometrically (factor growth[i]) away from them; enlarging the rectangle adds
    coarse nodes and keeps the fine region unchanged; jitter as graded's, rows as
    grid's."""
    return _jittered_rows(expanding_axes(rectangle, h0, fine, growth, toward), rectangle, jitter, seed, rows)


def expanding_axes(rectangle, h0, fine, growth, toward):
    """The axes of expanding's tensor grid."""
    axes = []
    for axis, (lo, hi) in enumerate(((rectangle.x0, rectangle.x1), (rectangle.y0, rectangle.y1))):
        high = ("right", "top")[axis] in toward
        low = ("left", "bottom")[axis] in toward
        if not (high or low):
            n = max(2, int(round((hi - lo) / h0[axis])) + 1)
            axes.append(np.linspace(lo, hi, n))
        else:
            axes.append(expanding_axis(lo, hi, h0[axis], fine[axis], growth[axis], from_high=high))
    return axes


def _local_spacing(axes, rows=None):
    """(count, dim) smaller adjacent spacing of each tensor-grid node (rows as
    tensor_rows')."""
    spacing = []
    for a in axes:
        h = np.diff(a)
        spacing.append(np.minimum(np.concatenate([[h[0]], h]), np.concatenate([h, [h[-1]]])))
    return tensor_rows(spacing, rows)


def quadtree(rectangle, h0, slope, focus, h_max=None, region=None):
    """Corners of a quadtree of square-ish cells refined until each cell is no larger
    than h(x) = h0 + slope * (distance from x to the nearest focus point), capped at
    h_max.  Cells stay nearly square at every level, so the node set is locally
    isotropic however strong the grading (unlike tensor grids).  region: None (every
    corner, each where it first appears over the tree's levels) or (CellGrid, mask):
    only the corners whose lattice point (lattice_keys) lies in the mask's cells,
    from the cells that meet them: the same coordinates as those corners of the
    whole tree (quadtree_share)."""
    focus = np.atleast_2d(np.asarray(focus, dtype=float))
    lx, ly = rectangle.x1 - rectangle.x0, rectangle.y1 - rectangle.y0
    h_top = min(lx, ly) if h_max is None else min(h_max, lx, ly)
    nx, ny = max(1, int(np.ceil(lx / h_top))), max(1, int(np.ceil(ly / h_top)))
    i, j = np.meshgrid(np.arange(nx), np.arange(ny), indexing="ij")
    lo = np.column_stack([rectangle.x0 + i.ravel() * lx / nx, rectangle.y0 + j.ravel() * ly / ny])
    size = np.array([lx / nx, ly / ny])
    margin = 4 * LATTICE * rectangle.size  # a corner's lattice point may round across a region's side
    leaves = []
    while len(lo):
        if region is not None:  # the cells that may have a corner in the region (and so their children)
            lo = lo[region[0].boxes_meet(region[1], lo - margin, lo + size + margin)]
        centre = lo + 0.5 * size
        dist = np.min(np.linalg.norm(centre[:, None, :] - focus[None, :, :], axis=2), axis=1)
        target = h0 + slope * np.maximum(dist - 0.5 * np.hypot(*size), 0.0)
        split = max(size) > target
        if max(size) <= 0.5 * h0:  # finest level reached
            split[:] = False
        leaves.append((lo[~split], size.copy()))
        size = 0.5 * size
        lo = lo[split]
        lo = np.concatenate([lo, lo + [size[0], 0.0], lo + [0.0, size[1]], lo + size])
    return _distinct_corners(rectangle, leaves, region)


# The lattice on which corners are told apart, in units of the rectangle's size.
LATTICE = 1e-9

def quadtree_share(rectangle, h0, slope, focus, h_max, rank, nranks):
    """(this rank's share of quadtree(...)'s corners (n, 2), their tie_keys): those
    in its regions (core.cell_grid.rank_regions); every corner is in one rank's share."""
    pts = quadtree(rectangle, h0, slope, focus, h_max, region=rank_regions(rectangle, rank, nranks))
    return pts, tie_keys(rectangle, pts)


def lattice_keys(rectangle, points):
    """int64 (n,): the point on a lattice of LATTICE x the rectangle's size (its cell
    index, x major), the same for coordinates a few ulps apart."""
    unit = LATTICE * rectangle.size
    k = np.round((np.asarray(points) - [rectangle.x0, rectangle.y0]) / unit).astype(np.int64)
    return k[:, 0] * _lattice_width(rectangle) + k[:, 1]


def _lattice_width(rectangle):
    """Lattice points along y, with room for rounding (a key's x stride)."""
    return int(np.ceil((rectangle.y1 - rectangle.y0) / (LATTICE * rectangle.size))) + 2


def tie_keys(box, points):
    """int64 (n,) keys that order nodes of one Hilbert key (in_curve_order), from their
    coordinates alone: 2D lattice_keys, 3D core.support.tie_order (the lattice of
    1e-9 x the size needs more than 63 bits in 3D)."""
    if points.shape[1] == 2:
        return lattice_keys(box, points)
    return tie_order(points).view(np.int64)


def in_curve_order(box, points):
    """points (n, dim) in the case order of node sets made in parts (quadtree_share,
    octree.graded_share): along the Hilbert curve of their box
    (core.ordering.hilbert_keys), ties by tie_keys; the partition's order, so it
    does not depend on the number of ranks."""
    keys = hilbert_keys(points, points.min(axis=0), points.max(axis=0))
    return points[np.lexsort((tie_keys(box, points), keys))]


def _corner_blocks(leaves):
    """The leaves' corners as blocks (lower corners (n, 2), offset (2,) or None): each
    block's points are lower + offset, blocks in the order lower left, lower right,
    upper left, upper right of each level's leaves."""
    for c, s in leaves:
        if len(c):
            yield c, None
            yield c, np.array([s[0], 0.0])
            yield c, np.array([0.0, s[1]])
            yield c, s


def _distinct_corners(rectangle, leaves, region=None):
    """The distinct corners of the leaves, each where it first appears in the
    _corner_blocks order (in region's cells only, region as quadtree's).  Each point
    is given its lattice_keys; the blocks are formed once for the keys and again only
    for the points kept, so that no array of all corners' coordinates (4 per leaf)
    exists (measured, 999,767 nodes, tracemalloc: the generator's peak +281 MB with
    it, +159 MB without; the nodes themselves are 15 MB)."""

    def points(c, offset):
        return c if offset is None else c + offset

    blocks = list(_corner_blocks(leaves))
    if not blocks:
        return np.zeros((0, 2))
    keys = np.concatenate([lattice_keys(rectangle, points(c, o)) for c, o in blocks])
    unique, first = np.unique(keys, return_index=True)  # one int64 per point (< 2^61)
    del keys
    if region is not None:
        width, unit = _lattice_width(rectangle), LATTICE * rectangle.size
        at = np.column_stack([unique // width, unique % width]) * unit + [rectangle.x0, rectangle.y0]
        first = first[region[1].flat[region[0].cells_of(at)]]
    kept = np.sort(first)
    out, start = [], 0
    for c, offset in blocks:
        lo, hi = np.searchsorted(kept, [start, start + len(c)])
        out.append(points(c[kept[lo:hi] - start], offset))
        start += len(c)
    return np.concatenate(out)


def jittered(box, n, jitter, seed, rows=None):
    """Regular grid with every node moved by a uniform random offset of up to
    `jitter` times the local spacing; boundary nodes move only along their side
    and corners stay put, so the boundary is still sampled exactly; rows as grid's."""
    pts = grid(box, n, rows)
    h = box.lengths / (np.asarray(n) - 1)
    return _perturb(pts, h, box, jitter, seed, 0 if rows is None else rows[0])


def coincident_pairs(nodes, tol):
    """Pairs (k, 2) of node ids closer than tol."""
    return np.array(sorted(cKDTree(nodes).query_pairs(tol)), dtype=np.int64).reshape(-1, 2)
