"""Compiled (numba) k nearest nodes of a compact batch of points from a bucket grid
over the nodes near them (core.support.batch_nearest builds the grid's inputs; the
k-d tree search core.support.nearest_nodes is the reference).

The candidates (every node within a ball that holds the batch) are counting-sorted
into the buckets of a uniform grid; each point searches the buckets ring by ring
(Chebyshev rings around its own bucket) and keeps its k nearest under the tie rule,
in (distance, tie key) order.  It stops once every unsearched bucket is farther than
its k-th distance, so every node at that distance has been seen: the rule's k
nearest, with the tree's distances (the squared differences summed axis by axis,
then the square root) to the last bit.  A point is marked not found where that
needs more than max_ring rings, or where its k-th distance reaches out of the
candidates' ball (its caller searches the tree for those).
"""

import numpy as np
from .lazy_jit import njit  # numba's, or the build ahead of time (core.aot_kernels)

# the unsearched buckets' lower bound on the distance must exceed the k-th distance
# by this share of a bucket (coordinates and bucket edges round differently)
EDGE_SLACK = 1e-9
# a squared distance above (k-th distance)^2 times this cannot round to a distance at
# or below the k-th (the square and the square root each round by half an ulp)
SQUARE_SLACK = 1.0 + 1e-14


@njit(cache=True)
def _buckets(nodes, candidates, lower, cell, shape):
    """(start (nbuckets + 1,), member (m,)): the candidates counting-sorted by bucket,
    those of bucket b at member[start[b]:start[b + 1]] (buckets numbered row-major
    over shape (3,))."""
    dim = nodes.shape[1]
    bucket = np.empty(len(candidates), dtype=np.int64)
    start = np.zeros(shape[0] * shape[1] * shape[2] + 1, dtype=np.int64)
    at = np.zeros(3, dtype=np.int64)
    for t in range(len(candidates)):
        c = candidates[t]
        for a in range(dim):
            at[a] = min(max(int((nodes[c, a] - lower[a]) / cell), 0), shape[a] - 1)
        bucket[t] = (at[0] * shape[1] + at[1]) * shape[2] + at[2]
        start[bucket[t] + 1] += 1
    for b in range(len(start) - 1):
        start[b + 1] += start[b]
    fill = start[:-1].copy()
    member = np.empty(len(candidates), dtype=np.int64)
    for t in range(len(candidates)):
        member[fill[bucket[t]]] = candidates[t]
        fill[bucket[t]] += 1
    return start, member


@njit(cache=True)
def _offer(c, d, key, k, n, near_d, near_i, near_key):
    """Node c at distance d (tie key `key`) into the n (< k, or k) nearest so far,
    kept in (distance, key) order; returns their new number."""
    if n == k and (d > near_d[k - 1] or (d == near_d[k - 1] and key > near_key[k - 1])):
        return n
    m = n if n < k else k - 1
    while m > 0 and (near_d[m - 1] > d or (near_d[m - 1] == d and near_key[m - 1] > key)):
        near_d[m], near_i[m], near_key[m] = near_d[m - 1], near_i[m - 1], near_key[m - 1]
        m -= 1
    near_d[m], near_i[m], near_key[m] = d, c, key
    return n + 1 if n < k else n


@njit(cache=True)
def _face_gap(q, home, ring, lower, cell, count):
    """Along one axis: the distance from coordinate q to the nearer face of the block
    of buckets home - ring .. home + ring (of `count`), inf on a side at the grid's
    own face (nothing beyond it)."""
    gap = np.inf
    if home - ring > 0:
        gap = min(gap, q - (lower + (home - ring) * cell))
    if home + ring < count - 1:
        gap = min(gap, lower + (home + ring + 1) * cell - q)
    return gap


@njit(cache=True)
def _search_rings(nodes, start, member, keys, k, q, home, lower, cell, shape, max_ring, near_d, near_i, near_key):
    """The k nearest of point q (3,) (0 beyond dim) from its bucket home (3,) outward,
    ring by ring, into near_d, near_i, near_key; True once every unsearched bucket
    is farther than the k-th (the answer is then exact), False after max_ring rings."""
    dim = nodes.shape[1]
    n0, n1, n2 = shape[0], shape[1], shape[2]
    h0, h1, h2 = home[0], home[1], home[2]
    n = 0
    limit = np.inf  # squared distances beyond it are skipped (the k-th's, widened)
    for ring in range(max_ring + 1):
        for i0 in range(max(h0 - ring, 0), min(h0 + ring, n0 - 1) + 1):
            for i1 in range(max(h1 - ring, 0), min(h1 + ring, n1 - 1) + 1):
                # the shell's buckets in this column: all of it on the shell's faces
                # across axes 0 and 1, else its two ends along axis 2
                on_face = max(abs(i0 - h0), abs(i1 - h1)) == ring
                step2 = 1 if on_face else 2 * ring
                i2 = max(h2 - ring, 0) if on_face else h2 - ring
                while i2 <= min(h2 + ring, n2 - 1):
                    if i2 >= 0:
                        b = (i0 * n1 + i1) * n2 + i2
                        for t in range(start[b], start[b + 1]):
                            c = member[t]
                            diff = nodes[c, 0] - q[0]
                            s = diff * diff
                            diff = nodes[c, 1] - q[1]
                            s += diff * diff
                            if dim == 3:
                                diff = nodes[c, 2] - q[2]
                                s += diff * diff
                            if s > limit:  # farther than the k-th for certain: no square root
                                continue
                            n = _offer(c, np.sqrt(s), keys[c], k, n, near_d, near_i, near_key)
                            if n == k:
                                limit = near_d[k - 1] * near_d[k - 1] * SQUARE_SLACK
                    i2 += step2
        if n == k:
            # the nearest an unsearched bucket can be: the gap from the point to the
            # searched block's faces
            gap = np.inf
            for a in range(dim):
                gap = min(gap, _face_gap(q[a], home[a], ring, lower[a], cell, shape[a]))
            if gap > near_d[k - 1] + EDGE_SLACK * cell:
                return True
    return False


@njit(cache=True)
def grid_nearest(nodes, candidates, points, keys, k, lower, cell, shape, max_ring, reach, dist, index, found):
    """The k nearest of each point among the candidates into dist, index (npoints, k),
    found[p] True where exact; returns the number found.

    nodes (n, dim) float64; candidates (m,) int64 node ids, every node within the ball;
    points (npoints, dim) inside the grid; keys (n,) uint64 tie keys (core.support.
    tie_order); lower (dim,) the grid's lowest corner; cell its bucket width; shape
    (3,) int64 buckets per axis (1 on the axes beyond dim); max_ring: the most rings
    searched; reach (npoints,) the distance from each point out to which the
    candidates hold every node."""
    dim = nodes.shape[1]
    start, member = _buckets(nodes, candidates, lower, cell, shape)
    near_d = np.empty(k)
    near_i = np.empty(k, dtype=np.int64)
    near_key = np.empty(k, dtype=np.uint64)
    q = np.zeros(3)
    home = np.zeros(3, dtype=np.int64)
    n_found = 0
    for p in range(len(points)):
        for a in range(dim):
            q[a] = points[p, a]
            home[a] = min(max(int((q[a] - lower[a]) / cell), 0), shape[a] - 1)
        done = _search_rings(nodes, start, member, keys, k, q, home, lower, cell, shape, max_ring, near_d, near_i,
                             near_key)
        found[p] = done and near_d[k - 1] * (1.0 + 1e-10) < reach[p]
        if found[p]:
            n_found += 1
            for j in range(k):
                dist[p, j] = near_d[j]
                index[p, j] = near_i[j]
    return n_found
