"""nodal_fields on 1 to 4 ranks: owned rows in any order of the case indices move to
ranges of the case order (each rank as many rows as it owned, one rank owning none);
rank 0 gets every field whole, range by range into a target, and rows at chosen
indices, bit for bit; rows in rank order; a write that fails on rank 0 is raised
there once every rank's rows are in (no rank hangs); the requests that rank 0 makes
while the others serve them."""

import pytest

from helpers import script_rows

pytestmark = pytest.mark.mpi

SCRIPT = r"""
import numpy as np
from mpi4py import MPI
from rpim_par.nodal_fields import NodalFields, RankZeroView, end_requests, serve_requests

comm = MPI.COMM_WORLD
rank, size = comm.rank, comm.size
rng = np.random.default_rng(3)
total = 1001
order = rng.permutation(total)  # which rank owns which case index: any order
cuts = np.sort(rng.integers(0, total, size - 1))
if size > 2:
    cuts[0] = 0  # rank 0 owns no node
ids = np.split(order, cuts)[rank]
whole = {"coordinates": rng.uniform(size=(total, 2)), "stress": rng.uniform(size=(total, 4)),
         "flag": (rng.uniform(size=total) < 0.5).astype(np.int64)}
fields = NodalFields.in_case_order(ids, {name: a[ids] for name, a in whole.items()})
lo, hi = fields.starts[rank], fields.starts[rank + 1]
checks = [hi - lo == len(ids)] + [np.array_equal(fields.rows[n], whole[n][lo:hi]) for n in whole]

gathered = fields.gathered()
picked = rng.integers(0, total, 50)
at = fields.rows_at("stress", picked if rank == 0 else None)
cells = NodalFields.in_rank_order({"pressure": np.full(rank + 1, float(rank))})
pressure = cells.gathered()


class Failing:  # fails on rank 1's range, as a full disk might
    def __init__(self, n):
        self.data, self.starts = np.zeros(n), fields.starts

    def __setitem__(self, where, block):
        if size > 1 and where.start == self.starts[1]:
            raise OSError("no space left")
        self.data[where] = block


failed = "none"
if rank == 0:
    try:
        fields.to_zero("flag", Failing(total))
    except OSError as e:
        failed = str(e).replace(" ", "_")
else:
    fields.to_zero("flag", None)

served = [fields, cells]
if rank == 0:
    view, cell_view = RankZeroView(fields, 0), RankZeroView(cells, 1)
    target = np.zeros((total, 4))
    view.fill("stress", target)
    requested = np.array_equal(target, whole["stress"]) and np.array_equal(view["coordinates"], whole["coordinates"])
    requested = requested and np.array_equal(cell_view["pressure"], np.repeat(np.arange(size), np.arange(1, size + 1)))
    end_requests()
else:
    serve_requests(served)
    requested = True
comm.Barrier()
ok = all(checks)
if rank == 0:
    ok = ok and all(np.array_equal(gathered[n], whole[n]) for n in whole) and np.array_equal(at, whole["stress"][picked])
    ok = ok and np.array_equal(pressure["pressure"], np.repeat(np.arange(size), np.arange(1, size + 1)))
    ok = ok and gathered["flag"].dtype == np.int64 and requested
else:
    ok = ok and gathered is None and at is None and pressure is None
rows = comm.gather((rank, len(ids), ok, failed))
if rank == 0:
    for row in rows:
        print(*row)
"""


@pytest.mark.parametrize("nranks", [1, 2, 3, 4])
def test_fields_in_parts_reach_rank_zero_whole_and_range_by_range(nranks):
    rows = script_rows(SCRIPT, nranks)
    print(rows)
    assert len(rows) == nranks
    assert all(ok == "True" for _, _, ok, _ in rows)
    assert rows[0][3] == ("no_space_left" if nranks > 1 else "none")
    if nranks >= 3:
        assert rows[0][1] == "0"
