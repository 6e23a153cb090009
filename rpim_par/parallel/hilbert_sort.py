"""The Hilbert partition of nodes that no rank holds whole (issue #14): each rank
starts with any share of the nodes (points and case indices) and ends with the
nodes it owns, in solver order.  The same partition as
core.partition.make_partition of all the nodes: keys in the box of all nodes, the
order by (key, case index) (make_partition's stable sort), equal ranges, each key
bound the key of the first node of a range.  The keys are sorted across the ranks
by a sample sort (each rank's regular samples choose the splitters), then the
sorted nodes move to their ranges; no rank holds more than its share and the
samples (SAMPLES per rank)."""

import numpy as np
from mpi4py import MPI

from ..core.ordering import balanced_ranges, hilbert_keys
from ..core.partition import Curve
from .comm import COMM
from .linalg import to_owners

# Samples per rank for the splitters: a bucket holds at most about N / P + N / SAMPLES
# nodes before they move to their equal ranges (a transient on each rank).
SAMPLES = 256


def hilbert_partition(points, ids):
    """(owned points (n, dim) in solver order, their case indices (n,), the Curve)
    from this rank's share of the nodes, points (m, dim) and case indices ids (m,)
    (collective)."""
    points = np.ascontiguousarray(points, dtype=float)
    ids = np.asarray(ids, dtype=np.int64)
    dim = points.shape[1]
    lower, upper = np.empty(dim), np.empty(dim)
    COMM.Allreduce(points.min(axis=0, initial=np.inf), lower, op=MPI.MIN)
    COMM.Allreduce(points.max(axis=0, initial=-np.inf), upper, op=MPI.MAX)
    keys = hilbert_keys(points, lower, upper)
    keys, ids, columns = _sample_sorted(keys, ids, list(points.T))
    counts = np.array(COMM.allgather(len(keys)), dtype=np.int64)
    total, first = int(counts.sum()), int(counts[:COMM.rank].sum())
    ranges = balanced_ranges(total, COMM.size)
    position = first + np.arange(len(keys), dtype=np.int64)  # in the global order
    _, keys, ids, *columns = to_owners(position, (keys, ids, *columns), ranges)  # arrive in order
    return np.column_stack(columns).reshape(-1, dim), ids, Curve(ranges, _key_bounds(keys, ranges), lower, upper)


def _key_bounds(keys, ranges):
    """(nranks - 1,) the key at position min(ranges[r], N - 1) of the global order for
    r = 1..nranks-1, from the ranks that own those positions (collective)."""
    total, rank = int(ranges[-1]), COMM.rank
    at = np.minimum(ranges[1:-1], max(total - 1, 0))
    mine = (at >= ranges[rank]) & (at < ranges[rank + 1])
    local = np.full(len(at), np.iinfo(np.int64).min, dtype=np.int64)
    local[mine] = keys[at[mine] - ranges[rank]]
    bounds = np.empty_like(local)
    COMM.Allreduce(local, bounds, op=MPI.MAX)
    return bounds


def _sample_sorted(keys, ids, columns):
    """(keys, ids, columns) of the nodes that fall to this rank in the global order by
    (key, id), sorted; ranks in order hold consecutive runs of it (collective)."""
    order = np.lexsort((ids, keys))
    keys, ids, columns = keys[order], ids[order], [c[order] for c in columns]
    nranks = COMM.size
    if nranks == 1:
        return keys, ids, columns
    pick = np.unique(np.linspace(0, len(keys) - 1, min(SAMPLES, len(keys))).astype(np.int64))
    samples = COMM.allgather((keys[pick], ids[pick]))
    s_keys = np.concatenate([k for k, _ in samples])
    s_ids = np.concatenate([i for _, i in samples])
    s_order = np.lexsort((s_ids, s_keys))
    at = s_order[(np.arange(1, nranks) * len(s_order)) // nranks] if len(s_order) else np.zeros(0, np.int64)
    cuts = [0]
    for key, node in zip(s_keys[at], s_ids[at]):  # the first local node not below the splitter
        lo, hi = np.searchsorted(keys, key, side="left"), np.searchsorted(keys, key, side="right")
        cuts.append(int(lo + np.searchsorted(ids[lo:hi], node, side="left")))
    cuts += [len(keys)] * (nranks + 1 - len(cuts))
    bucket = np.repeat(np.arange(nranks, dtype=np.int64), np.diff(cuts))
    _, keys, ids, *columns = to_owners(bucket, (keys, ids, *columns), np.arange(nranks + 1))
    order = np.lexsort((ids, keys))
    return keys[order], ids[order], [c[order] for c in columns]
