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

from .comm import COMM
from .options import PREFIX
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


def mixed_triplets(layout, dev_triplets, rows_b, weights, kappa):
    """COO triplets of the mixed matrix from the displacement block's triplets
    (single-field numbering), the rank's volumetric rows b (n_p, ndof), cell weights
    W (n_p,) and kappa = kappa_2, the bulk modulus left to the pressure block."""
    r, c, v = dev_triplets
    b = rows_b.tocoo()
    pr = layout.p_index(b.row)
    uc = layout.u_index(b.col.astype(np.int64))
    diag = layout.p_index(np.arange(layout.n_p))
    rows = np.concatenate([layout.u_index(r), pr, uc, diag])
    cols = np.concatenate([layout.u_index(c), uc, pr, diag])
    vals = np.concatenate([v, b.data, b.data, -weights / kappa])
    return rows.astype(np.int64), cols.astype(np.int64), vals


def create(layout, triplets):
    """The mixed MPIAIJ matrix (block size 1), exactly preallocated through COO."""
    PETSc = init()
    rows, cols, vals = triplets
    n = layout.n_u + layout.n_p
    A = PETSc.Mat().create(comm=COMM)
    A.setSizes(((n, layout.n_total), (n, layout.n_total)))
    A.setType(PETSc.Mat.Type.AIJ)
    A.setOptionsPrefix(PREFIX)
    A.setPreallocationCOO(rows.astype(PETSc.IntType), cols.astype(PETSc.IntType))
    A.setValuesCOO(vals.astype(PETSc.ScalarType), addv=PETSc.InsertMode.INSERT_VALUES)
    A.assemble()
    return A


def refill(A, triplets):
    """New values of the same COO pattern (as given to create): no new preallocation."""
    PETSc = init()
    A.setValuesCOO(triplets[2].astype(PETSc.ScalarType), addv=PETSc.InsertMode.INSERT_VALUES)
    A.assemble()


def field_splits(layout, near_nullspace_from):
    """Index sets ('u', 'p') of the rank's rows; `near_nullspace_from(vec)` fills a
    displacement-layout Vec factory into the near-nullspace that GAMG uses on 'u'."""
    PETSc = init()
    is_u = PETSc.IS().createStride(layout.n_u, first=layout.start, step=1, comm=COMM)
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
    start, _ = S.getOwnershipRange()
    for i, w in enumerate(weights):
        S.setValue(start + i, start + i, -(1.0 / kappa[1] + 1.0 / (kappa[0] + mu)) * w)
    S.assemble()
    return S


def split_solution(layout, x):
    """(this rank's displacement DOFs, this rank's q = -pressure values) of a mixed solution."""
    arr = x.getArray()
    return arr[:layout.n_u].copy(), arr[layout.n_u:].copy()
