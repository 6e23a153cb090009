"""Compiled (numba) selection of the k nearest nodes under the tie rule
(core.support.nearest_nodes, whose numpy code is the reference): one pass over the
rows of a k-d tree's k + margin neighbours, instead of numpy's tie test, lexsort of
the tied rows and copies.  The same nodes in the same order, bit for bit
(tests/test_support_ties.py compares both paths)."""

import numpy as np
from numba import njit


@njit(cache=True)
def select_nearest(dist, index, keys, k):
    """(dist, index), each (npoints, k): the first k of each row of the tree's
    neighbours dist, index (npoints, kq), kq > k, in (distance, keys[index]) order:
    rows with no two equal distances among their first k + 1 are already in that
    order (copied); the others are insertion-sorted (stable, as numpy's lexsort)."""
    npoints, kq = dist.shape
    near_dist = np.empty((npoints, k))
    near_index = np.empty((npoints, k), dtype=np.int64)
    d = np.empty(kq)
    ids = np.empty(kq, dtype=np.int64)
    key = np.empty(kq, dtype=np.uint64)
    for p in range(npoints):
        tied = False
        for j in range(min(k, kq - 1)):
            if dist[p, j + 1] == dist[p, j]:
                tied = True
                break
        if not tied:
            for j in range(k):
                near_dist[p, j] = dist[p, j]
                near_index[p, j] = index[p, j]
            continue
        for j in range(kq):
            dj, ij = dist[p, j], index[p, j]
            kj = keys[ij]
            m = j
            while m > 0 and (d[m - 1] > dj or (d[m - 1] == dj and key[m - 1] > kj)):
                d[m], ids[m], key[m] = d[m - 1], ids[m - 1], key[m - 1]
                m -= 1
            d[m], ids[m], key[m] = dj, ij, kj
        for j in range(k):
            near_dist[p, j] = d[j]
            near_index[p, j] = ids[j]
    return near_dist, near_index
