"""After the partition stage a rank keeps its own nodes only (rpim_par/rank_nodes.py,
driver.partitioned): on 3 ranks, from each rank's share of the nodes, the
partition is make_partition's of all nodes, every node's coordinates and every node
set come back whole on rank 0 in case order, each rank's constrained DOFs are
exactly its share of the prescribed ones (in solver numbering, with their values),
and the problem that goes on holds no whole-node array."""

import pytest

from helpers import CASES, script_rows

SCRIPT = r"""
import sys
import numpy as np
from mpi4py import MPI
from rpim_par import driver
from rpim_par.core.nodes import tie_keys
from rpim_par.core.partition import make_partition
from rpim_par.io.case import load_case
from rpim_par.problem import make_problem, rank_problem
from rpim_par.nodal_fields import NodalFields
from rpim_par.rank_nodes import gathered_sets

comm = MPI.COMM_WORLD
rank, size = comm.rank, comm.size
case = load_case(sys.argv[1])
whole = make_problem(case)
dim = whole.dim
problem, share = rank_problem(case, rank, size)
disc, mine, curve, integration, groups, n_units, layer = driver.partitioned(case, problem, share, rank)
part = make_partition(whole.nodes, size)  # the same partition, to check against
checks = {}
checks["no whole arrays"] = problem.nodes is None and problem.sets is None and problem.prescribed is None
if share.numbered:  # an equal range of case indices
    checks["a share"] = np.array_equal(share.points, whole.nodes[share.ids]) and len(share.ids) < len(whole.nodes)
else:  # quadtree or octree corners made in parts, with their tie keys
    keys = tie_keys(case.geometry, whole.nodes)
    at = np.searchsorted(np.sort(keys), share.ids)
    checks["a share"] = (len(share.ids) < len(whole.nodes) and np.array_equal(np.sort(keys)[at], share.ids)
                         and np.array_equal(whole.nodes[np.argsort(keys)[at]], share.points))
checks["curve"] = (np.array_equal(curve.ranges, part.ranges) and np.array_equal(curve.key_bounds, part.curve.key_bounds)
                   and np.array_equal(curve.lower, part.curve.lower) and np.array_equal(curve.upper, part.curve.upper))
checks["owned ids"] = np.array_equal(mine.ids, part.owned_nodes(rank)) and mine.total == len(whole.nodes)
checks["owned points"] = np.array_equal(mine.points, whole.nodes[mine.ids])
lo, hi = part.ranges[rank], part.ranges[rank + 1]
def owned_in_solver_order(ids):
    ids = ids[(part.order[ids] >= lo) & (part.order[ids] < hi)]
    return ids[np.argsort(part.order[ids])]
checks["set members"] = all(np.array_equal(mine.ids[mine.sets[name]], owned_in_solver_order(ids))
                            for name, ids in whole.sets.items())
dofs, values = whole.prescribed
solver = dim * part.order[dofs // dim] + dofs % dim
sort = np.argsort(solver)
all_dofs = np.concatenate(comm.allgather(mine.constrained[0]))
all_values = np.concatenate(comm.allgather(mine.constrained[1]))
checks["constraints"] = np.array_equal(all_dofs, solver[sort]) and np.array_equal(all_values, values[sort])
fields = NodalFields.in_case_order(mine.ids, {"coordinates": mine.points})
checks["a range of the case order"] = np.array_equal(fields.rows["coordinates"],
                                                     whole.nodes[fields.starts[rank]:fields.starts[rank + 1]])
gathered = fields.gathered()
coordinates = None if gathered is None else gathered["coordinates"]
sets = gathered_sets(mine)
if rank == 0:
    checks["coordinates on rank 0"] = np.array_equal(coordinates, whole.nodes)
    checks["sets on rank 0"] = (set(sets) == set(whole.sets)
                                and all(np.array_equal(sets[k], np.sort(v)) for k, v in whole.sets.items()))
else:
    checks["only rank 0 gathers"] = coordinates is None and sets is None
failed = [name for name, ok in checks.items() if not ok]
rows = comm.gather((rank, len(mine.ids), ",".join(failed) or "ok"))
if rank == 0:
    for row in rows:
        print(*row)
"""


@pytest.mark.parametrize("case", ["cantilever", "indentation_neohookean_contact", "indentation_3d"])
def test_a_rank_keeps_its_own_nodes_and_rank_0_gathers_them_whole(case):
    """cantilever: a side set with prescribed values from the exact solution;
    indentation_neohookean_contact: the contact candidates' set, finite strain;
    indentation_3d: 3D, three constrained sets."""
    rows = script_rows(SCRIPT, 3, [f"{CASES}/{case}.toml"])
    print(case, rows)
    assert len(rows) == 3
    assert sum(int(n) for _, n, _ in rows) > 100
    for rank, _, failed in rows:
        assert failed == "ok", f"rank {rank}: {failed}"
