"""parallel.mixed.stacked_rows (the mixed matrix's rows, built in one allocation)
against scipy's sum and vstack of the same blocks, on random rows, in slices small
enough that the displacement block is copied in many pieces."""

import numpy as np
import scipy.sparse as sp

from rpim_par.parallel import mixed


class _TwoRankLayout:
    """The monolithic numbering of rank 0 of two: [u of rank 0, p of rank 0, u of
    rank 1, p of rank 1]; single-field DOFs of rank 1 start at n_u."""

    def __init__(self, n_u, n_p, n_u1, n_p1):
        self.n_u, self.n_p = n_u, n_p
        self.n_total = n_u + n_p + n_u1 + n_p1

    def u_index(self, dofs):
        dofs = np.asarray(dofs)
        return np.where(dofs < self.n_u, dofs, dofs + self.n_p)


def test_stacked_rows_equal_scipy_sum_and_vstack(monkeypatch):
    rng = np.random.default_rng(3)
    layout = _TwoRankLayout(n_u=300, n_p=20, n_u1=250, n_p1=15)
    n_single = 300 + 250
    dev = sp.random(layout.n_u, n_single, density=0.05, random_state=rng, format="csr")
    p_cols = np.concatenate([np.arange(300, 320), np.arange(570, 585)])  # both ranks' pressures
    small = sp.random(layout.n_u, len(p_cols), density=0.1, random_state=rng, format="csr")
    bt = sp.csr_matrix((small.data, p_cols[small.indices], small.indptr), shape=(layout.n_u, layout.n_total))
    bottom = sp.random(layout.n_p, layout.n_total, density=0.05, random_state=rng, format="csr")
    monkeypatch.setattr(mixed, "STACK_SLICE", 97)  # many slices, some splitting rows' neighbours
    got = mixed.stacked_rows(layout, dev, bt, bottom)
    mapped = sp.csr_matrix((dev.data, layout.u_index(dev.indices), dev.indptr), shape=(layout.n_u, layout.n_total))
    want = sp.vstack([mapped + bt, bottom], format="csr")
    want.sort_indices()
    assert np.array_equal(got.indptr, want.indptr)
    assert np.array_equal(got.indices, want.indices)
    assert np.array_equal(got.data, want.data)
