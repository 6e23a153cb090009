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
    nbuckets = shape[0] * shape[1] * shape[2]
    bucket = np.empty(len(candidates), dtype=np.int64)
    start = np.zeros(nbuckets + 1, dtype=np.int64)
    at = np.zeros(3, dtype=np.int64)
    for t in range(len(candidates)):
        c = candidates[t]
        for a in range(dim):
            at[a] = min(max(int((nodes[c, a] - lower[a]) / cell), 0), shape[a] - 1)
        b = (at[0] * shape[1] + at[1]) * shape[2] + at[2]
        bucket[t] = b
        start[b + 1] += 1
    for b in range(nbuckets):
        start[b + 1] += start[b]
    fill = start[:-1].copy()
    member = np.empty(len(candidates), dtype=np.int64)
    for t in range(len(candidates)):
        member[fill[bucket[t]]] = candidates[t]
        fill[bucket[t]] += 1
    near_d = np.empty(k)
    near_i = np.empty(k, dtype=np.int64)
    near_key = np.empty(k, dtype=np.uint64)
    n0, n1, n2 = shape[0], shape[1], shape[2]
    n_found = 0
    for p in range(len(points)):
        q0 = points[p, 0]
        q1 = points[p, 1]
        q2 = points[p, 2] if dim == 3 else 0.0
        h0 = min(max(int((q0 - lower[0]) / cell), 0), n0 - 1)
        h1 = min(max(int((q1 - lower[1]) / cell), 0), n1 - 1)
        h2 = min(max(int((q2 - lower[2]) / cell), 0), n2 - 1) if dim == 3 else 0
        n = 0
        limit = np.inf  # squared distances beyond it are skipped (the k-th's, widened)
        done = False
        for ring in range(max_ring + 1):
            for i0 in range(max(h0 - ring, 0), min(h0 + ring, n0 - 1) + 1):
                for i1 in range(max(h1 - ring, 0), min(h1 + ring, n1 - 1) + 1):
                    # the shell's buckets in this column: all of it on the shell's faces
                    # across axes 0 and 1, else its two ends along axis 2
                    on_face = max(abs(i0 - h0), abs(i1 - h1)) == ring
                    first2 = max(h2 - ring, 0)
                    last2 = min(h2 + ring, n2 - 1)
                    step2 = 1 if on_face else 2 * ring
                    if step2 == 0:
                        continue  # ring 0 is on its face; never here
                    i2 = first2 if on_face else h2 - ring
                    while i2 <= last2:
                        if i2 >= 0:
                            b = (i0 * n1 + i1) * n2 + i2
                            for t in range(start[b], start[b + 1]):
                                c = member[t]
                                diff = nodes[c, 0] - q0
                                s = diff * diff
                                diff = nodes[c, 1] - q1
                                s += diff * diff
                                if dim == 3:
                                    diff = nodes[c, 2] - q2
                                    s += diff * diff
                                if s > limit:  # farther than the k-th for certain: no square root
                                    continue
                                d = np.sqrt(s)
                                key = keys[c]
                                if n == k and (d > near_d[k - 1] or (d == near_d[k - 1] and key > near_key[k - 1])):
                                    continue
                                m = n if n < k else k - 1
                                while m > 0 and (near_d[m - 1] > d or (near_d[m - 1] == d and near_key[m - 1] > key)):
                                    near_d[m], near_i[m], near_key[m] = near_d[m - 1], near_i[m - 1], near_key[m - 1]
                                    m -= 1
                                near_d[m], near_i[m], near_key[m] = d, c, key
                                if n < k:
                                    n += 1
                                if n == k:
                                    limit = near_d[k - 1] * near_d[k - 1] * SQUARE_SLACK
                        i2 += step2
            if n == k:
                # the nearest an unsearched bucket can be: the gap from the point to the
                # searched block's faces (none beyond the grid's own faces)
                gap = np.inf
                if h0 - ring > 0:
                    gap = min(gap, q0 - (lower[0] + (h0 - ring) * cell))
                if h0 + ring < n0 - 1:
                    gap = min(gap, lower[0] + (h0 + ring + 1) * cell - q0)
                if h1 - ring > 0:
                    gap = min(gap, q1 - (lower[1] + (h1 - ring) * cell))
                if h1 + ring < n1 - 1:
                    gap = min(gap, lower[1] + (h1 + ring + 1) * cell - q1)
                if dim == 3:
                    if h2 - ring > 0:
                        gap = min(gap, q2 - (lower[2] + (h2 - ring) * cell))
                    if h2 + ring < n2 - 1:
                        gap = min(gap, lower[2] + (h2 + ring + 1) * cell - q2)
                if gap > near_d[k - 1] + EDGE_SLACK * cell:
                    done = True
                    break
        ok = done and near_d[k - 1] * (1.0 + 1e-10) < reach[p]
        found[p] = ok
        if ok:
            n_found += 1
            for j in range(k):
                dist[p, j] = near_d[j]
                index[p, j] = near_i[j]
    return n_found
