"""What a rank keeps of the problem's nodes after the partition stage (issue #14,
docs/architecture.md "What each rank holds"): the nodes it owns, in solver order,
their members of each node set and its constrained DOFs.  The whole node array, the
sets, the prescribed DOFs and the partition's permutation go with the partition
stage; only rank 0 gathers, for what it writes, every node's case index and
coordinates (in_case_order, gathered_sets)."""

from dataclasses import dataclass

import numpy as np

from .parallel import comm, linalg


@dataclass(frozen=True)
class RankNodes:
    """ids (n,) case indices of the owned nodes in solver order (ids[i] has solver
    index first + i); points (n, dim) their coordinates; total the problem's node
    count; sets {name: sorted positions (into ids) of the set's owned members};
    constrained (this rank's constrained solver DOFs, sorted; their prescribed values)."""

    ids: np.ndarray
    points: np.ndarray
    first: int
    total: int
    sets: dict
    constrained: tuple

    def set_dofs(self, name, dim):
        """(m, dim) solver DOFs of the owned members of set `name`."""
        return (dim * (self.first + self.sets[name]))[:, None] + np.arange(dim)


def rank_nodes(problem, part, rank):
    """The RankNodes of `rank` from the whole problem (core.partition.Partition `part`)."""
    lo, hi = int(part.ranges[rank]), int(part.ranges[rank + 1])
    ids = part.node_of[lo:hi].copy()
    sets = {}
    for name, members in problem.sets.items():
        solver = part.order[members]
        sets[name] = np.sort(solver[(solver >= lo) & (solver < hi)] - lo)
    return RankNodes(ids, problem.nodes[ids], lo, len(problem.nodes), sets,
                     owned_constraints(problem.prescribed, part.order, problem.dim, lo, hi))


def owned_constraints(prescribed, order, dim, lo, hi):
    """(the constrained solver DOFs of the nodes lo..hi-1 of the solver numbering,
    sorted; their values) from prescribed (case DOFs dim * node + c, values)."""
    dofs_case, values = prescribed
    dofs = dim * order[dofs_case // dim] + dofs_case % dim  # solver numbering
    mine = (dofs >= dim * lo) & (dofs < dim * hi)
    sort = np.argsort(dofs[mine])
    return dofs[mine][sort], values[mine][sort]


def in_case_order(nodes, *owned_rows):
    """Rank 0: for each of `owned_rows` (each (n_owned, ...), a rank's owned nodes'
    rows) every rank's rows as one array in the case's node order (total, ...), a
    list; other ranks: None (collective; the case indices are gathered once)."""
    node_of = linalg.gather_rows_to_zero(nodes.ids)
    gathered = [linalg.gather_rows_to_zero(rows) for rows in owned_rows]
    if node_of is None:
        return None
    out = []
    for rows in gathered:
        out.append(np.empty_like(rows))
        out[-1][node_of] = rows
    return out


def gathered_sets(nodes):
    """Rank 0: {name: sorted case indices of the set's nodes} from every rank's owned
    members; other ranks: None (collective)."""
    gathered = {name: linalg.gather_rows_to_zero(nodes.ids[positions]) for name, positions in nodes.sets.items()}
    return None if comm.rank() != 0 else {name: np.sort(ids) for name, ids in gathered.items()}
