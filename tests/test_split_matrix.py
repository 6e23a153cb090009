"""parallel/linalg.matrix_from_csr hands PETSc each rank's rows split in place into
the columns the rank owns and the others (core.rowsum.split_at_columns,
MatCreateMPIAIJWithSplitArrays): the matrix must equal the rows, with the block size
asked for, on one rank and on several, also where a rank's rows have no entry
outside its own columns."""

import numpy as np
import pytest
import scipy.sparse as sp

from helpers import script_rows
from rpim_par.core import rowsum
from rpim_par.parallel import linalg


def _rows(n=60, density=0.2, seed=3):
    m = sp.random(n, n, density=density, random_state=seed, format="csr")
    m.data += 1.0  # no exact zeros: every stored entry is a nonzero
    m.sort_indices()
    return m


@pytest.mark.parametrize("kernel", ["numpy", "numba"])
def test_split_at_columns_gives_both_blocks_in_row_order(monkeypatch, kernel):
    monkeypatch.setenv(rowsum.KERNEL_VARIABLE, kernel)
    m = _rows().tolil()
    m[[0, 7, 8, 59], :] = 0.0  # empty rows, the first and the last among them
    m[3, 17:41] = 0.0  # a row with no entry in the owned columns
    m = m.tocsr()
    m.eliminate_zeros()
    dense = m.toarray()
    (dp, dc, dv), (op, oc, ov) = rowsum.split_at_columns(m, 17, 41, np.int32)
    assert all(a.dtype == np.int32 for a in (dp, dc, op, oc))
    diagonal = sp.csr_matrix((dv, dc, dp), shape=(60, 24)).toarray()
    off = sp.csr_matrix((ov, oc, op), shape=(60, 60)).toarray()
    np.testing.assert_array_equal(diagonal, dense[:, 17:41])
    np.testing.assert_array_equal(off[:, 17:41], 0.0)
    np.testing.assert_array_equal(off[:, :17], dense[:, :17])
    np.testing.assert_array_equal(off[:, 41:], dense[:, 41:])
    for ptr, cols in ((dp, dc), (op, oc)):  # sorted within each row, as PETSc needs them
        assert all(np.all(np.diff(cols[a:b]) > 0) for a, b in zip(ptr[:-1], ptr[1:]))


def test_matrix_from_csr_on_one_rank_equals_the_rows():
    m = _rows(n=3000, density=0.01)
    expected = m.copy()
    A = linalg.matrix_from_csr(m, m.shape[0], 2)
    indptr, indices, data = A.getValuesCSR()
    got = sp.csr_matrix((data, indices, indptr), shape=m.shape)
    assert abs(got - expected).max() == 0.0
    assert A.getBlockSizes() == (2, 2)
    assert linalg.matrix_info(A) == {"nonzeros": expected.nnz, "mallocs": 0}


SCRIPT = """
import sys
sys.argv[0] = "split_matrix"  # not python's "-c", which PETSc would read as an option
import numpy as np, scipy.sparse as sp
from rpim_par.parallel import linalg
from rpim_par.parallel.comm import COMM
n, bsize, coupled = 240, int(sys.argv[1]), sys.argv[2] == "coupled"
whole = sp.random(n, n, density=0.05, random_state=5, format="csr")
whole = whole + whole.T + 10 * sp.eye(n)
lo, hi = COMM.rank * n // COMM.size // 6 * 6, (COMM.rank + 1) * n // COMM.size // 6 * 6
if COMM.rank == COMM.size - 1:
    hi = n
if not coupled:  # each rank's rows only in its own columns: no off-diagonal block
    whole = sp.block_diag([whole[a:b, a:b] for a, b in
                           [(r * n // COMM.size // 6 * 6, n if r == COMM.size - 1 else (r + 1) * n // COMM.size // 6 * 6)
                            for r in range(COMM.size)]], format="csr")
mine = whole[lo:hi].tocsr()
mine.sort_indices()
A = linalg.matrix_from_csr(mine.copy(), n, bsize)
x = np.sin(np.arange(n))
X = A.createVecRight()
X.getArray()[:] = x[lo:hi]
Y = A.createVecLeft()
A.mult(X, Y)
row = (COMM.rank, A.getBlockSizes()[0], X.getBlockSize(), A.getOwnershipRange()[0] == lo,
       np.abs(Y.getArray() - mine @ x).max(), linalg.matrix_info(A)["nonzeros"] == whole.nnz,
       A.getAttr(linalg.OFF_RANK_COLUMNS) == len(np.setdiff1d(mine.indices, np.arange(lo, hi))))
rows = COMM.gather(row)
if COMM.rank == 0:
    for row in rows:
        print(*row)
"""


@pytest.mark.parametrize("coupling", ["coupled", "uncoupled"])
def test_matrix_from_csr_on_three_ranks_multiplies_as_the_rows(coupling):
    rows = script_rows(SCRIPT, 3, ["3", coupling])
    assert sorted(r[0] for r in rows) == ["0", "1", "2"]
    for rank, bs, vec_bs, lo_ok, err, nnz_ok, off_ok in rows:
        assert (bs, vec_bs, lo_ok, nnz_ok, off_ok) == ("3", "3", "True", "True", "True")
        assert float(err) < 1e-12
