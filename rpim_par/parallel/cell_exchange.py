"""Every rank's points in the cells another rank asks for (the ghost layer of the
partition stage, rpim_par/ghost_layer.py): each rank names its cells of a common
core.cell_grid.CellGrid as a mask, the masks are gathered (packed bits: ncells / 8
bytes per rank), and each rank sends each other rank its points in that rank's
cells, with their rows of the arrays given."""

import numpy as np

from .comm import COMM
from .linalg import to_owners


def points_in_cells(grid, mask, points, arrays):
    """(points (m, dim), each of `arrays` (m,)) of the other ranks' points (n, dim) in
    this rank's cells `mask` (grid.shape, bool), with their rows of `arrays` (each
    (n,) int64 or float64), in rank order (collective)."""
    ncells = int(np.prod(grid.shape))
    wanted = COMM.allgather(np.packbits(np.asarray(mask, dtype=bool).ravel()))
    cell = grid.cells_of(points)
    by_cell = np.argsort(cell, kind="stable")
    occupied, starts = np.unique(cell[by_cell], return_index=True)
    ends = np.append(starts[1:], len(cell))
    send, dest = [], []
    for rank, packed in enumerate(wanted):
        if rank == COMM.rank:
            continue
        asked = np.unpackbits(packed, count=ncells).astype(bool)[occupied]
        chosen = np.concatenate([by_cell[s:e] for s, e in zip(starts[asked], ends[asked])] or
                                [np.zeros(0, dtype=np.int64)])
        send.append(chosen)
        dest.append(np.full(len(chosen), rank, dtype=np.int64))
    send = np.concatenate(send or [np.zeros(0, dtype=np.int64)])
    dest = np.concatenate(dest or [np.zeros(0, dtype=np.int64)])
    columns = [np.ascontiguousarray(points[send, a]) for a in range(points.shape[1])]
    _, *got = to_owners(dest, (*columns, *[np.asarray(a)[send] for a in arrays]), np.arange(COMM.size + 1))
    dim = points.shape[1]
    return np.column_stack(got[:dim]).reshape(-1, dim), got[dim:]
