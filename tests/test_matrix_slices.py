"""parallel/linalg.matrix_from_csr hands PETSc the rows in slices and drops each slice
taken: the matrix must equal the rows, exactly preallocated, whatever the slicing."""

import numpy as np
import pytest
import scipy.sparse as sp

from rpim_par.parallel import linalg


def _rows(n=60, density=0.2, seed=3):
    m = sp.random(n, n, density=density, random_state=seed, format="csr")
    m.data += 1.0  # no exact zeros: every stored entry is a nonzero
    m.sort_indices()
    return m


def test_row_slices_cover_every_row_once_and_respect_the_budget():
    m = _rows()
    slices = linalg.row_slices(m.indptr.astype(np.int64), 25)
    assert slices[0][0] == 0 and slices[-1][1] == m.shape[0]
    assert all(a[1] == b[0] for a, b in zip(slices, slices[1:]))
    assert all(m.indptr[e] - m.indptr[f] <= 25 or e - f == 1 for f, e in slices)


@pytest.mark.parametrize("entries", [25, linalg.ROWS_PER_SLICE_ENTRIES])
def test_diagonal_counts_split_each_row_at_the_owned_columns(monkeypatch, entries):
    monkeypatch.setattr(linalg, "ROWS_PER_SLICE_ENTRIES", entries)
    m = _rows().tolil()
    m[[0, 7, 8, 59], :] = 0.0  # empty rows, the first and the last among them
    m = m.tocsr()
    m.eliminate_zeros()
    assert np.sum(np.diff(m.indptr) == 0) >= 4
    inside, outside, off = linalg.diagonal_counts(m.indptr.astype(np.int64), m.indices, 17, 41)
    dense = m.toarray() != 0
    np.testing.assert_array_equal(inside, dense[:, 17:41].sum(axis=1))
    np.testing.assert_array_equal(outside, dense[:, :17].sum(axis=1) + dense[:, 41:].sum(axis=1))
    assert off == np.sum(dense[:, :17].any(axis=0)) + np.sum(dense[:, 41:].any(axis=0))  # distinct off-range columns


def test_matrix_from_csr_in_many_slices_equals_the_rows(monkeypatch):
    m = _rows(n=3000, density=0.01)  # 90,000 entries: slices of many whole memory pages
    expected = m.copy()
    monkeypatch.setattr(linalg, "ROWS_PER_SLICE_ENTRIES", 5000)  # 18 slices
    A = linalg.matrix_from_csr(m, m.shape[0], 1)
    indptr, indices, data = A.getValuesCSR()
    got = sp.csr_matrix((data, indices, indptr), shape=m.shape)
    assert abs(got - expected).max() == 0.0
    assert linalg.matrix_info(A) == {"nonzeros": expected.nnz, "mallocs": 0}
    assert np.count_nonzero(m.data) < expected.nnz // 2  # the rows were consumed on the way
