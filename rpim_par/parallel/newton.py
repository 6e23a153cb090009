"""Newton's method for finite strain through PETSc SNES, with load stepping.

The unknowns are those of the run's linear system (parallel.systems): the owned
displacement DOFs, and with the mixed formulation also the owned cell pressures
q_V, with the residual

    R_u = f_int(u, q) - t f_ext,      R_q = W_V (theta_V - 1) - W_V q_V / kappa_2,

(core.finite_strain; q_V = kappa_2 (theta_V - 1) at convergence, the condensed
solution) and the Jacobian refilled into the system's matrix, so that each Newton
step is solved by the same KSP and preconditioner as the linear problem (CG + GAMG,
or FGMRES + fieldsplit).  Prescribed DOFs: the residual row s (u_c - t u_c_bar), the
Jacobian row and column zeroed with s on the diagonal (s: the mean diagonal).

Each load step t_k starts from a predictor: one linear solve with the tangent at
the last converged state and the increment of the prescribed values imposed
(so that no point starts inverted), then SNES newtonls (line search l2) to
rtol (relative to the step's first residual) or atol (relative to the norm of the
internal force with the reactions: the force scale of the step), each linear solve to [nonlinear] linear_rtol (inexact Newton: 1e-5 halves
the time of a step against 1e-10 with the same Newton iterations, see
benchmarks/newton_options.sh).  A step that fails is cut back (halved) up to
max_cutbacks times.
"""

import time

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


def _predict(problem, snes, X, X_old, t, t_old, t_new):
    """X <- the better (smaller residual at t_new) of the tangent predictor and, after
    two converged states, the secant extrapolation X + (t_new - t) / (t - t_old) (X - X_old).
    Returns False if neither is usable."""
    F = X.duplicate()
    candidates = []
    if X_old is not None:
        secant = X.duplicate()
        X.copy(secant)
        ratio = (t_new - t) / (t - t_old)
        secant.axpy(ratio, X)
        secant.axpy(-ratio, X_old)
        candidates.append(secant)
    tangent = X.duplicate()
    X.copy(tangent)
    if problem.predictor(tangent, t_new, snes.getKSP()):
        candidates.append(tangent)
    problem.t = t_new
    best, best_norm = None, np.inf
    for c in candidates:
        problem.residual(snes, c, F)
        norm = F.norm()
        if np.isfinite(norm) and norm < best_norm:
            best, best_norm = c, norm
    if best is not None:
        best.copy(X)
        problem.internal_residual(X, F)  # with the reactions: the force scale of the step
        rtol, _, stol, max_it = snes.getTolerances()
        snes.setTolerances(rtol=rtol, atol=problem.atol * F.norm(), stol=stol, max_it=max_it)
    for v in candidates + [F, tangent]:
        v.destroy()
    return best is not None


AUGMENTATIONS = 12  # Uzawa updates of the contact multipliers per load step at most


def _solve_step(problem, snes, X):
    """SNES on one load step; with contact, repeated with updated multipliers and active
    set (augmented Lagrangian) until the active set holds and every active node is within
    1e-4 of the punch radius of the surface (neither inside nor held outside).
    Returns (ok, reason, Newton iterations, norm, history)."""
    PETSc = init()
    its_total, norms = 0, []
    if problem.contact is not None:
        problem.contact_enter(X)  # the active set of the predicted state
        problem.augmentations = 0
    for _ in range(AUGMENTATIONS if problem.contact is not None else 1):
        try:
            snes.solve(None, X)
        except PETSc.Error:
            return False, None, its_total, float("nan"), norms
        reason, norm = snes.getConvergedReason(), snes.getFunctionNorm()
        its_total += snes.getIterationNumber()
        norms += [float(r) for r in snes.getConvergenceHistory()[0]]
        problem.linear_iterations += snes.getLinearSolveIterations()
        if reason <= 0:
            return False, reason, its_total, norm, norms
        if problem.contact is None:
            return True, reason, its_total, norm, norms
        changed, gap = problem.contact_update(X)
        problem.augmentations += 1
        problem.gap = gap
        if not changed and gap < 1e-4 * problem.contact[0].radius:
            return True, reason, its_total, norm, norms
    return False, reason, its_total, norm, norms


def step_after_success(t, dt, nominal):
    """The load step after a converged step to t with step dt: doubled (at most to the
    nominal step) once t lies on the doubled step's grid, else unchanged, so that a
    cut-back run returns to the nominal steps and to their grid."""
    half = t / (2.0 * dt)
    if dt < nominal and abs(half - round(half)) < 1e-9:
        return min(nominal, 2.0 * dt)
    return dt


def solve_steps(problem, snes, X, spec, on_step, say=lambda msg: None):
    """Load steps t = 1/steps, 2/steps, ... 1 with cut-backs (a failed step is halved; the
    step doubles again, up to 1/steps, once t is back on the doubled step's grid, so
    the 1/steps grid is kept); on_step(t, X, info) after each converged step.  Raises
    SolverError (exit 4) naming the step and the residual when a step cannot be rescued."""
    dt = 1.0 / spec.steps
    t, t_old, step, history = 0.0, None, 0, []
    X_prev = X.duplicate()
    X_old = None
    while t < 1.0 - 1e-12:
        t_new = min(1.0, t + dt)
        X.copy(X_prev)
        t0 = time.perf_counter()
        ok = _predict(problem, snes, X, X_old, t, t_old, t_new)
        reason, its, norm = None, 0, float("nan")
        if ok:
            saved = problem.contact_fixed if problem.contact is not None else None
            ok, reason, its, norm, norms = _solve_step(problem, snes, X)
            if not ok and saved is not None:
                problem.contact_fixed = saved
        if not ok:
            X_prev.copy(X)
            dt *= 0.5
            if dt < 1.0 / spec.steps / 2 ** spec.max_cutbacks:
                for v in (X_prev, X_old):
                    if v is not None:
                        v.destroy()
                what = "its predictor failed" if reason is None else f"SNES {reason_name(reason)} after {its} " \
                    f"Newton iterations, residual norm {norm:.3e}"
                raise errors.SolverError(
                    f"load step {step + 1} (t = {t_new:.4g} of the prescribed load) did not converge after "
                    f"{spec.max_cutbacks} cut-backs: {what}; try more [nonlinear] steps")
            say(f"  step {step + 1} to t = {t_new:.4g} failed ({'predictor' if reason is None else reason_name(reason)})"
                f": cut back to dt = {dt:.4g}")
            continue
        step += 1
        dt = step_after_success(t_new, dt, 1.0 / spec.steps)
        if X_old is None:
            X_old = X.duplicate()
        X_prev.copy(X_old)
        t_old, t = t, t_new
        info = {"step": step, "t": t, "newton_iterations": its, "residual_norm": norm,
                "residual_history": norms, "reason": reason_name(reason), "seconds": time.perf_counter() - t0}
        history.append(info)
        on_step(t, X, info)
        contact = "" if problem.contact is None else \
            f", contact: {int(COMM.allreduce(int(problem.contact_fixed.active.sum())))} nodes, " \
            f"{problem.augmentations} multiplier updates, gap {problem.gap:.1e}"
        say(f"  step {step}: t = {t:.4g}, Newton {its}, |R| = {norm:.3e}{contact}, {info['seconds']:.1f} s")
    for v in (X_prev, X_old):
        if v is not None:
            v.destroy()
    return history
