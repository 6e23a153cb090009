"""The linear system of a run and its solve, behind one interface for the
displacement-only system (K u = f, CG + GAMG) and the mixed u-p system of the
projected formulation (FGMRES + fieldsplit, parallel/mixed.py):

    system.assemble(rows, vol_rows, vol_weights)   matrix from each rank's rows; again
                                                   with the same sparsity: values refilled
    system.constrain(f_owned, dofs, values)        right-hand side, reaction rows, Dirichlet
    system.make_solver(rigid_body_modes)           KSP with the near-nullspace
    system.solve()                                 -> KSP info
    system.displacement()                          (N, dim) in solver order, every rank
                                                   (small runs and tests: O(N) per rank)
    system.owned_displacement()                    (n_owned, dim) this rank's nodes
    system.displacement_at(dofs)                   at any rank's solver DOFs (a scatter)
    system.cell_pressure(vol, vol_rows, vol_weights)   projected formulation
    system.reactions(f_owned)                      (constrained DOFs, R = K u - f) of this rank

A nonlinear loop calls assemble, constrain and solve again on the same object: the
matrix keeps its sparsity and preallocation (no new MatCreate), its values are
refilled.
"""

import numpy as np
import scipy.sparse as sp
from . import bcs, linalg, mixed, solver
from .comm import allgather


class DisplacementSystem:
    """K u = f on the solver DOFs dim * [lo, hi) of this rank (block size dim);
    symmetric: the matrix is symmetric by construction (told to PETSc, whose GAMG
    then does not symmetrise its graph; a linear law's, not a finite-strain tangent)."""

    def __init__(self, dim, dof_ranges, rank, symmetric=False):
        self.dim, self.dof_ranges, self.symmetric = dim, np.asarray(dof_ranges), symmetric
        self.lo, self.hi = int(self.dof_ranges[rank]), int(self.dof_ranges[rank + 1])
        self.n_dofs = int(self.dof_ranges[-1])
        self.A = self.b = self.x = self.K_c = self.ksp = self.near = None
        self.constrained = np.zeros(0, dtype=np.int64)

    def condensed_bulk(self, vol):
        """The cell bulk modulus whose volumetric energy goes into the matrix: all of it."""
        return vol.kappa_cells

    def row(self, dofs):
        """Matrix row of solver DOFs."""
        return dofs

    def assemble(self, owned_rows, vol_rows=None, vol_weights=None):
        """Create the matrix from core.rowsum.OwnedRows, or refill its values."""
        if self.A is None:
            self.A = linalg.create_matrix_from_rows(owned_rows, self.n_dofs, self.dof_ranges, self.dim)
            linalg.mark_symmetric(self.A, self.symmetric)
        else:
            linalg.refill_matrix(self.A, owned_rows, self.dof_ranges)
        return linalg.matrix_info(self.A)

    def fix_pattern(self, owned_rows, vol_rows=None):
        """Create the matrix from structural rows (every entry a later refill can have)."""
        self.A = linalg.create_matrix_from_rows(owned_rows, self.n_dofs, self.dof_ranges, self.dim)
        self.A.zeroEntries()

    def _rhs(self, f_owned):
        return linalg.vector_from_owned(self.A, f_owned, bsize=self.dim)

    def constrain(self, f_owned, dofs, values):
        """Right-hand side from this rank's loads f_owned (hi - lo,); reaction rows and
        u = values at this rank's constrained solver DOFs (sorted)."""
        for obj in (self.b, self.K_c):
            if obj is not None:
                obj.destroy()
        self.constrained = np.asarray(dofs)
        self.b = self._rhs(f_owned)
        self.K_c = bcs.reaction_rows(self.A, self.row(self.constrained))
        bcs.apply_dirichlet(self.A, self.b, self.row(self.constrained), values)

    def make_solver(self, rigid_body_modes, ksp=None, setup=True):
        """The KSP; rigid_body_modes(like) -> the near-nullspace of a displacement layout;
        ksp: configure this one (a SNES's) instead of a new one."""
        if self.ksp is None:
            self.near = rigid_body_modes(self.A)
            self.ksp = solver.make_ksp(self.A, self.near, ksp=ksp)
        if setup:
            solver.setup(self.ksp)
        return self.ksp

    def solve(self):
        if self.x is None:
            self.x = self.A.createVecRight()
        return solver.solve(self.ksp, self.b, self.x)

    def displacement(self):
        """(N, dim) nodal displacements in solver order, on every rank."""
        return linalg.gather_to_all(self.x).reshape(-1, self.dim)

    def owned_displacement(self):
        """(n_owned, dim) the displacements of this rank's nodes, in solver order."""
        return self.x.getArray().copy().reshape(-1, self.dim)

    def displacement_at(self, dofs):
        """Displacements (len(dofs),) at solver DOFs of any rank (collective: every rank
        calls it, with its own DOFs)."""
        return linalg.values_at(self.x, self.row(np.asarray(dofs, dtype=np.int64)))

    def cell_pressure(self, vol, vol_rows, vol_weights):
        """Pressure of this rank's volumetric cells, p = -kappa b_V u / W_V (condensed;
        collective: u at the columns of b_V, from their owners)."""
        cols = np.unique(vol_rows.indices)
        compact = sp.csr_matrix((vol_rows.data, np.searchsorted(cols, vol_rows.indices), vol_rows.indptr),
                                shape=(vol_rows.shape[0], len(cols)))
        return -vol.kappa * (compact @ self.displacement_at(cols)) / vol_weights

    def reactions(self, f_owned):
        """(this rank's constrained solver DOFs, R = K u - f there); f_owned (hi - lo,)
        this rank's rows of the loads."""
        r = self.K_c.createVecLeft()
        self.K_c.mult(self.x, r)
        out = r.getArray() - f_owned[self.constrained - self.lo]
        r.destroy()
        return self.constrained, out

    def _objects(self):
        return (self.A, self.K_c, self.b, self.x, self.ksp, self.near)

    def destroy(self):
        for obj in self._objects():
            if obj is not None:
                obj.destroy()


class MixedSystem(DisplacementSystem):
    """The mixed u-p system (parallel/mixed.py) of the projected formulation: law's
    shear modulus mu, the split vol (core.volumetric.VolumetricSplit), n_groups
    volumetric cells on this rank; condensed: the cell bulk modulus condensed into the
    displacement block, in shear moduli (mixed.bulk_split)."""

    def __init__(self, dim, dof_ranges, rank, vol, mu, n_groups, condensed, symmetric=False):
        super().__init__(dim, dof_ranges, rank, symmetric)
        self.vol, self.mu = vol, mu
        self.k1, self.k2 = mixed.bulk_split(vol.kappa_cells, mu, condensed)
        self.layout = mixed.MixedLayout(self.lo, self.hi - self.lo, n_groups, dim)
        self.schur = self.is_u = self.is_p = None
        self.weights = None

    def condensed_bulk(self, vol):
        """Only kappa_1 is condensed; kappa_2 stays in the pressure block."""
        return self.k1

    def row(self, dofs):
        return self.layout.u_index(dofs)

    def assemble(self, owned_rows, vol_rows=None, vol_weights=None):
        """Create the matrix from this rank's rows (core.rowsum.OwnedRows), volumetric
        rows b (n_groups, ndof) and cell weights W (n_groups,); again: refill its values."""
        dev = linalg.owned_csr(owned_rows, self.dof_ranges)
        csr = mixed.local_rows(self.layout, dev, vol_rows, vol_weights, self.k2)
        del dev
        if self.A is None:
            self.A = linalg.matrix_from_csr(csr, self.layout.n_total, bsize=1)
            linalg.mark_symmetric(self.A, self.symmetric)  # fieldsplit passes it to the u block
        else:
            linalg.refill_from_csr(self.A, csr)
        self.weights = vol_weights
        return linalg.matrix_info(self.A)

    def fix_pattern(self, owned_rows, vol_rows):
        """Create the matrix from structural rows (every entry a later refill can have)."""
        self.assemble(owned_rows, vol_rows, np.ones(vol_rows.shape[0]))
        self.A.zeroEntries()

    def _rhs(self, f_owned):
        return linalg.vector_from_owned(self.A, np.concatenate([f_owned, np.zeros(self.layout.n_p)]), bsize=1)

    def make_solver(self, rigid_body_modes, ksp=None, setup=True):
        if self.ksp is None:
            self.is_u, self.is_p, self.near = mixed.field_splits(self.layout, rigid_body_modes)
            k_points = self.vol.kappa - self.vol.kappa_cells  # also stiffens the displacement block
            self.schur = mixed.schur_preconditioner(self.layout, self.weights, (self.k1 + k_points, self.k2), self.mu)
            self.ksp = solver.make_ksp(self.A, None, splits=[("u", self.is_u), ("p", self.is_p)], schur=self.schur,
                                       ksp=ksp)
        if setup:
            solver.setup(self.ksp)
        return self.ksp

    def displacement(self):
        u_local, _ = mixed.split_solution(self.layout, self.x)
        return np.concatenate(allgather(u_local)).reshape(-1, self.dim)

    def owned_displacement(self):
        return mixed.split_solution(self.layout, self.x)[0].reshape(-1, self.dim)

    def cell_pressure(self, vol, vol_rows, vol_weights):
        """p = -(kappa / kappa_2) q from the solved pressure unknowns q."""
        _, q_local = mixed.split_solution(self.layout, self.x)
        return -(vol.kappa / self.k2) * q_local

    def _objects(self):
        return super()._objects() + (self.schur, self.is_u, self.is_p)
