"""Load steps of a finite-strain problem (parallel.newton): predictor, SNES solve with
the contact's augmented-Lagrangian loop, cut-back and step growth.

Each load step t_k starts from a predictor: one linear solve with the tangent at
the last converged state and the increment of the prescribed values imposed
(so that no point starts inverted), then SNES newtonls (line search l2) to
rtol (relative to the step's first residual) or atol (relative to the norm of the
internal force with the reactions: the force scale of the step), each linear solve
to [nonlinear] linear_rtol (inexact Newton: 1e-5 halves the time of a step against
1e-10 with the same Newton iterations, see benchmarks/newton_options.sh).  A step
that fails is cut back (halved) up to max_cutbacks times.
"""

import time

import numpy as np

from .. import errors
from .comm import COMM
from .newton import reason_name
from .petsc import init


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
