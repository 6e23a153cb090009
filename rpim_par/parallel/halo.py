"""Values that live on other ranks, fetched only where a rank needs them: the cells
whose centres may be among the k nearest of this rank's points (the nodal pressure of
the projected formulation), instead of every rank gathering every rank's cells."""

import numpy as np
from ..core.spatial import cKDTree

from .comm import COMM


def nearby_cells(centres, values, targets, k):
    """(centres, values) of the cells of all ranks that may be among the k nearest of
    this rank's targets (npoints, dim), in rank order (collective).  centres (n, dim)
    and values (n,) are this rank's own cells.

    Each rank bounds its targets' k-th nearest distance by its own cells' (its reach,
    infinite with fewer than k own cells); a cell nearer than that to a target lies
    in the targets' bounding box grown by the reach, and each rank sends every rank
    its cells inside that box.  So the k nearest cells (ties included) of every target
    are among those received, and the data sent scales with the ranks' boundaries,
    not with the problem."""
    centres = np.asarray(centres, dtype=float)
    values = np.asarray(values, dtype=float)
    if len(targets) == 0:
        box = None
    else:
        reach = np.inf
        if len(centres) >= k:
            dist, _ = cKDTree(centres).query(targets, k=k)
            reach = float(np.max(dist.reshape(len(targets), k)[:, -1]))
        box = (targets.min(axis=0) - reach, targets.max(axis=0) + reach)
    boxes = COMM.allgather(box)
    sends = []
    for other in boxes:
        if other is None:
            sends.append((centres[:0], values[:0]))
            continue
        inside = np.all((centres >= other[0]) & (centres <= other[1]), axis=1)
        sends.append((centres[inside], values[inside]))
    received = COMM.alltoall(sends)
    return np.concatenate([c for c, _ in received]), np.concatenate([v for _, v in received])
