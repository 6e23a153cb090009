"""The result fields of a run held in parts, and rank 0's access to them.

No rank holds a whole field.  After the solve each rank's owned rows move to the
rank that holds their range of the case's node order (NodalFields.in_case_order:
rank r holds the case's nodes starts[r]:starts[r+1], as many as it owns), or stay
where they are, in rank order (in_rank_order: the projected formulation's cells).
Rank 0 writes a field into a file one range after another (to_zero: its own range
and one other in memory), or gets it whole where a writer needs every node at once
(the VTU's Delaunay cells).  While rank 0 writes, the other ranks answer its
requests (serve_requests) until it says it is done (end_requests); a RankZeroView
is rank 0's side of that exchange.
"""

import numpy as np

from .parallel import linalg
from .parallel.comm import COMM

_TAG = 7301  # the point-to-point messages of to_zero


class NodalFields:
    """This rank's rows of named fields: rows {name: (n, ...) array}, rank r's rows
    being rows starts[r]:starts[r+1] of the whole field (starts (nranks + 1,))."""

    def __init__(self, rows, starts):
        self.rows, self.starts = dict(rows), np.asarray(starts, dtype=np.int64)

    @classmethod
    def in_case_order(cls, ids, rows):
        """Collective: the rows {name: (n, ...)} of this rank's owned nodes (case
        indices ids (n,)), moved so that each rank holds a range of the case order as
        long as its own share."""
        starts = _starts(len(ids))
        rank = COMM.rank
        lo, hi = starts[rank], starts[rank + 1]
        moved = linalg.to_owners(np.asarray(ids, dtype=np.int64), list(rows.values()), starts)
        place = moved[0] - lo
        if len(place) != hi - lo or np.any(np.bincount(place, minlength=hi - lo) != 1):
            raise RuntimeError(f"rank {rank}: the case indices do not cover its range {lo}:{hi} once each")
        ordered = np.array_equal(place, np.arange(hi - lo))  # trees: the case order is the solver's
        out = {}
        for name, got in zip(rows, moved[1:]):
            if not ordered:
                got, arr = np.empty_like(got), got
                got[place] = arr
            out[name] = got
        return cls(out, starts)

    @classmethod
    def in_rank_order(cls, rows):
        """Collective: the rows {name: (n, ...)} of every rank, one after another in
        rank order."""
        return cls(rows, _starts(len(next(iter(rows.values())))))

    def with_rows(self, other):
        """These fields and those of `other` (held in the same ranges) together."""
        return NodalFields({**self.rows, **other.rows}, self.starts)

    def shape(self, name):
        """The whole field's shape (total, ...)."""
        return (int(self.starts[-1]), *self.rows[name].shape[1:])

    def dtype(self, name):
        return self.rows[name].dtype

    def to_zero(self, name, target):
        """Collective: rank 0 writes every rank's rows of field `name` into
        target[starts[r]:starts[r + 1]] (a numpy array, an h5py dataset: anything
        taking slice assignment), one rank's rows at a time; the other ranks send
        theirs (their target is ignored).  A failed write is raised on rank 0 after
        every rank's rows have been received."""
        rows = np.ascontiguousarray(self.rows[name])
        if COMM.rank != 0:
            COMM.Send(rows, dest=0, tag=_TAG)
            return
        counts = np.diff(self.starts)
        buffer = np.empty((int(counts[1:].max(initial=0)), *rows.shape[1:]), dtype=rows.dtype)
        failure = None
        for r, n in enumerate(counts):
            block = rows if r == 0 else buffer[:n]
            if r > 0:
                COMM.Recv(block, source=r, tag=_TAG)
            if n and failure is None:
                try:
                    target[self.starts[r]:self.starts[r + 1]] = block
                except Exception as exc:  # noqa: BLE001 (raised once the others are heard)
                    failure = exc
        if failure is not None:
            raise failure

    def gathered(self):
        """Collective: rank 0 {name: the whole field}; the other ranks None."""
        whole = {}
        for name in self.rows:
            whole[name] = np.empty(self.shape(name), dtype=self.dtype(name)) if COMM.rank == 0 else None
            self.to_zero(name, whole[name])
        return whole if COMM.rank == 0 else None

    def rows_at(self, name, indices):
        """Collective: rank 0 the rows (m, ...) of field `name` at the given indices of
        the whole field (m,); the other ranks pass None and get None."""
        indices = COMM.bcast(None if indices is None else np.asarray(indices, dtype=np.int64), root=0)
        rank = COMM.rank
        mine = (indices >= self.starts[rank]) & (indices < self.starts[rank + 1])
        parts = COMM.gather((np.flatnonzero(mine), self.rows[name][indices[mine] - self.starts[rank]]), root=0)
        if parts is None:
            return None
        out = np.empty((len(indices), *self.rows[name].shape[1:]), dtype=self.dtype(name))
        for at, values in parts:
            out[at] = values
        return out


def _starts(n):
    """Offsets (nranks + 1,) of every rank's n rows (collective)."""
    return np.concatenate([[0], np.cumsum(COMM.allgather(int(n)))]).astype(np.int64)


class RankZeroView:
    """Rank 0's side of the requests for the NodalFields `fields` (number `key` of the
    list the other ranks serve): view[name] is the whole field (gathered on first
    use, then kept), fill(name, target) writes it into target range by range."""

    def __init__(self, fields, key):
        self.fields, self.key, self._whole = fields, key, {}

    def shape(self, name):
        return self.fields.shape(name)

    def dtype(self, name):
        return self.fields.dtype(name)

    def fill(self, name, target):
        COMM.bcast((self.key, name), root=0)
        self.fields.to_zero(name, target)

    def __getitem__(self, name):
        if name not in self._whole:
            whole = np.empty(self.shape(name), dtype=self.dtype(name))
            self.fill(name, whole)
            self._whole[name] = whole
        return self._whole[name]


def serve_requests(held):
    """Ranks other than 0: send rank 0 the rows it asks for (RankZeroView.fill) of
    held[key], a list of NodalFields, until it ends the requests."""
    while (request := COMM.bcast(None, root=0)) is not None:
        key, name = request
        held[key].to_zero(name, None)


def end_requests():
    """Rank 0: no more requests (serve_requests returns on the other ranks)."""
    COMM.bcast(None, root=0)
