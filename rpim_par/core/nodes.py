"""Node-set generators on a box (core.geometry.Box; grid and jittered in 2D and 3D,
the graded ones in 2D; node files are read by io/node_files.py).
Every generator is deterministic (seeded), so all ranks build the same node set in
the same order."""

import numpy as np
from .spatial import cKDTree


def grid(box, n):
    """Regular n[0] x n[1] (x n[2]) grid; x varies fastest, then y (then z)."""
    axes = [np.linspace(lo, hi, count) for lo, hi, count in zip(box.lower, box.upper, n)]
    mesh = np.meshgrid(*axes[::-1], indexing="ij")[::-1]  # last axis slowest
    return np.column_stack([g.ravel() for g in mesh])


def graded(rectangle, n, ratio, toward, jitter=0.0, seed=0):
    """Tensor grid whose spacing shrinks geometrically toward the sides named in
    `toward` (e.g. ('right', 'top')): along axis i the spacing next to that side is
    1/ratio[i] times the spacing at the opposite side.  With jitter > 0 every node
    moves by up to `jitter` times its smaller adjacent spacing (boundary nodes
    along their side only, corners not at all)."""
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
    gx, gy = np.meshgrid(axes[0], axes[1], indexing="xy")
    pts = np.column_stack([gx.ravel(), gy.ravel()])
    if jitter > 0.0:
        pts = _perturb(pts, _local_spacing(axes), rectangle, jitter, seed)
    return pts


def _perturb(pts, spacing, box, jitter, seed):
    """Move points by uniform offsets of up to jitter * spacing (npoints, dim); points
    on a side move only along it."""
    rng = np.random.default_rng(seed)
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


def expanding(rectangle, h0, fine, growth, toward, jitter=0.0, seed=0):
    """Tensor grid fine (spacing h0[i]) within fine[i] of the sides in `toward`, coarsening
    geometrically (factor growth[i]) away from them; enlarging the rectangle adds
    coarse nodes and keeps the fine region unchanged."""
    axes = []
    for axis, (lo, hi) in enumerate(((rectangle.x0, rectangle.x1), (rectangle.y0, rectangle.y1))):
        high = ("right", "top")[axis] in toward
        low = ("left", "bottom")[axis] in toward
        if not (high or low):
            n = max(2, int(round((hi - lo) / h0[axis])) + 1)
            axes.append(np.linspace(lo, hi, n))
        else:
            axes.append(expanding_axis(lo, hi, h0[axis], fine[axis], growth[axis], from_high=high))
    gx, gy = np.meshgrid(axes[0], axes[1], indexing="xy")
    pts = np.column_stack([gx.ravel(), gy.ravel()])
    if jitter > 0.0:
        pts = _perturb(pts, _local_spacing(axes), rectangle, jitter, seed)
    return pts


def _local_spacing(axes):
    """(npoints, 2) smaller adjacent spacing of each tensor-grid node."""
    spacing = []
    for a in axes:
        h = np.diff(a)
        spacing.append(np.minimum(np.concatenate([[h[0]], h]), np.concatenate([h, [h[-1]]])))
    hx, hy = np.meshgrid(spacing[0], spacing[1], indexing="xy")
    return np.column_stack([hx.ravel(), hy.ravel()])


def quadtree(rectangle, h0, slope, focus, h_max=None):
    """Corners of a quadtree of square-ish cells refined until each cell is no larger
    than h(x) = h0 + slope * (distance from x to the nearest focus point), capped at
    h_max.  Cells stay nearly square at every level, so the node set is locally
    isotropic however strong the grading (unlike tensor grids)."""
    focus = np.atleast_2d(np.asarray(focus, dtype=float))
    lx, ly = rectangle.x1 - rectangle.x0, rectangle.y1 - rectangle.y0
    h_top = min(lx, ly) if h_max is None else min(h_max, lx, ly)
    nx, ny = max(1, int(np.ceil(lx / h_top))), max(1, int(np.ceil(ly / h_top)))
    i, j = np.meshgrid(np.arange(nx), np.arange(ny), indexing="ij")
    lo = np.column_stack([rectangle.x0 + i.ravel() * lx / nx, rectangle.y0 + j.ravel() * ly / ny])
    size = np.array([lx / nx, ly / ny])
    leaves = []
    while len(lo):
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
    return _distinct_corners(rectangle, leaves)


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


def _distinct_corners(rectangle, leaves):
    """The distinct corners of the leaves, each where it first appears in the
    _corner_blocks order.  Each point is given one int64 key on a lattice of 1e-9 x
    the rectangle's size; the blocks are formed once for the keys and again only for
    the points kept, so that no array of all corners' coordinates (4 per leaf) exists
    (measured, 999,767 nodes, tracemalloc: the generator's peak +281 MB with it, +159 MB
    without; the nodes themselves are 15 MB)."""
    origin, unit = np.array([rectangle.x0, rectangle.y0]), 1e-9 * rectangle.size

    def points(c, offset):
        return c if offset is None else c + offset

    def lattice(c, offset):
        return np.round((points(c, offset) - origin) / unit).astype(np.int64)

    width = max(int(lattice(c, offset)[:, 1].max()) for c, offset in _corner_blocks(leaves)) + 1
    keys = np.concatenate([k[:, 0] * width + k[:, 1] for k in (lattice(c, o) for c, o in _corner_blocks(leaves))])
    _, first = np.unique(keys, return_index=True)  # one int64 per point (< 2^61)
    del keys
    kept = np.sort(first)
    out, start = [], 0
    for c, offset in _corner_blocks(leaves):
        lo, hi = np.searchsorted(kept, [start, start + len(c)])
        out.append(points(c[kept[lo:hi] - start], offset))
        start += len(c)
    return np.concatenate(out)


def jittered(box, n, jitter, seed):
    """Regular grid with every node moved by a uniform random offset of up to
    `jitter` times the local spacing; boundary nodes move only along their side
    and corners stay put, so the boundary is still sampled exactly."""
    pts = grid(box, n)
    h = box.lengths / (np.asarray(n) - 1)
    return _perturb(pts, np.tile(h, (len(pts), 1)), box, jitter, seed)


def coincident_pairs(nodes, tol):
    """Pairs (k, 2) of node ids closer than tol."""
    return np.array(sorted(cKDTree(nodes).query_pairs(tol)), dtype=np.int64).reshape(-1, 2)
