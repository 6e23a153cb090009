"""parallel.hilbert_sort on 1 to 4 ranks: from shares of the nodes in any order and
of any size (one rank empty, keys tied), each rank ends with the nodes it owns in
make_partition's order of all nodes, and the Curve is make_partition's."""

import pytest

from helpers import script_rows

pytestmark = pytest.mark.mpi

SCRIPT = r"""
import numpy as np
from mpi4py import MPI
from rpim_par.core.partition import make_partition
from rpim_par.parallel import hilbert_sort

comm = MPI.COMM_WORLD
rank, size = comm.rank, comm.size
hilbert_sort.SAMPLES = 8  # few samples: uneven buckets before the equal ranges
rng = np.random.default_rng(7)
fine = rng.uniform(size=(3000, 2))
tied = np.repeat(rng.uniform(size=(40, 2)), 5, axis=0) + 1e-9 * rng.uniform(size=(200, 2))  # one key, five nodes
nodes = np.concatenate([fine, tied, [[0.0, 0.0], [1.0, 1.0]]])
part = make_partition(nodes, size)
shuffled = rng.permutation(len(nodes))
cuts = np.sort(rng.integers(0, len(nodes), size - 1))
if size > 2:
    cuts[0] = 0  # with three or more ranks, rank 0 starts empty
mine = np.split(shuffled, cuts)[rank]
points, ids, curve = hilbert_sort.hilbert_partition(nodes[mine], mine)
lo, hi = part.ranges[rank], part.ranges[rank + 1]
ok = (np.array_equal(ids, part.node_of[lo:hi]) and np.array_equal(points, nodes[ids])
      and np.array_equal(curve.ranges, part.ranges) and np.array_equal(curve.key_bounds, part.curve.key_bounds)
      and np.array_equal(curve.lower, part.curve.lower) and np.array_equal(curve.upper, part.curve.upper))
rows = comm.gather((rank, len(mine), len(ids), ok))
if rank == 0:
    for row in rows:
        print(*row)
"""


@pytest.mark.parametrize("nranks", [1, 2, 3, 4])
def test_the_distributed_partition_is_the_partition_of_all_nodes(nranks):
    rows = script_rows(SCRIPT, nranks)
    print(rows)
    assert len(rows) == nranks
    assert all(ok == "True" for *_, ok in rows)
    if nranks >= 3:
        assert rows[0][1] == "0"  # a rank that started with no node
