"""Distributed PETSc objects: the stiffness matrix from each rank's rows, vectors,
gathers.  DOF d = dim * (solver node index) + component; rank r owns the DOFs of
solver nodes ranges[r]:ranges[r+1]; the block size is dim."""

import numpy as np
from mpi4py import MPI

from ..core import allocator, rowsum

from .comm import COMM, event
from .options import PREFIX
from .petsc import init


MPI_TYPES = {np.int32: MPI.INT32_T, np.int64: MPI.INT64_T, np.float64: MPI.DOUBLE}


def exchange_ghosts(ghosts, dof_ranges):
    """Send each ghost triplet (rows, cols, vals) to the rank owning its row (DOF
    offsets dof_ranges (nranks + 1,)); returns the triplets received for this
    rank's rows, with the index type of the rows sent.  Only partition-interface rows
    travel; triplets already in the order of their owners are sent without a copy."""
    rows, cols, vals = ghosts
    return to_owners(rows, (cols, np.asarray(vals, dtype=np.float64)), dof_ranges)


def entries_to_owners(indices, values, ranges):
    """(indices, values) of the entries that all ranks hold for this rank's range of
    indices (offsets ranges (nranks + 1,)), in rank order (collective): each entry
    travels to its owner only."""
    return to_owners(np.asarray(indices, dtype=np.int64), (np.asarray(values, dtype=np.float64),), ranges)


def to_owners(rows, columns, ranges):
    """Entry i of rows (m,) and of each array in columns goes to the rank whose offsets
    ranges (nranks + 1,) hold rows[i]; returns (rows, *columns) that all ranks sent
    this rank, in rank order (collective; arrays of int32, int64 or float64, each
    (m,) or (m, k): a row travels whole).  Entries already in the order of their
    owners are sent without a copy."""
    arrays = [rows, *columns]
    dest = np.searchsorted(ranges, rows, side="right") - 1
    if np.any(dest[1:] < dest[:-1]):
        sort = np.argsort(dest, kind="stable")
        arrays, dest = [a[sort] for a in arrays], dest[sort]
        del sort
    send_counts = np.bincount(dest, minlength=COMM.size).astype(np.int64)
    del dest
    recv_counts = np.empty_like(send_counts)
    COMM.Alltoall(send_counts, recv_counts)
    send_displ = np.concatenate([[0], np.cumsum(send_counts)[:-1]])
    recv_displ = np.concatenate([[0], np.cumsum(recv_counts)[:-1]])
    out = []
    for arr in arrays:
        arr = np.ascontiguousarray(arr)
        mpi_type = MPI_TYPES[arr.dtype.type]
        width = int(np.prod(arr.shape[1:], dtype=np.int64))  # values per row
        got = np.empty((int(recv_counts.sum()), *arr.shape[1:]), dtype=arr.dtype)
        COMM.Alltoallv([arr, width * send_counts, width * send_displ, mpi_type],
                       [got, width * recv_counts, width * recv_displ, mpi_type])
        out.append(got)
    return tuple(out)


def create_matrix_from_rows(owned, n_dofs, dof_ranges, bsize):
    """MPIAIJ matrix (block size bsize = dim), exactly preallocated, from this rank's
    core.rowsum.OwnedRows: the ghost contributions go to their owners, every rank
    sums its rows into CSR, and PETSc takes the CSR arrays directly (no COO sort,
    no off-process stash; peak memory about two copies of the local rows).  The
    freed rows' memory goes back to the system (core/allocator.py)."""
    A = matrix_from_csr(owned_csr(owned, dof_ranges), n_dofs, bsize)
    allocator.release_free_heap()
    return A


def owned_csr(owned, dof_ranges):
    """CSR of this rank's rows of a core.rowsum.OwnedRows, the contributions other
    ranks computed for them received (collective)."""
    with event("RPIM ghost exchange"):
        ghosts = owned.ghosts()
        received = exchange_ghosts(ghosts, dof_ranges)
        del ghosts
    allocator.release_free_heap()  # the chunks' freed work arrays and the ghosts sent
    with event("RPIM sum rows"):
        return owned.owned_csr(extra=received)


def matrix_from_csr(csr, n_global, bsize):
    """MPIAIJ matrix (block size bsize) of this rank's rows csr (n_owned, n_global),
    sorted columns; a later nonzero outside the pattern is an error.  Consumes csr:
    its arrays are split in place into the columns this rank owns and the others
    (core.rowsum.split_at_columns), and PETSc takes both blocks as they are
    (MatCreateMPIAIJWithSplitArrays: no copy, no search per entry; the matrix keeps
    the arrays)."""
    PETSc = init()
    n_owned = csr.shape[0]
    lo = COMM.exscan(n_owned) or 0
    with event("RPIM MatCreate CSR"):
        diagonal, off = rowsum.split_at_columns(csr, lo, lo + n_owned, PETSc.IntType)
        del csr
        off_rank = len(np.unique(off[1]))
        A = PETSc.Mat().createAIJWithArrays(size=((n_owned, n_global), (n_owned, n_global)), csr=(diagonal, off),
                                            comm=COMM)
        A.setBlockSizes(bsize, bsize)  # the layouts' (GAMG's nodes); the arrays do not depend on it
    A.setOptionsPrefix(PREFIX)
    A.setOption(PETSc.Mat.Option.NEW_NONZERO_ALLOCATION_ERR, True)
    A.setAttr(OFF_RANK_COLUMNS, off_rank)
    return A


# The attribute of a matrix from matrix_from_csr: the number of distinct columns of
# its rows outside the rank's own range (the ghost DOFs its MatMult gathers)
OFF_RANK_COLUMNS = "rpim_off_rank_columns"


def mark_symmetric(A, symmetric):
    """Tell PETSc that A is symmetric, and stays so through refills (if `symmetric`)."""
    if symmetric:
        PETSc = init()
        A.setOption(PETSc.Mat.Option.SYMMETRIC, True)
        A.setOption(PETSc.Mat.Option.SYMMETRY_ETERNAL, True)


def refill_matrix(A, owned, dof_ranges):
    """Replace the values of A (made by create_matrix_from_rows) by this rank's new
    core.rowsum.OwnedRows of the same sparsity (or a subset of it)."""
    refill_from_csr(A, owned_csr(owned, dof_ranges))


def refill_from_csr(A, csr):
    """Replace the values of A (made by matrix_from_csr) by this rank's rows csr: no
    new preallocation; entries of the pattern csr lacks become zero, a nonzero outside
    it is a PETSc error (NEW_NONZERO_ALLOCATION_ERR)."""
    PETSc = init()
    A.zeroEntries()
    A.setValuesCSR(csr.indptr.astype(PETSc.IntType), csr.indices.astype(PETSc.IntType), csr.data,
                   addv=PETSc.InsertMode.INSERT_VALUES)
    A.assemble()


def matrix_info(A):
    """Global nonzeros and mallocs of A (collective)."""
    info = A.getInfo(A.InfoType.GLOBAL_SUM)
    return {"nonzeros": int(info["nz_used"]), "mallocs": int(info["mallocs"])}


def vector_from_owned(A, owned_values, bsize):
    """Distributed vector (layout of A's columns) holding this rank's `owned_values`."""
    v = A.createVecRight()
    v.setBlockSize(bsize)
    v.getArray()[:] = owned_values
    return v


class GhostValues:
    """The entries `indices` (global, any rank's) of distributed vectors laid out like
    `like`, fetched by a PETSc scatter made once (collective, as is each call)."""

    def __init__(self, like, indices):
        PETSc = init()
        self._wanted = PETSc.IS().createGeneral(np.asarray(indices, dtype=PETSc.IntType), comm=PETSc.COMM_SELF)
        self._out = PETSc.Vec().createSeq(len(indices), comm=PETSc.COMM_SELF)
        self._scatter = PETSc.Scatter().create(like, self._wanted, self._out, None)

    def __call__(self, v):
        """The values (len(indices),) of v."""
        PETSc = init()
        self._scatter.scatter(v, self._out, addv=PETSc.InsertMode.INSERT_VALUES, mode=PETSc.ScatterMode.FORWARD)
        return self._out.getArray().copy()

    def destroy(self):
        for obj in (self._scatter, self._out, self._wanted):
            obj.destroy()


def values_at(v, indices):
    """Values (len(indices),) of the distributed vector v at its global `indices`
    (any rank's): a PETSc scatter of just those entries (collective)."""
    fetch = GhostValues(v, indices)
    values = fetch(v)
    fetch.destroy()
    return values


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
    """Near-nullspace of elasticity (dim translations and dim (dim - 1) / 2 rotations)
    for GAMG from owned node coordinates (n, dim); A is the matrix, or a Vec with the
    displacement layout.  Also the right one in
    axisymmetry, where only the axial translation is an exact zero-energy mode:
    GAMG needs the locally smooth modes of both displacement components to build
    its coarse spaces (measured, 45,608-node indentation, CG + GAMG to 1e-8: 25
    iterations with these three vectors, 304 with the axial translation alone)."""
    PETSc = init()
    coords = A.duplicate() if isinstance(A, PETSc.Vec) else A.createVecRight()
    owned_coordinates = np.asarray(owned_coordinates, dtype=float)
    coords.setBlockSize(owned_coordinates.shape[1])
    coords.getArray()[:] = owned_coordinates.ravel()
    space = PETSc.NullSpace().createRigidBody(coords)
    coords.destroy()
    return space
