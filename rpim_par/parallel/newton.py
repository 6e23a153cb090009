"""Newton's method for finite strain through PETSc SNES (load steps: parallel.load_steps).

The unknowns are those of the run's linear system (parallel.systems): the owned
displacement DOFs, and with the mixed formulation also the owned cell pressures
q_V, with the residual

    R_u = f_int(u, q) - t f_ext,      R_q = W_V (theta_V - 1) - W_V q_V / kappa_2,

(core.finite_strain; q_V = kappa_2 (theta_V - 1) at convergence, the condensed
solution) and the Jacobian refilled into the system's matrix, so that each Newton
step is solved by the same KSP and preconditioner as the linear problem (CG + GAMG,
or FGMRES + fieldsplit).  Prescribed DOFs: the residual row s (u_c - t u_c_bar), the
Jacobian row and column zeroed with s on the diagonal (s: the mean diagonal of the
displacement rows).
"""

import numpy as np

from mpi4py import MPI

from .. import errors
from ..core import finite_strain
from ..core.contact import ContactState
from . import linalg, solver
from .comm import COMM
from .options import PREFIX
from .petsc import init


class FiniteStrainProblem:
    """One finite-strain problem on `system` (a DisplacementSystem or MixedSystem):
    disc, chunks (displacement-gradient operators of this rank's units), the law,
    groups (core rank_integration.VolumetricGroups or None) with the cell bulk
    modulus of vol (core.volumetric.VolumetricSplit, or None) condensed into the
    matrix, f_ext (hi - lo,) this rank's rows of the load at t = 1, this rank's
    constrained solver DOFs and their values at t = 1."""

    def __init__(self, system, disc, chunks, law, groups, vol, f_ext, constrained, values):
        self.system, self.disc, self.chunks, self.law = system, disc, chunks, law
        self.groups = groups
        self.mixed = hasattr(system, "layout")
        self.condense = system.condensed_bulk(vol) if groups is not None else 0.0
        self.f_ext = f_ext
        self.constrained = np.asarray(constrained, dtype=np.int64)
        self.values = np.asarray(values, dtype=float)
        self.t = 0.0
        self.scale = 1.0
        self.rows = (system.lo, system.hi)
        self.residual_evaluations = 0
        self.linear_iterations = 0
        self.atol = 1e-10  # SNES atol relative to the force scale of each step (make_snes sets it)
        self.contact = None  # core.contact.SideWallContact of this rank's owned candidates, with their DOFs
        self.augmentations, self.gap = 0, 0.0  # of the last step's contact solve (progress output)
        self._extra_dofs = []  # more solver DOFs whose displacements split fetches (need_displacements)
        self._fetch = None  # (the DOFs split fills, their linalg.GhostValues), made at the first split

    def add_contact(self, contact, dofs):
        """Side-wall contact (core.contact.SideWallContact, augmented Lagrangian) of owned
        candidate nodes whose solver DOFs (u_r, u_z) are dofs (n, 2)."""
        self.contact = (contact, np.asarray(dofs, dtype=np.int64))
        self.contact_fixed = ContactState.empty(len(dofs))

    @property
    def penalty(self):
        return self.contact is not None

    def contact_enter(self, X):
        """Activate the candidates inside the punch at X (a predicted state; multipliers kept)."""
        contact, dofs = self.contact
        u, _ = self.split(X)
        self.contact_fixed = contact.enter(u[dofs], self.t, self.contact_fixed)

    def contact_update(self, X):
        """Uzawa update of the multipliers and the active set at X (a converged solve with
        the set fixed); returns (changed: the active set changed on some rank, the largest
        gap |d| of the nodes that were active in that solve: inside or held outside)."""
        contact, dofs = self.contact
        u, _ = self.split(X)
        was = self.contact_fixed.active
        new = contact.update(u[dofs], self.t, self.contact_fixed)
        changed = bool(np.any(new.active != was))
        self.contact_fixed = new
        gap = np.where(was & new.active, np.abs(contact.closest(u[dofs], self.t)[0]), 0.0)
        return (bool(COMM.allreduce(changed, op=MPI.LOR)),
                float(COMM.allreduce(float(gap.max(initial=0.0)), op=MPI.MAX)))

    def contact_report(self, X):
        """{active, radial_force, axial_force, penetration} of the contact at X (after
        contact_update), summed over ranks: the force of the last solve, lambda + k d,
        which is the updated multiplier times the normal."""
        contact, dofs = self.contact
        u, _ = self.split(X)
        depth, normal, _ = contact.closest(u[dofs], self.t)
        active = self.contact_fixed.active
        force = np.where(active, self.contact_fixed.lam, 0.0)[:, None] * normal
        pen = np.where(active, np.maximum(depth, 0.0), 0.0)
        return {"active": int(COMM.allreduce(int(active.sum()))),
                "radial_force": float(COMM.allreduce(float(force[:, 0].sum()))),
                "axial_force": float(COMM.allreduce(float(force[:, 1].sum()))),
                "penetration": float(COMM.allreduce(float(pen.max(initial=0.0)), op=MPI.MAX))}

    # -- state ---------------------------------------------------------------
    def need_displacements(self, dofs):
        """Let split also fetch the displacements at these solver DOFs (any rank's),
        e.g. those of the owned nodes' supports (every rank calls it, or none)."""
        self._extra_dofs.append(np.asarray(dofs, dtype=np.int64).ravel())
        if self._fetch is not None:  # made before: made again at the next split
            self._fetch[1].destroy()
            self._fetch = None

    def _needed_dofs(self):
        """The solver DOFs split fills: the columns of this rank's operators, its own
        DOFs and need_displacements'."""
        cols = [ch.b.indices for ch in self.chunks] + [ch.volume_rows.indices for ch in self.chunks
                                                        if ch.volume_rows is not None]
        own = np.arange(self.system.lo, self.system.hi)
        dofs = np.unique(np.concatenate([np.asarray(c, dtype=np.int64) for c in cols] + [own] + self._extra_dofs))
        return dofs[(dofs >= 0) & (dofs < self.system.n_dofs)]

    def split(self, X):
        """(displacement (ndof,) in solver numbering, set at the DOFs this rank uses
        (_needed_dofs, fetched from their owners; zero elsewhere), this rank's q or
        None); collective."""
        if self._fetch is None:
            dofs = self._needed_dofs()
            self._fetch = (dofs, linalg.GhostValues(X, self.system.row(dofs)))
        dofs, fetch = self._fetch
        u = np.zeros(self.system.n_dofs)
        u[dofs] = fetch(X)
        arr = X.getArray(readonly=True)
        n_u = self.system.hi - self.system.lo
        return u, (np.array(arr[n_u:]) if self.mixed else None)

    def owned_displacement(self, X):
        """(hi - lo,) the displacements of this rank's own DOFs in X."""
        return np.array(X.getArray(readonly=True)[:self.system.hi - self.system.lo])

    def _vol_args(self, q):
        if self.groups is None:
            return {}
        return dict(groups=self.groups.of_unit, ngroups=len(self.groups), condense=self.condense, cell_pressure=q)

    def _evaluate(self, X, tangent):
        u, q = self.split(X)
        return finite_strain.tangent_and_residual(self.disc, self.chunks, self.law, u, self.rows,
                                                  tangent=tangent, **self._vol_args(q)), u, q

    def internal_residual(self, X, out):
        """out = [f_int - t f_ext (assembled over ranks); R_q] without the prescribed rows;
        returns the volumetric data of the evaluation."""
        PETSc = init()
        (_, f, vol), u, q = self._evaluate(X, tangent=False)
        self.residual_evaluations += 1
        f = f.copy()
        if self.penalty:  # the punch's force is external: R -= f_contact (active set held fixed)
            contact, dofs = self.contact
            force, _ = contact.fixed_set_force(u[dofs], self.t, self.contact_fixed)
            np.subtract.at(f, dofs.ravel(), force.ravel())
        f[self.system.lo:self.system.hi] -= self.t * self.f_ext
        touched = np.flatnonzero(f)
        out.zeroEntries()
        out.setValues(self.system.row(touched).astype(PETSc.IntType), f[touched], addv=PETSc.InsertMode.ADD_VALUES)
        out.assemblyBegin()
        out.assemblyEnd()
        if self.mixed:
            arr = out.getArray()
            W = vol["weights"]
            arr[self.system.hi - self.system.lo:] = W * (vol["theta"] - 1.0) - W * q / self.system.k2
        return vol

    def residual(self, snes, X, out):
        """SNES function: the internal residual with the prescribed rows s (u_c - t u_c_bar)."""
        self.internal_residual(X, out)
        arr = out.getArray()
        local = self.system.row(self.constrained) - self.system.A.getOwnershipRange()[0]
        arr[local] = self.scale * (X.getArray(readonly=True)[local] - self.t * self.values)

    def assemble_jacobian(self, X):
        """Refill the system's matrix with the tangent at X (no prescribed rows yet)."""
        (rows, _, vol), u, _ = self._evaluate(X, tangent=True)
        if self.penalty:  # -dforce/du in each active candidate's (u_r, u_z) block
            contact, dofs = self.contact
            _, derivative = contact.fixed_set_force(u[dofs], self.t, self.contact_fixed)
            active = self.contact_fixed.active
            block = dofs[active]
            rows.add(np.repeat(block, 2, axis=1).ravel(), np.tile(block, (1, 2)).ravel(), -derivative[active].ravel())
        if vol is None:
            self.system.assemble(rows)
        else:
            self.system.assemble(rows, vol["rows"], vol["weights"])

    def jacobian(self, snes, X, J, P):
        """SNES Jacobian: the tangent, prescribed rows and columns zeroed, s on the diagonal."""
        self.assemble_jacobian(X)
        self.system.A.zeroRowsColumns(self.system.row(self.constrained).astype(init().IntType), diag=self.scale)

    # -- steps ---------------------------------------------------------------
    def predictor(self, X, t_new, ksp):
        """X <- X + the linear increment to t_new with the tangent at X (prescribed
        increments imposed exactly); returns False if the solve fails or leaves non-finite values."""
        PETSc = init()
        A = self.system.A
        self.assemble_jacobian(X)
        b = A.createVecLeft()
        self.t = t_new
        self.internal_residual(X, b)
        b.scale(-1.0)
        dx = A.createVecRight()
        dx.set(0.0)
        local = self.system.row(self.constrained) - A.getOwnershipRange()[0]
        dx.getArray()[local] = t_new * self.values - X.getArray(readonly=True)[local]
        A.zeroRowsColumns(self.system.row(self.constrained).astype(PETSc.IntType), diag=self.scale, x=dx, b=b)
        try:
            ksp.solve(b, dx)
        except PETSc.Error:
            return False
        self.linear_iterations += ksp.getIterationNumber()
        ok = ksp.getConvergedReason() > 0 and np.isfinite(dx.norm())
        if ok:
            X.axpy(1.0, dx)
        b.destroy()
        dx.destroy()
        return bool(COMM.allreduce(ok, op=MPI.LAND))

    def set_up(self):
        """Create the matrix with the structural pattern and fix the Dirichlet scale
        from the tangent at u = 0; returns the unknowns X = 0."""
        rows, g_rows = finite_strain.structural_rows(self.disc, self.chunks, self.rows,
                                                     *(() if self.groups is None else
                                                       (self.groups.of_unit, len(self.groups))))
        self.system.fix_pattern(rows, g_rows)
        X = self.system.A.createVecRight()
        X.set(0.0)
        self.assemble_jacobian(X)
        diag = self.system.A.getDiagonal()  # its displacement rows (the mixed form's pressure rows are negative)
        u_diag = diag.getArray(readonly=True)[:self.system.hi - self.system.lo]
        self.scale = COMM.allreduce(float(u_diag.sum())) / max(COMM.allreduce(len(u_diag)), 1)
        diag.destroy()
        return X


def make_snes(problem, spec, rigid_body_modes):
    """SNES newtonls on the problem's system (after problem.set_up),
    its KSP configured as the system's linear solver (near-nullspace, fieldsplit);
    spec: io.case_spec.NonlinearSpec."""
    PETSc = init()
    system = problem.system
    snes = PETSc.SNES().create(comm=COMM)
    snes.setOptionsPrefix(PREFIX)
    F = system.A.createVecLeft()
    snes.setFunction(problem.residual, F)
    snes.setJacobian(problem.jacobian, system.A, system.A)
    snes.setType(PETSc.SNES.Type.NEWTONLS)
    snes.getLineSearch().setType(spec.line_search)
    snes.setTolerances(rtol=spec.rtol, atol=spec.atol, stol=spec.stol, max_it=spec.max_it)
    problem.atol = spec.atol  # relative: each step's atol is this times its force scale (_predict)
    snes.setConvergenceHistory(length=spec.max_it + 1, reset=True)
    system.make_solver(rigid_body_modes, ksp=snes.getKSP(), setup=False)
    try:
        snes.setFromOptions()
    except PETSc.Error as e:
        raise errors.SolverError(f"PETSc could not read the SNES options ({solver._petsc_line(e)})") from None
    if not solver.from_command_line(PREFIX + "ksp_rtol"):
        snes.getKSP().setTolerances(rtol=spec.linear_rtol)  # inexact Newton
    return snes, F


def reason_name(reason):
    """Name of a SNES converged-reason value."""
    return solver.reason_name(reason, init().SNES.ConvergedReason)
