"""What a rank keeps of the problem's nodes after the partition stage (issue #14,
docs/architecture.md "What each rank holds"): the nodes it owns, in solver order,
their members of each node set and its constrained DOFs, evaluated on the owned
nodes alone after the partition (parallel.hilbert_sort); rank 0 gathers the
members of the sets for what it writes (gathered_sets); the nodal fields stay in
parts (rpim_par.nodal_fields)."""

from dataclasses import dataclass

import numpy as np

from .parallel import comm, linalg
from .problem import check_sets, prescribed_dofs, selected_nodes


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


def rank_nodes(case, problem, points, ids, first, total):
    """The RankNodes of the owned nodes points (n, dim) in solver order from `first`,
    case indices ids (n,), of `total` nodes: their members of each node set and
    their prescribed DOFs, evaluated on them alone (collective: a set that selects no
    node of any rank is a CaseError on every rank, as is a conflict on one rank)."""
    sets = selected_nodes(case, points)
    sizes = comm.sum_over_ranks(np.array([len(members) for members in sets.values()], dtype=np.int64))
    check_sets(case, dict(zip(sets, sizes)))
    dofs, values = comm.collectively(prescribed_dofs, case, points, sets, problem.exact, problem.dim, ids)
    return RankNodes(ids, points, int(first), int(total), sets, (problem.dim * int(first) + dofs, values))


def gathered_sets(nodes):
    """Rank 0: {name: sorted case indices of the set's nodes} from every rank's owned
    members; other ranks: None (collective)."""
    gathered = {name: linalg.gather_rows_to_zero(nodes.ids[positions]) for name, positions in nodes.sets.items()}
    return None if comm.rank() != 0 else {name: np.sort(ids) for name, ids in gathered.items()}
