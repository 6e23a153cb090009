"""Distributed PETSc objects: the stiffness matrix from COO triplets, vectors,
gathers.  DOF d = 2 * (solver node index) + component; rank r owns the DOFs of
solver nodes ranges[r]:ranges[r+1]."""

import numpy as np

from .comm import COMM
from .petsc import init

PREFIX = "rpim_"


def create_matrix(n_owned_dofs, n_dofs, triplets):
    """MPIAIJ matrix (block size 2) preallocated exactly from COO `triplets` =
    (rows, cols, vals) in global DOF numbering; rows may belong to any rank
    (PETSc sums duplicates and moves off-rank entries to their owners)."""
    PETSc = init()
    rows, cols, vals = triplets
    A = PETSc.Mat().create(comm=COMM)
    A.setSizes(((n_owned_dofs, n_dofs), (n_owned_dofs, n_dofs)), bsize=2)
    A.setType(PETSc.Mat.Type.AIJ)
    A.setOptionsPrefix(PREFIX)
    A.setPreallocationCOO(rows.astype(PETSc.IntType), cols.astype(PETSc.IntType))
    A.setValuesCOO(vals.astype(PETSc.ScalarType), addv=PETSc.InsertMode.INSERT_VALUES)
    A.assemble()
    A.setOption(PETSc.Mat.Option.NEW_NONZERO_ALLOCATION_ERR, True)
    return A


def matrix_info(A):
    """Global nonzeros and mallocs of A (collective)."""
    info = A.getInfo(A.InfoType.GLOBAL_SUM)
    return {"nonzeros": int(info["nz_used"]), "mallocs": int(info["mallocs"])}


def vector_from_owned(A, owned_values, bsize=2):
    """Distributed vector (layout of A's columns) holding this rank's `owned_values`."""
    v = A.createVecRight()
    v.setBlockSize(bsize)
    v.getArray()[:] = owned_values
    return v


def gather_to_all(v):
    """Full copy (numpy, global order) of the distributed vector v on every rank."""
    PETSc = init()
    scatter, full = PETSc.Scatter.toAll(v)
    scatter.scatter(v, full, addv=PETSc.InsertMode.INSERT_VALUES, mode=PETSc.ScatterMode.FORWARD)
    out = full.getArray().copy()
    scatter.destroy()
    full.destroy()
    return out


def gather_rows_to_zero(local):
    """Concatenate each rank's numpy rows on rank 0 (others get None)."""
    parts = COMM.gather(np.ascontiguousarray(local), root=0)
    return None if parts is None else np.concatenate(parts, axis=0)


def rigid_body_modes(A, owned_coordinates):
    """Near-nullspace of 2D elasticity (two translations, one rotation) for GAMG;
    A is the matrix, or a Vec with the displacement layout."""
    PETSc = init()
    coords = A.duplicate() if isinstance(A, PETSc.Vec) else A.createVecRight()
    coords.setBlockSize(2)
    coords.getArray()[:] = np.asarray(owned_coordinates, dtype=float).ravel()
    space = PETSc.NullSpace().createRigidBody(coords)
    coords.destroy()
    return space


def axial_translation(A):
    """Near-nullspace of axisymmetric elasticity: the rigid translation along z
    (u_z = 1 normalised; rotations and radial motions are not rigid on a ring)."""
    PETSc = init()
    v = A.duplicate() if isinstance(A, PETSc.Vec) else A.createVecRight()
    v.setBlockSize(2)
    arr = v.getArray()
    arr[:] = 0.0
    arr[1::2] = 1.0
    v.normalize()
    space = PETSc.NullSpace().create(vectors=[v], comm=COMM)
    v.destroy()
    return space
