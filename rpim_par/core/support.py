"""Support domains: which nodes enter the interpolation at each evaluation point.

Two rules, both with a k-d tree:
- 'nearest': the n_support nearest nodes;
- 'radius':  every node within r_s = alpha_s * h(x), at least n_support of them,
  where h(x) is the local nodal spacing from Eq. (7) of the paper applied to the
  3^dim nearest nodes (9 in 2D, 27 in 3D).
The characteristic length d_c of each point follows Eq. (7) on its support:
d_c = sqrt(A_s) / (sqrt(n) - 1), with A_s = pi r_s^2 the area of the support circle;
in 3D its analogue d_c = V_s^(1/3) / (n^(1/3) - 1), V_s = 4/3 pi r_s^3 the support
ball's volume (n nodes spread evenly over a cube of that volume are 1/(n^(1/3) - 1)
of its side apart, as the 2D rule is for a square).

Ties: nodes equally far from a point (to the last bit: common on lattices, where half
of the smoothing-cell edge points have their 8th and 9th nearest nodes at the same
distance) are taken in a fixed order made from their coordinates (tie_order), and
every support lists its nodes by (distance, that order).  A k-d tree alone breaks
ties by its internal layout, so its leaf size, or a tree over a rank's own nodes,
would change the supports; with this rule any tree over a node set that holds a
point's support gives the same support, whatever the nodes' numbering
(tests/test_support_ties.py).
"""

import itertools
from dataclasses import dataclass

import numpy as np

from . import kernel_choice
from .shape import KERNEL_AFTER_POINTS

SPACING_NEIGHBOURS = 9  # in 2D; 3D: SPACING_NEIGHBOURS_3D (a 3 x 3 (x 3) block of lattice nodes)
SPACING_NEIGHBOURS_3D = 27
# neighbours queried beyond the k-th to see whether it ties (doubled where it does),
# by dimension.  Measured on the smoothing-cell edge points as a run searches them
# (`benchmarks/support_ties.py --margins`: NodeTree, the compiled selection, best of
# 3, 2026-12-22): indentation_0200k (k = 8, 51.6% of the points tie at the k-th
# node), margins 1 / 2 / 3 / 4 / 6 / 8: 1.38 / 0.62 / 0.66 / 0.70 / 0.81 / 0.90 s;
# punch3d_0086k (k = 16, 10.0% tie): 1.19 / 0.94 / 0.90 / 0.90 / 0.97 / 1.08 s;
# indentation_3d: 0.054 / 0.038 / 0.037 / 0.037 / 0.040 / 0.043 s (every margin gives
# the same supports).  They were 4 and 8, measured with cKDTree and the numpy selection.
TIE_MARGIN = {2: 2, 3: 4}
# A tree's k-nearest query may leave out a node a few ulps closer than the last one it
# returns (its pruning compares rounded box distances; seen with pykdtree at a point
# of punch3d_0086k: its 16th and 17th nearest nodes are equally far, a third one 1
# ulp farther, and the k = 17 query returned that third one, not the 17th).  Such a
# miss can only be within a few ulps of the last distance, so the first k are exact
# when the last one returned is farther than the k-th by more than this (relative);
# otherwise the point is queried again with a wider margin, as for an exact tie.
NEAR_TIE = 1e-12
# batch_nearest's bucket grid (core.grid_kernel): batches of at least this many
# points; the k-th distance taken at BATCH_SAMPLES of them; the ball about the batch
# reaches BATCH_REACH of the largest beyond the batch; buckets BATCH_CELL of their
# median wide, at most BATCH_BUCKETS_PER_POINT a point; a point searches at most
# BATCH_RINGS rings.  The bucket width was measured (`benchmarks/support_ties.py
# --batches` on indentation_0200k / punch3d_0086k, 2026-12-22: 0.45 / 0.6 / 0.8 / 1.05
# k-th distances 1.20 / 1.35 / 1.30 / 1.34x the tree's search in 2D, 1.20 / 1.54 /
# 1.08 / 1.09x in 3D); the other bounds only keep a batch's cost bounded (any point
# the grid does not answer is searched in the tree): with them the grid answered
# every edge point in 2D and 96.6% in 3D (one batch of 29 too spread out).
BATCH_MIN_POINTS = 512
BATCH_SAMPLES = 16
BATCH_REACH = 3.0
BATCH_CELL = 0.6
BATCH_BUCKETS_PER_POINT = 16
BATCH_RINGS = 6
# The selection of the k nearest under the tie rule runs compiled (core.support_kernel)
# where the shape functions do (core.shape.kernel's rule: in 3D, and in 2D once a
# process has searched KERNEL_AFTER_POINTS points), so it never adds numba's import.
_searched = [0]  # points this process has searched on the numpy path


def spacing_neighbours(dim):
    """Nodes whose distance gives the local spacing h(x) (Eq. 7): 3^dim."""
    return SPACING_NEIGHBOURS if dim == 2 else SPACING_NEIGHBOURS_3D


@dataclass(frozen=True)
class Supports:
    """Supports of npoints evaluation points.

    index:  (npoints, nmax) int64 node ids, padded with -1
    count:  (npoints,) number of nodes in each support
    radius: (npoints,) support radius r_s (length)
    dc:     (npoints,) characteristic length d_c (length)
    """

    index: np.ndarray
    count: np.ndarray
    radius: np.ndarray
    dc: np.ndarray

    def __len__(self):
        return self.index.shape[0]

    def subset(self, rows):
        """Supports of the points `rows` (index array or slice), padding trimmed."""
        count = self.count[rows]
        width = int(count.max()) if count.size else 1
        return Supports(self.index[rows, :width], count, self.radius[rows], self.dc[rows])


def characteristic_length(radius, count, dim=2):
    """Eq. (7): d_c = sqrt(A_s) / (sqrt(n) - 1) with A_s = pi r^2 in 2D;
    d_c = V_s^(1/3) / (n^(1/3) - 1) with V_s = 4/3 pi r^3 in 3D."""
    if dim == 3:
        return np.cbrt(4.0 / 3.0 * np.pi) * radius / (np.cbrt(count) - 1.0)
    return np.sqrt(np.pi) * radius / (np.sqrt(count) - 1.0)


def tie_order(coordinates):
    """(...,) uint64 keys that order equally far nodes, from their coordinates
    (..., dim): a fixed scramble of the coordinates' bits (splitmix64's mixing), so
    the order of two nodes depends on the nodes alone, not on how they are numbered
    (the generator's sweep, a rank's local numbering, a reordered input) nor on the
    tree.  Not their numbers, nor a sweep of their coordinates: the smaller number
    first took the tied nodes on one side (measured on the 3D block, the mean offset of
    a support's centroid: 8.9% of d_k toward -x, against at most 1.2% for the k-d
    tree's order and 1.6% for this one; benchmarks/support_ties.py)."""
    bits = (np.asarray(coordinates, dtype=np.float64) + 0.0).view(np.uint64)  # + 0.0: -0.0 as 0.0
    key = np.full(bits.shape[:-1], 0x9E3779B97F4A7C15, dtype=np.uint64)
    for axis in range(bits.shape[-1]):
        key = (key ^ bits[..., axis]) * np.uint64(0xBF58476D1CE4E5B9)
        key ^= key >> np.uint64(31)
    return key


def nearest_nodes(tree, points, k, margin=None, keys=None):
    """(dist, index), each (npoints, k): the k nearest nodes of each point among the
    cKDTree `tree`'s nodes, a tie at the k-th distance broken by tie_order of the
    nodes' coordinates, each row in (distance, tie_order) order: the same nodes from
    any tree over any node set that holds them.  k + margin neighbours are queried
    (margin: TIE_MARGIN by dimension unless given; keys: tie_order(tree.data), if
    computed once for many searches);
    points whose k-th distance ties the last of them, or comes within NEAR_TIE of
    it, are queried again with the margin doubled, until a clearly farther node (or
    every node) closes the tie."""
    nnodes, npoints = tree.n, len(points)
    kq = min(k + (TIE_MARGIN[tree.m] if margin is None else margin), nnodes)
    dist, index = tree.query(points, k=kq)
    dist, index = dist.reshape(npoints, kq), index.reshape(npoints, kq)
    compiled = _kernel(tree.m) if keys is not None else None
    if compiled is not None:
        near_dist, near_index = compiled.select_nearest(dist, index.astype(np.int64, copy=False), keys, k)
    else:
        _searched[0] += npoints
        near_dist, near_index = _select_nearest(tree, dist, index.astype(np.int64), k, keys)
    if kq < nnodes:
        open_tie = np.flatnonzero(dist[:, kq - 1] <= dist[:, k - 1] * (1.0 + NEAR_TIE))
        if open_tie.size:
            near_dist[open_tie], near_index[open_tie] = nearest_nodes(tree, points[open_tie], k, 2 * kq, keys)
    return near_dist, near_index


def batch_nearest(tree, points, k, keys=None):
    """nearest_nodes(tree, points, k, keys=keys), the same (dist, index) to the bit,
    for a compact batch of points (those of a chunk of cells): where the compiled
    kernels are in use (_kernel) and keys are given, the nodes within a ball about
    the batch are put in a bucket grid and searched by core.grid_kernel; a point
    the grid cannot answer exactly (BATCH_RINGS rings, or beyond the ball) and a
    batch too spread out for the grid (more than BATCH_BUCKETS_PER_POINT buckets a
    point) go to the tree."""
    npoints, dim = len(points), tree.m
    grid = _grid_kernel(dim) if keys is not None and npoints >= BATCH_MIN_POINTS and k < tree.n else None
    if grid is None:
        return nearest_nodes(tree, points, k, keys=keys)
    points = np.ascontiguousarray(points, dtype=np.float64)
    # column by column: numpy's reductions along axis 0 of an (n, 2) array are ~30x slower
    low, high = np.array([c.min() for c in points.T]), np.array([c.max() for c in points.T])
    centre = 0.5 * (low + high)
    sample = points[np.linspace(0, npoints - 1, BATCH_SAMPLES).astype(np.int64)]
    d_k = tree.query(sample, k=k)[0].reshape(len(sample), -1)[:, -1]  # the k-th distance here and there
    radius = 0.5 * float(np.sqrt(np.sum((high - low) ** 2))) + BATCH_REACH * float(d_k.max())
    cell = BATCH_CELL * float(np.median(d_k))
    per_axis = int(2.0 * radius / cell) + 2 if cell > 0.0 else 0
    if cell <= 0.0 or float(per_axis) ** dim > BATCH_BUCKETS_PER_POINT * npoints:
        return nearest_nodes(tree, points, k, keys=keys)
    candidates = np.asarray(tree.query_ball_point(centre, radius, return_sorted=False), dtype=np.int64)
    shape = np.array([per_axis] * dim + [1] * (3 - dim), dtype=np.int64)
    reach = radius - np.sqrt(_squared_norms(points - centre))
    dist, index = np.empty((npoints, k)), np.empty((npoints, k), dtype=np.int64)
    found = np.empty(npoints, dtype=np.bool_)
    n_found = grid.grid_nearest(np.ascontiguousarray(tree.data), candidates, points, keys, int(k), centre - radius,
                                cell, shape, BATCH_RINGS, reach, dist, index, found)
    if n_found < npoints:
        rest = np.flatnonzero(~found)
        dist[rest], index[rest] = nearest_nodes(tree, points[rest], k, keys=keys)
    return dist, index


def _squared_norms(x):
    """(n,) the squared norms of the rows of x (n, dim), the squares summed column by
    column as np.sum(x**2, axis=1) sums them (the same bits; ~3x faster for dim 2-3)."""
    out = x[:, 0] * x[:, 0]
    for a in range(1, x.shape[1]):
        out += x[:, a] * x[:, a]
    return out


def _grid_kernel(dim):
    """core.grid_kernel where the selection's kernel is used (_kernel), else None."""
    if _kernel(dim) is None:
        return None
    return kernel_choice.compiled(lambda: kernel_choice.load("grid_kernel"), True)


def _kernel(dim):
    """core.support_kernel when the selection uses it (see _searched), else None."""
    pays = dim != 2 or _searched[0] >= KERNEL_AFTER_POINTS or kernel_choice.ahead_of_time("support_kernel")
    return kernel_choice.compiled(lambda: kernel_choice.load("support_kernel"), pays)


def _select_nearest(tree, dist, index, k, keys):
    """nearest_nodes' selection in numpy (the reference of core.support_kernel): the
    first k of the tree's neighbours (npoints, kq) in (distance, tie_order) order."""
    kq = dist.shape[1]
    near_dist, near_index = dist[:, :k].copy(), index[:, :k].copy()
    # rows with two equal distances among the first k + 1: their order (or their
    # k-th node) is the tree's; the others are already in distance order
    tied = np.flatnonzero(np.any(dist[:, 1:min(k + 1, kq)] == dist[:, :min(k, kq - 1)], axis=1))
    if tied.size:
        d, i = dist[tied], index[tied]
        order = np.lexsort((tie_order(tree.data[i]) if keys is None else keys[i], d), axis=1)[:, :k]
        near_dist[tied], near_index[tied] = np.take_along_axis(d, order, 1), np.take_along_axis(i, order, 1)
    return near_dist, near_index


def find_supports(tree, points, rule, n_support, alpha_s=None, keys=None):
    """Supports of `points` (npoints, dim) among the nodes of the cKDTree `tree`
    (indices into its nodes; ties and keys as in nearest_nodes)."""
    points = np.asarray(points, dtype=float)
    nnodes, dim = tree.n, tree.m
    k_min = min(n_support, nnodes)
    if rule == "nearest":
        dist, index = batch_nearest(tree, points, k_min, keys=keys)
        count = np.full(len(points), index.shape[1], dtype=np.int64)
        radius = dist[:, -1]
    elif rule == "radius":
        d_near, _ = tree.query(points, k=min(spacing_neighbours(dim), nnodes))
        d_near = d_near.reshape(len(points), -1)
        spacing = characteristic_length(d_near[:, -1], d_near.shape[1], dim)
        r_s = alpha_s * spacing
        inside = tree.query_ball_point(points, r_s, return_length=True)
        k = int(min(max(int(np.max(inside, initial=0)), k_min), nnodes))
        dist, index = batch_nearest(tree, points, k, keys=keys)
        keep = (dist <= r_s[:, None]) | (np.arange(k)[None, :] < k_min)
        index = np.where(keep, index, -1)
        count = keep.sum(axis=1)
        radius = np.where(keep, dist, 0.0).max(axis=1)
        radius = np.maximum(radius, r_s)
    else:
        raise ValueError(f"unknown support rule {rule!r}")
    # Radius of a support that is a single node is zero; keep d_c finite.
    radius = np.where(radius > 0.0, radius, 1.0)
    dc = characteristic_length(radius, np.maximum(count, 2), dim)
    return Supports(index, count, radius, dc)


def support_reach(tree, centres, half_widths, rule, n_support, alpha_s=None):
    """(n,) radius about each of `centres` (n, dim) that holds the support of every
    point within half_widths (n,) of it (a cell's centre and half-diagonal; 0 for a
    point).  The k-th neighbour distance d_k is 1-Lipschitz in the point, so a point
    x within a of c has d_k(x) <= d_k(c) + a and its support within d_k(c) + 2a of c;
    the radius rule's r_s = alpha_s h(x) grows at most alpha_s h'(d_9) times as fast.
    A tree over only the nodes within these balls finds the same supports as the
    tree over all nodes (the tie rule, nearest_nodes)."""
    centres = np.asarray(centres, dtype=float)
    a = np.asarray(half_widths, dtype=float)
    nnodes, dim = getattr(tree, "total_nodes", tree.n), tree.m
    k_min = min(n_support, nnodes)
    k_near = min(spacing_neighbours(dim), nnodes) if rule == "radius" else k_min
    d, _ = tree.query(centres, k=max(k_min, k_near))
    d = d.reshape(len(centres), -1)
    reach = d[:, k_min - 1] + a
    if rule == "radius":
        slope = alpha_s * characteristic_length(1.0, k_near, dim)  # r_s per unit of d_9
        reach = np.maximum(reach, slope * (d[:, k_near - 1] + a))
    # the margin: the distances are compared in floating point, the balls' own tests too
    return (reach + a) * (1.0 + 1e-9) + 1e-12 * np.abs(centres).max(initial=1.0)


def nodes_within(tree, centres, radii, block=1 << 14):
    """Sorted ids (into the tree's nodes) of every node within radii (n,) of some of
    `centres` (n, dim), `block` balls at a time (scipy returns Python lists)."""
    held = np.zeros(tree.n, dtype=bool)
    for start in range(0, len(centres), block):
        lists = tree.query_ball_point(centres[start:start + block], radii[start:start + block])
        held[np.fromiter(itertools.chain.from_iterable(lists), dtype=np.int64)] = True
    return np.flatnonzero(held)
