"""The mixed (displacement-pressure) system of the projected formulation.  The bulk
modulus is split, kappa = kappa_1 + kappa_2 with kappa_1 = min(kappa / 2, 2 mu):

    [ K_dev + kappa_1 b^T W^-1 b   b^T       ] [u]   [f]
    [ b                           -W/kappa_2 ] [q] = [0],   q = kappa_2 b u / W,

which eliminates to K_dev + kappa b^T W^-1 b (the condensed form) with the
pressure p = -(kappa / kappa_2) q.  The displacement block is ordinary compressible
elasticity (nu about 0.3), on which GAMG works, whatever nu; the stiff part
moves into the pressure block (an augmented-Lagrangian split), so that PCFIELDSPLIT
(Schur complement, GAMG on the displacements) keeps iteration counts bounded as
nu -> 0.5.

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


def bulk_split(kappa, mu):
    """(kappa_1, kappa_2): the part condensed into the displacement block, the rest."""
    k1 = min(0.5 * kappa, 2.0 * mu)
    return k1, kappa - k1


def local_rows(layout, dev, rows_b, weights, kappa):
    """CSR (n_u + n_p, n_total) of this rank's rows of the mixed matrix, monolithic
    numbering (collective).  dev: the displacement block's rows of this rank (n_u, ndof),
    single-field columns (parallel.linalg.owned_csr); rows_b: the rank's volumetric rows
    b (n_p, ndof); weights: cell weights W (n_p,); kappa = kappa_2, the bulk modulus left
    to the pressure block.  The b^T entries of displacement rows another rank owns
    are sent to it; nothing of the size of the whole problem is formed."""
    b = rows_b.tocoo()
    b_cols = layout.u_index(b.col.astype(np.int64))
    bt_rows, bt_cols = b_cols, layout.p_index(b.row)
    mine = (bt_rows >= layout.start) & (bt_rows < layout.start + layout.n_u)
    got = linalg.exchange_ghosts((bt_rows[~mine], bt_cols[~mine], b.data[~mine]), layout.offsets)
    bt = sp.csr_matrix((np.concatenate([b.data[mine], got[2]]),
                        (np.concatenate([bt_rows[mine], got[0]]) - layout.start,
                         np.concatenate([bt_cols[mine], got[1]]))), shape=(layout.n_u, layout.n_total))
    top = sp.csr_matrix((dev.data, layout.u_index(dev.indices.astype(np.int64)), dev.indptr),
                        shape=(layout.n_u, layout.n_total)) + bt  # u_index keeps the column order
    cells = np.arange(layout.n_p)
    bottom = sp.csr_matrix((np.concatenate([b.data, -weights / kappa]),
                            (np.concatenate([b.row, cells]), np.concatenate([b_cols, layout.p_index(cells)]))),
                           shape=(layout.n_p, layout.n_total))
    out = sp.vstack([top, bottom], format="csr")
    out.sort_indices()
    return out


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
