"""The rows of the mixed u-p matrix (parallel/mixed.py): the merge that writes the
displacement rows, their b^T entries and the pressure rows straight into one sorted
CSR must give scipy's sum and vstack exactly, also where the monolithic numbering
interleaves other ranks' displacement and pressure columns."""

import numpy as np
import scipy.sparse as sp

from rpim_par.parallel import mixed


class _Layout(mixed.MixedLayout):
    """The layout of rank 1 of 3 ranks, without MPI: rank r owns n_u[r] displacement
    DOFs (single-field numbering, consecutive) and n_p[r] pressures."""

    def __init__(self, n_u, n_p, rank=1):
        self.n_u, self.n_p, self.dim = n_u[rank], n_p[rank], 3
        self.offsets = np.concatenate([[0], np.cumsum(np.add(n_u, n_p))])
        self.start = int(self.offsets[rank])
        self.n_total = int(self.offsets[-1])
        self.u_starts = np.concatenate([[0], np.cumsum(n_u)[:-1]])


def _random_rows(rng, nrows, ncols, per_row, cols=None):
    rows = np.repeat(np.arange(nrows), per_row)
    pick = rng.integers(0, ncols, size=len(rows)) if cols is None else rng.choice(cols, size=len(rows))
    m = sp.csr_matrix((rng.standard_normal(len(rows)), (rows, pick)), shape=(nrows, ncols))
    m.sum_duplicates()
    return m


def test_merged_rows_equal_scipys_sum_and_vstack(monkeypatch):
    rng = np.random.default_rng(3)
    layout = _Layout(n_u=[30, 45, 24], n_p=[5, 7, 4])
    ndof = 30 + 45 + 24
    dev = _random_rows(rng, layout.n_u, ndof, 20)
    dev.indices = dev.indices.astype(np.int32)
    p_cols = np.concatenate([np.arange(layout.offsets[r] + n, layout.offsets[r + 1]) for r, n in enumerate([30, 45, 24])])
    bt = _random_rows(rng, layout.n_u, layout.n_total, 3, cols=p_cols)
    bottom = _random_rows(rng, layout.n_p, layout.n_total, 12)
    renumbered = sp.csr_matrix((dev.data, layout.u_index(dev.indices.astype(np.int64)), dev.indptr),
                               shape=(layout.n_u, layout.n_total))
    expected = sp.vstack([renumbered + bt, bottom], format="csr")
    expected.sort_indices()
    monkeypatch.setattr(mixed, "MERGE_SLICE_ENTRIES", 50)  # several slices, some of one row
    got = mixed._merged_rows(layout, dev, bt, bottom)
    assert got.shape == expected.shape
    assert np.array_equal(got.indptr, expected.indptr)
    assert np.array_equal(got.indices, expected.indices)
    assert np.array_equal(got.data, expected.data)
    assert got.has_sorted_indices and np.all(np.diff(got.indices[got.indptr[5]:got.indptr[6]]) > 0)
