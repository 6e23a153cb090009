"""parallel.halo.nearby_cells on 3 ranks: the nodal pressure from the cells a rank
receives equals the one from every rank's cells, and a rank receives only some."""

import subprocess
import sys

import pytest

from helpers import MPIEXEC

SCRIPT = r"""
import numpy as np
from mpi4py import MPI
from rpim_par.core.volumetric import nearest_cells_average
from rpim_par.parallel.halo import nearby_cells

comm = MPI.COMM_WORLD
r = comm.rank
rng = np.random.default_rng(r)
# this rank's cells: a lattice strip x in [2r, 2r + 2) (ties at the 4th distance
# for targets on cell edges), with random values; its targets: random points of its
# strip, points on cell edges and corners, and two points in the next rank's strip
g = np.arange(0.05, 2.0, 0.1) + 2 * r
centres = np.column_stack([a.ravel() for a in np.meshgrid(g, np.arange(0.05, 1.0, 0.1), indexing="ij")])
values = rng.uniform(size=len(centres))
targets = np.vstack([np.column_stack([rng.uniform(2 * r, 2 * r + 2, 50), rng.uniform(0, 1, 50)]),
                     [[2 * r + 1.0, 0.5], [2 * r + 0.1, 0.3], [2 * r + 0.15, 0.2]],
                     [[2 * r + 2.3, 0.5], [2 * r + 2.05, 0.95]]])
near_c, near_v = nearby_cells(centres, values, targets, 4)
all_c = np.concatenate(comm.allgather(centres))
all_v = np.concatenate(comm.allgather(values))
got = nearest_cells_average(targets, near_c, near_v)
want = nearest_cells_average(targets, all_c, all_v)
rows = comm.gather((r, len(near_c), len(all_c), float(np.max(np.abs(got - want)))))
if r == 0:
    for row in rows:
        print(*row)
"""


@pytest.mark.mpi
def test_nearby_cells_give_the_pressure_of_all_cells():
    proc = subprocess.run([MPIEXEC, "-n", "3", sys.executable, "-c", SCRIPT], capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 0, proc.stderr
    rows = [line.split() for line in proc.stdout.strip().splitlines()]
    assert len(rows) == 3
    for rank, received, total, diff in rows:
        assert float(diff) == 0.0, rank
        assert int(received) < int(total), rank  # not every cell travels
