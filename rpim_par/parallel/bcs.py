"""Essential boundary conditions imposed directly (RPIM shape functions are
Kronecker-delta interpolants) while keeping the matrix symmetric, and reactions."""

import numpy as np

from .comm import COMM
from .petsc import init


def reaction_rows(A, constrained_owned):
    """The rows of the (unconstrained) stiffness A at this rank's constrained DOFs,
    kept to compute reactions R = K u - f after the solve."""
    PETSc = init()
    rstart, rend = A.getOwnershipRange()
    is_rows = PETSc.IS().createGeneral(np.asarray(constrained_owned, dtype=PETSc.IntType), comm=COMM)
    is_cols = PETSc.IS().createStride(rend - rstart, first=rstart, step=1, comm=COMM)
    K_c = A.createSubMatrix(is_rows, is_cols)
    is_rows.destroy()
    is_cols.destroy()
    return K_c


def apply_dirichlet(A, b, constrained_owned, values_owned):
    """Impose u[dofs] = values symmetrically: b -= A[:, dofs] values, then zero the
    rows and columns of dofs, put the mean diagonal of A there and set b[dofs]
    = diagonal * values (so the solve returns the prescribed values exactly,
    and the scaling of those rows matches the rest of the matrix for GAMG)."""
    PETSc = init()
    diag = A.getDiagonal()
    n = diag.getSize()
    scale = diag.sum() / n if n else 1.0
    diag.destroy()
    x = A.createVecRight()
    x.set(0.0)
    rstart, _ = A.getOwnershipRange()
    dofs = np.asarray(constrained_owned, dtype=PETSc.IntType)
    x.getArray()[dofs - rstart] = values_owned
    A.zeroRowsColumns(dofs, diag=scale, x=x, b=b)
    x.destroy()
    return scale
