"""Each rank's discretisation keeps only the nodes its supports can reach
(rpim_par/support_nodes.py, driver.partitioned: found on the nodes of its ghost
layer, rpim_par/ghost_layer.py, not on all nodes): on 3 ranks, at points all
over each rank's cells (their corners, edge midpoints and random interior points),
its owned nodes and its boundary-load points, the rank's tree finds the supports of
the tree over all nodes, bit for bit, in the 2D and 3D shipped cases of each support
rule and integration scheme; and a rank of a large case holds far fewer nodes than
all (the small cases' coarse far field puts most nodes within reach of every rank)."""

import pytest

from helpers import CASES, script_rows

SCRIPT = r"""
import sys
import numpy as np
from mpi4py import MPI
from rpim_par import driver
from rpim_par.io.case import load_case
from rpim_par.problem import make_problem, rank_problem
from rpim_par.support_nodes import unit_boxes

comm = MPI.COMM_WORLD
rank = comm.rank
case = load_case(sys.argv[1])
if len(sys.argv) > 2:  # a ghost layer too thin to start with: the checks must widen it
    driver.initial_rings = lambda case, total: int(sys.argv[2])
whole = make_problem(case)
disc, part = driver.discretisation(case, whole, comm.size)  # the tree over all nodes
problem, share = rank_problem(case, rank, comm.size)
local, mine, curve, integration, groups, n_units, layer = driver.partitioned(case, problem, share, rank)
lower, upper = unit_boxes(integration)
rng = np.random.default_rng(rank)
dim = lower.shape[1]
corners = [np.where(np.array([(c >> a) & 1 for a in range(dim)], bool), upper, lower) for c in range(2 ** dim)]
points = np.concatenate(corners + [0.5 * (lower + upper), lower + rng.uniform(size=lower.shape) * (upper - lower),
                                   mine.points]
                        + [integration.boundary(t.side).points for t in case.tractions])
want, got = disc.find(points), local.find(points)
same = (np.array_equal(local.case_index(got.index), want.index) and np.array_equal(got.count, want.count)
        and np.array_equal(got.radius, want.radius) and np.array_equal(got.dc, want.dc))
rows = comm.gather((rank, len(points), len(local.nodes), len(disc.nodes), bool(same), layer["ghost_rings"]))
if rank == 0:
    for row in rows:
        print(*row)
"""


@pytest.mark.parametrize("case", ["indentation_projected", "cantilever", "indentation", "indentation_3d",
                                  "scaling/indentation_0050k"])
def test_a_rank_tree_over_its_support_nodes_finds_every_support(case):
    """indentation_projected: nearest 12, smoothing cells (quadtree); cantilever: the
    radius rule, consistent Gauss; indentation: the radius rule, Gauss cells;
    indentation_3d: nearest 16, consistent Gauss on octree cells; the 50,002-node
    scaling case (nearest 8 on lattice nodes, half of them tied), where a rank's share
    is large against its ghost layer."""
    rows = script_rows(SCRIPT, 3, [f"{CASES}/{case}.toml"])
    print(case, rows)
    assert len(rows) == 3
    for rank, npoints, held, total, same, rings in rows:
        assert same == "True", f"rank {rank}: supports differ"
        assert int(npoints) > 100
        if case.startswith("scaling"):  # its share (1/3) and a ghost layer, not all nodes
            assert int(held) < 0.45 * int(total)


@pytest.mark.parametrize("case", ["cantilever", "indentation_projected", "indentation_3d"])
def test_a_ghost_layer_too_thin_to_start_with_is_widened_until_every_support_is_found(case):
    """From 1 ring of cells: the cantilever's radius-rule supports span several cells
    (the support balls reach out), the refined smoothing cells' spacing queries reach
    beyond the cells they refine (the refinement's balls): the stage is done again on
    a wider layer, and the supports are the tree over all nodes' again."""
    rows = script_rows(SCRIPT, 3, [f"{CASES}/{case}.toml", "1"])
    print(case, rows)
    assert all(same == "True" for _, _, _, _, same, _ in rows)
    assert all(int(rings) > 1 for *_, rings in rows)

