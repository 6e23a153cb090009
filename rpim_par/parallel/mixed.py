"""The mixed (displacement-pressure) system of the projected formulation.  The cell
bulk modulus is split, kappa = kappa_1 + kappa_2 (bulk_split):

    [ K_dev + kappa_1 b^T W^-1 b   b^T       ] [u]   [f]
    [ b                           -W/kappa_2 ] [q] = [0],   q = kappa_2 b u / W,

which eliminates to K_dev + kappa b^T W^-1 b (the condensed form) with the
pressure p = -(kappa / kappa_2) q.  K_dev holds the bounded bulk modulus kept at
the points (core.volumetric), so the displacement block is compressible elasticity
(nu about 0.38-0.48) on which GAMG works, whatever nu; the stiff part is in the
pressure block, so that PCFIELDSPLIT (Schur complement, GAMG on the displacements)
keeps iteration counts bounded as nu -> 0.5.

Numbering: rank r owns the monolithic rows [start_r, start_r + n_u + n_p): first
its displacement DOFs (the solver DOFs 2 lo .. 2 hi of the single-field numbering),
then the pressures of its volumetric cells.
"""

import numpy as np
import scipy.sparse as sp

from . import linalg
from .comm import COMM
from .petsc import init


class MixedLayout:
    """Monolithic numbering of displacement DOFs and cell pressures (collective)."""

    def __init__(self, u_lo, n_u, n_p, dim):
        self.n_u, self.n_p, self.dim = n_u, n_p, dim
        sizes = np.array(COMM.allgather(n_u + n_p))
        self.offsets = np.concatenate([[0], np.cumsum(sizes)])
        self.start = int(self.offsets[COMM.rank])
        self.n_total = int(self.offsets[-1])
        self.u_starts = np.array(COMM.allgather(u_lo))

    def u_index(self, dofs):
        """Monolithic index of single-field solver DOFs (any rank's)."""
        r = np.searchsorted(self.u_starts, dofs, side="right") - 1
        return self.offsets[r] + dofs - self.u_starts[r]

    def p_index(self, local_groups):
        return self.start + self.n_u + np.asarray(local_groups)


def bulk_split(kappa, mu, condensed):
    """(kappa_1, kappa_2): the part of the cell bulk modulus kappa condensed into the
    displacement block (an augmented-Lagrangian term), kappa_1 = min(kappa / 2,
    condensed * mu), and the rest, in the pressure block.

    The default condensed = 0 (core.volumetric.CONDENSED_BULK; it was 2): the condensed
    term b^T W^-1 b couples every node of a volumetric cell's supports with every
    other, for no fewer iterations.  Measured, 2 ranks, rtol 1e-8, condensed 2 against 0
    (the same force to 1e-6): cases/indentation_3d.toml at 10,174 nodes 25.2 M against
    14.5 M nonzeros, 139 against 173 iterations, peak 1,011 against 726 MB per rank;
    cases/scaling_incompressible/indentation_0200k_nu4999.toml 43.5 M against 36.3 M,
    43 against 42 iterations, 1,782 against 1,453 MB, solve 27.9 against 21.7 s
    (benchmarks/mixed_preconditioners.py --set 'formulation.condensed_bulk=2');
    finite strain, cases/indentation_neohookean.toml: the same Newton iterations per
    load step and the same limit, t = 0.6844 reached after 235 s with both."""
    k1 = min(0.5 * kappa, condensed * mu)
    return k1, kappa - k1


def local_rows(layout, dev, rows_b, weights, kappa):
    """CSR (n_u + n_p, n_total) of this rank's rows of the mixed matrix, monolithic
    numbering, sorted columns (collective).  dev: the displacement block's rows of this
    rank (n_u, ndof), single-field columns (parallel.linalg.owned_csr); rows_b: the rank's
    volumetric rows b (n_p, ndof); weights: cell weights W (n_p,); kappa = kappa_2, the
    bulk modulus left to the pressure block.  The b^T entries of displacement rows
    another rank owns are sent to it; nothing of the size of the whole problem is
    formed, and besides dev only the result is (see _merged_rows)."""
    b = rows_b.tocoo()
    b_cols = layout.u_index(b.col.astype(np.int64))
    bt_rows, bt_cols = b_cols, layout.p_index(b.row)
    mine = (bt_rows >= layout.start) & (bt_rows < layout.start + layout.n_u)
    got = linalg.exchange_ghosts((bt_rows[~mine], bt_cols[~mine], b.data[~mine]), layout.offsets)
    bt = sp.csr_matrix((np.concatenate([b.data[mine], got[2]]),
                        (np.concatenate([bt_rows[mine], got[0]]) - layout.start,
                         np.concatenate([bt_cols[mine], got[1]]))), shape=(layout.n_u, layout.n_total))
    bt.sum_duplicates()  # canonical: sorted columns, as _merged_rows needs
    cells = np.arange(layout.n_p)
    bottom = sp.csr_matrix((np.concatenate([b.data, -weights / kappa]),
                            (np.concatenate([b.row, cells]), np.concatenate([b_cols, layout.p_index(cells)]))),
                           shape=(layout.n_p, layout.n_total))
    bottom.sum_duplicates()
    return _merged_rows(layout, dev, bt, bottom)


# Rows of the displacement block merged at a time: slices of at most this many
# entries bound the merge's work arrays (~40 bytes per entry).
MERGE_SLICE_ENTRIES = 4_000_000


def _merged_rows(layout, dev, bt, bottom):
    """The CSR [dev + bt; bottom] in monolithic numbering with sorted columns, written
    once into its final arrays: dev's columns renumbered (u_index keeps their order),
    bt's pressure columns (sorted, canonical CSR, n_u rows) inserted where they belong
    in each row, then the pressure rows `bottom` (canonical CSR).  Scipy's sum and
    vstack held three copies of the displacement block at once; this holds dev and the
    result (cases/indentation_3d.toml at 10,174 nodes, condensed_bulk 2, 2 ranks: rank
    0's peak after the assembly 1,001 MB with scipy, 977 MB merged; the same force to
    5e-12)."""
    n_u = layout.n_u
    counts = np.concatenate([np.diff(dev.indptr) + np.diff(bt.indptr), np.diff(bottom.indptr)])
    indptr = np.concatenate([[0], np.cumsum(counts, dtype=np.int64)])
    nnz = int(indptr[-1])
    index_type = np.int32 if max(nnz, layout.n_total) < 2**31 else np.int64
    indices = np.empty(nnz, dtype=index_type)
    data = np.empty(nnz)
    lo = 0
    while lo < n_u:
        hi = int(np.searchsorted(dev.indptr, dev.indptr[lo] + MERGE_SLICE_ENTRIES, side="right")) - 1
        hi = min(max(hi, lo + 1), n_u)
        _merge_slice(layout, dev, bt, lo, hi, indices[indptr[lo]:indptr[hi]], data[indptr[lo]:indptr[hi]])
        lo = hi
    indices[indptr[n_u]:] = bottom.indices
    data[indptr[n_u]:] = bottom.data
    out = sp.csr_matrix((data, indices, indptr.astype(index_type)), shape=(n_u + layout.n_p, layout.n_total),
                        copy=False)
    out.has_sorted_indices = True
    return out


def _merge_slice(layout, dev, bt, lo, hi, indices, data):
    """Rows [lo, hi) of dev and bt merged into `indices` and `data` (their part of the
    result): in row-major keys (row, column) both are sorted, so each bt entry goes
    after the dev entries of smaller key (a search) and the dev entries fill the rest
    in order."""
    d0, d1 = dev.indptr[lo], dev.indptr[hi]
    b0, b1 = bt.indptr[lo], bt.indptr[hi]
    dev_cols = layout.u_index(dev.indices[d0:d1].astype(np.int64))
    width = np.int64(layout.n_total)
    dev_keys = np.repeat(np.arange(hi - lo, dtype=np.int64), np.diff(dev.indptr[lo:hi + 1])) * width + dev_cols
    bt_keys = np.repeat(np.arange(hi - lo, dtype=np.int64), np.diff(bt.indptr[lo:hi + 1])) * width + bt.indices[b0:b1]
    bt_at = np.searchsorted(dev_keys, bt_keys) + np.arange(b1 - b0)
    del dev_keys, bt_keys
    is_dev = np.ones(len(indices), dtype=bool)
    is_dev[bt_at] = False
    indices[is_dev] = dev_cols
    data[is_dev] = dev.data[d0:d1]
    indices[bt_at] = bt.indices[b0:b1]
    data[bt_at] = bt.data[b0:b1]


def field_splits(layout, near_nullspace_from):
    """Index sets ('u', 'p') of the rank's rows; `near_nullspace_from(vec)` fills a
    displacement-layout Vec factory into the near-nullspace that GAMG uses on 'u'."""
    PETSc = init()
    is_u = PETSc.IS().createStride(layout.n_u, first=layout.start, step=1, comm=COMM)
    is_u.setBlockSize(layout.dim)  # GAMG on the displacement block aggregates nodes, not single DOFs
    is_p = PETSc.IS().createStride(layout.n_p, first=layout.start + layout.n_u, step=1, comm=COMM)
    template = PETSc.Vec().createMPI((layout.n_u, PETSc.DECIDE), bsize=layout.dim, comm=COMM)
    space = near_nullspace_from(template)
    is_u.compose("nearnullspace", space)
    template.destroy()
    return is_u, is_p, space


def schur_preconditioner(layout, weights, kappa, mu):
    """Diagonal approximation of the pressure Schur complement,
    S = -W/kappa_2 - b A_uu^-1 b^T ~ -(1/kappa_2 + 1/(kappa_1 + mu)) W (a scaled pressure
    mass matrix); `kappa` = (kappa_1, kappa_2)."""
    PETSc = init()
    S = PETSc.Mat().createAIJ(((layout.n_p, PETSc.DECIDE), (layout.n_p, PETSc.DECIDE)), nnz=(1, 0), comm=COMM)
    diag = S.createVecLeft()
    diag.getArray()[:] = -(1.0 / kappa[1] + 1.0 / (kappa[0] + mu)) * np.asarray(weights, dtype=float)
    S.setDiagonal(diag)
    S.assemble()
    diag.destroy()
    return S


def split_solution(layout, x):
    """(this rank's displacement DOFs, this rank's q = -pressure values) of a mixed solution."""
    arr = x.getArray()
    return arr[:layout.n_u].copy(), arr[layout.n_u:].copy()
