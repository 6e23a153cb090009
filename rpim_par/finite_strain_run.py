"""A finite-strain run (a [material] law = "neo_hookean" case): the same problem,
discretisation, integration and linear system as a linear run (driver.py), then
cached displacement-gradient operators, load steps with Newton (parallel.newton),
reactions and nodal Cauchy stresses per step, and the output of every step.
"""

import numpy as np

from .core import assembly, finite_strain, materials
from .core.contact import SideWallContact
from .core.hyperelastic import NeoHookean, voigt_stress
from .core.volumetric import nearest_cells_average
from . import errors
from . import result_files
from .nodal_fields import NodalFields
from .parallel import comm, halo, linalg, load_steps, metrics, newton
from .problem import owned_loads
from .rank_nodes import gathered_sets


class StepRecorder:
    """Per converged step: the load factor, the reactions of every constrained set and
    the nodal fields (NodalFields, each rank holding a range of the case order, in
    self.fields); on_step is the callback of load_steps.solve_steps."""

    def __init__(self, case, problem, disc, mine, nl, groups, reactions_of, unit_centres):
        self.case, self.problem, self.disc, self.mine, self.nl = case, problem, disc, mine, nl
        self.unit_centres = unit_centres  # (nunits, dim): where this rank's integration units are
        self.groups, self.reactions_of = groups, reactions_of
        self.coordinates = NodalFields.in_case_order(mine.ids, {"coordinates": mine.points})  # shared by the steps
        self.sup = disc.find(mine.points)
        self.sf = disc.shape_functions(mine.points, self.sup)
        nl.need_displacements(problem.kin.dofs(disc.order[self.sup.index[self.sup.index >= 0]]))
        self.iso = NeoHookean(problem.kin, problem.law.E, problem.law.nu, kappa_points=0.0)
        self.steps, self.fields = [], []

    def on_step(self, t, X, info):
        u_solver, q = self.nl.split(X)  # set at the DOFs of this rank's supports
        u = u_solver.reshape(-1, self.problem.dim)[self.disc.order]  # the discretisation's nodes
        dim = self.problem.dim
        stress, inverted = self._stress(u, u_solver, q)
        fields = NodalFields.in_case_order(self.mine.ids, {
            "displacement": self.nl.owned_displacement(X).reshape(-1, dim), "stress": stress,
            "von_mises": materials.von_mises(self.problem.kin.stored_stress, stress)})
        step = dict(info, reactions=self.reactions_of(X), inverted_nodes=int(comm.sum_over_ranks(inverted)))
        if self.nl.contact is not None:  # active candidates, total forces on them, largest penetration
            step["contact"] = self.nl.contact_report(X)
        self.steps.append(step)
        self.fields.append(self.coordinates.with_rows(fields))

    def _stress(self, u, u_solver, q):
        """(stored Cauchy stress components at the owned nodes, the number of them whose
        nodal F has det F <= 0): from the nodal F, or at those nodes from the
        inverse-distance average of the F of the 4 nearest integration units (which
        the Newton solve keeps at det F > 0; collective); in the projected
        formulation the pressure from the volumetric cells (kappa (theta - 1) at
        convergence), interpolated to the nodes."""
        kin, law = self.problem.kin, self.problem.law
        x = self.mine.points
        F = finite_strain.nodal_deformation(kin, self.sf.grad, self.sf.phi, self.sup.index, u, x[:, 0])
        bad = ~(np.linalg.det(F) > 0)
        inverted = int(np.count_nonzero(bad))
        if comm.sum_over_ranks(inverted):
            F[bad] = self._from_units(u_solver, x[bad])
        if self.groups is None:
            return voigt_stress(kin, law.cauchy(F, law.evaluate(F)[0])), inverted
        theta, _, _ = finite_strain.cell_dilatation(kin, self.nl.chunks, u_solver, self.groups.of_unit, len(self.groups))
        p_cells = law.kappa_points * (theta - 1.0) + self.nl.condense * (theta - 1.0) + (0.0 if q is None else q)
        p_nodes = nearest_cells_average(x, *halo.nearby_cells(self.groups.centres, p_cells, x, 4))
        sigma = self.iso.cauchy(F, self.iso.evaluate(F)[0]) + p_nodes[:, None, None] * np.eye(3)
        return voigt_stress(kin, sigma), inverted

    def _from_units(self, u_solver, points):
        """F (npoints, 3, 3) at points: the inverse-distance average of the F of the 4
        nearest integration units of any rank (collective)."""
        u1 = np.append(u_solver, 0.0)
        F_units = np.empty((len(self.unit_centres), 3, 3))
        for ch in self.nl.chunks:
            F_units[ch.units] = finite_strain.deformation(self.problem.kin, ch, u1)
        centres, values = halo.nearby_cells(self.unit_centres, F_units.reshape(-1, 9), points, 4)
        return nearest_cells_average(points, centres, values, 4).reshape(-1, 3, 3)


def _add_contact(case, problem, mine, nl):
    """The side-wall contact of this rank's owned candidate nodes (RankNodes `mine`);
    the penalty in units of the mean diagonal of the tangent at u = 0 (nl.scale)."""
    spec = case.contact
    at = mine.sets[spec.set]
    contact = SideWallContact(mine.ids[at], mine.points[at], spec.radius, spec.face_y, spec.travel,
                              spec.penalty * nl.scale, spec.edge_radius)
    nl.add_contact(contact, problem.kin.dofs(mine.first + at))


def run(case, problem, disc, mine, integration, groups, system, timings, say, output_dir, reactions_from,
        gather_fields):
    """The finite-strain part of driver.run from the system on (mine: the rank's
    RankNodes); returns the results dict (gather_fields: as driver.run's, for every
    step)."""
    with comm.Stage("shape_functions", timings):
        chunks = assembly.cache_chunks(disc, integration, events=comm.event, gradient=True,
                                       volume_rows=groups is not None)
    say(f"cached gradient operators: {comm.sum_over_ranks(assembly.chunk_bytes(chunks)) / 2**20:.1f} MiB")
    with comm.Stage("boundary_conditions", timings):
        f_ext = owned_loads(case, disc, integration, problem.exact, system.dof_ranges)
        c_dofs, c_vals = mine.constrained
        nl = newton.FiniteStrainProblem(system, disc, chunks, problem.law, groups, problem.vol, f_ext, c_dofs, c_vals)
    with comm.Stage("solver_setup", timings):
        X = nl.set_up()
        if case.contact is not None:
            _add_contact(case, problem, mine, nl)
        snes, F = newton.make_snes(nl, case.nonlinear, lambda like: linalg.rigid_body_modes(like, mine.points))
    minfo = linalg.matrix_info(system.A)
    say(f"{integration.label}: {comm.sum_over_ranks(len(integration))}  matrix nonzeros: {minfo['nonzeros']}")

    def reactions_of(X):
        R = system.A.createVecLeft()
        nl.internal_residual(X, R)
        local = system.row(nl.constrained) - system.A.getOwnershipRange()[0]
        vals = R.getArray()[local].copy()
        R.destroy()
        return reactions_from(nl.constrained, vals)

    recorder = StepRecorder(case, problem, disc, mine, nl, groups, reactions_of, integration.locations)
    failure = None
    try:
        with comm.Stage("solve", timings):
            history = load_steps.solve_steps(nl, snes, X, case.nonlinear, recorder.on_step, say)
    except errors.SolverError as e:  # keep the converged steps (marked incomplete), then fail
        if not recorder.steps:
            raise
        failure, history = e, recorder.steps
        say(f"writing the {len(recorder.steps)} converged steps (incomplete: {e})")
    results = _results(case, problem, mine, integration, minfo, nl, snes, history, recorder.steps, timings)
    results["incomplete"] = None if failure is None else str(failure)
    with comm.Stage("output", timings):
        results["files"] = result_files.write(case, results, recorder.fields[-1], steps=recorder.fields,
                                              output_dir=output_dir)
    if gather_fields:
        for step, fields in zip(recorder.steps, recorder.fields):
            step["fields"] = fields.gathered()
        results["fields"] = recorder.steps[-1]["fields"]
    results.update(metrics.memory_figures())
    if failure is not None:
        raise failure
    for obj in (snes, F, X):
        obj.destroy()
    system.destroy()
    return results


def _results(case, problem, mine, integration, minfo, nl, snes, history, steps, timings):
    """The results dict of a finite-strain run (the sets on rank 0; collective)."""
    last = steps[-1]
    return {
        "case": case.name, "n_nodes": mine.total, "n_dofs": problem.dim * mine.total,
        "n_ranks": comm.size(), "n_quadrature_points": int(comm.sum_over_ranks(len(integration))),
        "integration": integration.scheme, "nonzeros": minfo["nonzeros"], "mallocs": minfo["mallocs"],
        "iterations": int(nl.linear_iterations), "newton_iterations": int(sum(h["newton_iterations"] for h in history)),
        "residual_norm": float(last["residual_norm"]), "converged_reason": last["reason"],
        "ksp_type": snes.getKSP().getType(), "pc_type": snes.getKSP().getPC().getType(),
        "reactions": last["reactions"], "timings": timings, "rtol": float(case.nonlinear.rtol),
        "formulation": case.formulation.type, "law": case.material.law, "sets": gathered_sets(mine),
        "stress_components": problem.kin.stored_stress, "steps": steps,
        "inverted_nodes": last["inverted_nodes"],
    }
