"""One case, start to end, as named steps around a few objects:

    problem      = rank_problem(case)              law, BCs, this rank's share of the nodes (rpim_par.problem)
    disc         = Discretisation(...)             supports, basis, partition (core)
    integration  = rank_integration(...)           Gauss points or smoothing cells of this rank
    rows         = assembly.stiffness_rows(...)    B^T C B of this rank's chunks (core.assembly)
    system       = DisplacementSystem | MixedSystem   PETSc matrix, BCs, KSP (parallel.systems)

Every step runs inside a collective `Stage`, which times it, shows it in PETSc's
-log_view, and turns an error on any rank into the same error on every rank.
"""

import dataclasses
import functools

import numpy as np

from .case_nodes import check_distinct
from .core import assembly, materials, volumetric
from .core.discretisation import Discretisation
from .core.node_tree import NodeTree
from .core.partition import make_partition
from .core.rbf import make_basis
from .core.shape import interpolate
from .core.support import find_supports, tie_order
from . import finite_strain_run
from .ghost_layer import CoveredTree, held_nodes, initial_rings
from . import result_files
from .nodal_fields import NodalFields
from .parallel import comm, halo, linalg, metrics
from .parallel.hilbert_sort import hilbert_partition
from .parallel.systems import DisplacementSystem, MixedSystem
from .problem import owned_loads, rank_problem
from .rank_integration import rank_integration
from .rank_nodes import gathered_sets, rank_nodes
from .support_nodes import support_nodes


def _finder(case, tree):
    """find(points) -> the supports of points by the case's rule, on `tree`."""
    rp = case.rpim
    keys = functools.cache(lambda: tie_order(tree.data))  # 8 B per node, once, when first searched

    def find(points):
        """Supports of `points` by the case's rule."""
        return find_supports(tree, points, rp.support, rp.n_support, rp.alpha_s, keys())

    return find


def discretisation(case, problem, nranks):
    """(Discretisation, Partition) of the problem's nodes over nranks."""
    rp = case.rpim
    tree = NodeTree(problem.nodes)
    part = make_partition(problem.nodes, nranks)
    basis = make_basis(rp.basis, alpha_c=rp.alpha_c, q=rp.q, eta=rp.eta)
    return Discretisation(problem.nodes, part.order, problem.kin, basis, rp.polynomial, _finder(case, tree), tree), part


def restricted(case, disc, ids):
    """disc on its nodes `ids` (sorted positions) only, with a k-d tree over them:
    the same supports wherever they lie within those nodes (support_nodes)."""
    tree = NodeTree(disc.nodes[ids])
    case_ids = ids if disc.ids is None else disc.ids[ids]
    total = len(disc.nodes) if disc.total_nodes is None else disc.total_nodes
    return dataclasses.replace(disc, nodes=tree.data, order=disc.order[ids], find=_finder(case, tree), tree=tree,
                               ids=case_ids, total_nodes=total)


def rank_discretisation(case, disc, integration, points, owned):
    """This rank's discretisation: the nodes its supports can reach (support_nodes;
    `points` a list: its owned nodes and, on rank 0, the probes; owned their
    positions), their tree; the tree over all nodes is freed with `disc` (kept when it
    is the tree over the support nodes: one rank, small cases)."""
    ids = support_nodes(case, disc, integration, points, owned)
    return disc if len(ids) == len(disc.nodes) else restricted(case, disc, ids)


def evaluated_nodes(case, owned_points, rank):
    """[points (n, dim), ...] outside the integration where this rank evaluates shape
    functions: its owned nodes owned_points (stress recovery), on rank 0 also the
    probes (apart: a block of support_nodes mixing both would span the body)."""
    if rank == 0 and case.output.probes:
        return [owned_points, np.asarray(case.output.probes, dtype=float)]
    return [owned_points]


def linear_system(problem, ranges, rank, groups, formulation):
    """The solve step: the mixed u-p system (the case's `formulation`) or the
    displacement-only one; ranges the partition's solver-index offsets."""
    dof_ranges = problem.dim * ranges
    symmetric = not problem.finite_strain  # a linear law's matrices are symmetric by construction
    if problem.mixed:
        return MixedSystem(problem.dim, dof_ranges, rank, problem.vol, problem.law.shear_modulus, len(groups),
                           formulation.condensed_bulk, symmetric)
    return DisplacementSystem(problem.dim, dof_ranges, rank, symmetric)


def stiffness(problem, disc, integration, groups, system, dof_rows, timings):
    """This rank's stiffness rows (and volumetric rows and weights of the projected
    formulation), streamed over the integration's chunks; timings of the shape
    functions and the local matrices (max over ranks) go into `timings`."""
    vol_args = {}
    if problem.vol is not None:
        vol_args = dict(vol=problem.vol, groups=groups.of_unit, ngroups=len(groups),
                        condense=system.condensed_bulk(problem.vol))
    tangent = problem.law.evaluate(np.zeros((0, problem.kin.n_strain)))[1]  # linear: one D everywhere
    with comm.Stage("shape_functions", timings):
        chunks = integration.chunks(disc, volume_rows=problem.vol is not None, events=comm.event, cell_blocks=True)
        rows, stats, (vol_rows, vol_weights) = assembly.stiffness_rows(
            disc, chunks, tangent, dof_rows, events=comm.event, **vol_args)
    # the chunked kernel interleaves both; report their shares (max over ranks)
    timings["shape_functions"] = comm.max_over_ranks(stats["shape_functions"])
    timings["local_matrices"] = comm.max_over_ranks(stats["assembly"])
    return rows, vol_rows, vol_weights, comm.sum_over_ranks(stats["evaluations"])


# Nodes per block of the stress recovery: bounds its supports and shape functions
# (~0.2 kB per node in 2D) instead of holding them for all of a rank's nodes at once
# (measured, indentation_1000k, 2 ranks: the recovery raised the peak by 250-300 MB).
RECOVERY_BLOCK = 1 << 16


def nodal_strain(kin, disc, points, system):
    """Voigt strain (len(points), n_strain) at nodes `points` (n, dim), from the
    displacements of their supports' nodes only, fetched from their owners
    (system.displacement_at; collective), RECOVERY_BLOCK nodes at a time."""
    blocks = [points[start:start + RECOVERY_BLOCK] for start in range(0, len(points), RECOVERY_BLOCK)]
    supports = [disc.find(x) for x in blocks]
    held = np.zeros(len(disc.nodes), dtype=bool)  # a mask, not np.unique and searchsorted: 0.8 s at 10^6 nodes
    for sup in supports:
        held[sup.index[sup.index >= 0]] = True
    needed, position = np.flatnonzero(held), np.cumsum(held) - 1  # position[i]: i's row in needed
    dofs = (kin.dim * disc.order[needed])[:, None] + np.arange(kin.dim)
    u_needed = system.displacement_at(dofs.ravel()).reshape(-1, kin.dim)
    eps = np.empty((len(points), kin.n_strain))
    start = 0
    for x, sup in zip(blocks, supports):
        sf = disc.shape_functions(x, sup)
        local = np.where(sup.index >= 0, position[sup.index], -1)
        eps[start:start + len(x)] = kin.strain(sf.grad, local, u_needed, sf.phi, x[:, 0])
        start += len(x)
    return eps


def recover_stress(problem, disc, points, system, groups, vol_rows, vol_weights):
    """Stored stress (len(points), k) at the owned nodes `points` from the nodal
    strain; in the projected formulation the pressure comes from the volumetric cells,
    interpolated to the nodes (from the cells near the owned nodes only:
    parallel.halo).  Returns (stress, NodalFields of the cells' centres and
    pressures in rank order, or None)."""
    law = problem.law
    eps = nodal_strain(problem.kin, disc, points, system)
    if problem.vol is None:
        return law.stored_stress(law.evaluate(eps)[0]), None
    p_cells = system.cell_pressure(problem.vol, vol_rows, vol_weights)
    p_nodes = volumetric.nearest_cells_average(points, *halo.nearby_cells(groups.centres, p_cells, points, 4))
    cells = NodalFields.in_rank_order({"centres": groups.centres, "pressure": p_cells})
    return volumetric.recovered_stress(problem.vol, law, eps, p_nodes), cells


def run(case, output_dir=None, log=None, measure=False, gather_fields=True):
    """Run `case` (an io.case.Case) on all ranks of COMM_WORLD; returns the results
    dict on every rank.  `log(msg)` prints progress on rank 0.  measure: also time
    one MatMult and model the bytes per solver iteration (parallel.metrics).
    gather_fields: rank 0's dict also holds the whole nodal fields, gathered after
    the output (gathered_fields; the command line does not gather them)."""
    rank, nranks = comm.rank(), comm.size()
    say = (lambda msg: log(msg)) if (log is not None and rank == 0) else (lambda msg: None)
    timings = {}

    def stage(name):
        return comm.Stage(name, timings)

    with stage("nodes"):
        problem, share = rank_problem(case, rank, nranks)
        dim = problem.dim
    say(f"nodes: {share.total}  DOFs: {dim * share.total}  ranks: {nranks}")
    with stage("partition"):
        disc, mine, curve, integration, groups, n_units, layer = partitioned(case, problem, share, rank)
        del share
        system = linear_system(problem, curve.ranges, rank, groups, case.formulation)
    say(f"partition: a ghost layer of {layer['ghost_rings']} ring(s) of cells")
    if problem.finite_strain:
        return finite_strain_run.run(case, problem, disc, mine, integration, groups, system, timings,
                                     say, output_dir, lambda dofs, vals: gathered_reactions(case, mine, dofs, vals, dim),
                                     gather_fields)
    dof_rows = (dim * curve.ranges[rank], dim * curve.ranges[rank + 1])
    with stage("support_search"):  # (smoothing cells search per chunk, inside the kernel)
        integration.prepare(disc)
    rows, vol_rows, vol_weights, n_evaluations = stiffness(problem, disc, integration, groups, system,
                                                           dof_rows, timings)
    with stage("assembly"):
        minfo = system.assemble(rows, vol_rows, vol_weights)
        del rows
    say(f"{integration.label}: {n_units}  matrix nonzeros: {minfo['nonzeros']}  mallocs: {minfo['mallocs']}")
    with stage("boundary_conditions"):
        f_owned = owned_loads(case, disc, integration, problem.exact, dim * curve.ranges)
        system.constrain(f_owned, *mine.constrained)
    scheme, integration_held = integration.scheme, (len(integration), integration_bytes(integration))
    del integration  # not needed past the loads: GAMG's set-up, the run's peak, goes without its cells
    with stage("solver_setup"):  # rigid-body modes also in axisymmetry (see linalg)
        ksp = system.make_solver(lambda like: linalg.rigid_body_modes(like, mine.points))
    with stage("solve"):
        sinfo = system.solve()
    say(f"KSP {sinfo['ksp_type']}+{sinfo['pc_type']}: {sinfo['iterations']} iterations, "
        f"{sinfo['converged_reason']}, residual norm {sinfo['residual_norm']:.3e}")
    performance = performance_figures(problem, disc, mine, integration_held, system, ksp, layer) if measure else {}
    with stage("stress_recovery"):
        sigma_owned, cells = recover_stress(problem, disc, mine.points, system, groups, vol_rows, vol_weights)
        fields = case_fields(problem, mine, system.owned_displacement(), sigma_owned)
        reactions = gathered_reactions(case, mine, *system.reactions(f_owned), dim)
    results = _results(case, problem, disc, mine, scheme, n_units, n_evaluations, minfo, sinfo, ksp,
                       reactions, fields)
    results.update(timings=timings, **performance)
    with stage("output"):
        results["files"] = result_files.write(case, results, fields, cells, output_dir=output_dir)
    results.update(gathered_fields(fields, cells) if gather_fields else {})
    results.update(metrics.memory_figures())
    system.destroy()
    return results


def partitioned(case, problem, share, rank):
    """The partition stage (collective): (this rank's discretisation over its support
    nodes, its RankNodes, the partition's Curve, its integration, VolumetricGroups,
    the number of units over all ranks, {"ghost_rings", "held_nodes"} of the ghost
    layer it ended with).  No rank holds all
    nodes: the ranks' shares (case_nodes.NodeShare) are sorted along the Hilbert curve
    across the ranks (parallel.hilbert_sort); each rank then holds its own nodes and
    the others' in the cells around its region (ghost_layer), on which it refines
    its smoothing cells and finds its support nodes; where a ball reaches beyond
    them, on any rank, every rank widens the layer (at least twice the rings, as
    many as the widest ball needs) and does it again."""
    rp = case.rpim
    points, ids, curve = hilbert_partition(share.points, share.ids)
    if not share.numbered:  # the case order is the partition's
        ids = curve.ranges[rank] + np.arange(len(points), dtype=np.int64)
    mine = rank_nodes(case, problem, points, ids, curve.ranges[rank], share.total)
    evaluated = evaluated_nodes(case, mine.points, rank)
    basis = make_basis(rp.basis, alpha_c=rp.alpha_c, q=rp.q, eta=rp.eta)
    rings, checked = initial_rings(case, share.total), share.distinct
    while True:
        held = held_nodes(case, curve, rank, rings, mine, np.concatenate(evaluated[1:] or [mine.points[:0]]))
        if not checked:  # read in parts: coincident nodes are found among the held ones, once
            comm.collectively(check_distinct, case, held.points, held.ids)
            checked = True
        tree = CoveredTree(held, share.total, rp.n_support)
        disc = Discretisation(held.points, held.order, problem.kin, basis, rp.polynomial, _finder(case, tree), tree,
                              held.ids, share.total)
        integration, groups, n_units = rank_integration(case, held.points, tree, curve, rank,
                                                        problem.vol is not None)
        disc = rank_discretisation(case, disc, integration, evaluated, np.searchsorted(held.ids, mine.ids))
        needed = comm.max_over_ranks(tree.rings_needed())  # 0: every ball in the held cells, on every rank
        if needed == 0:
            tree.settle()
            return disc, mine, curve, integration, groups, n_units, {"ghost_rings": rings,
                                                                     "held_nodes": len(held.ids)}
        rings = max(2 * rings, needed)


def case_fields(problem, mine, u_owned, sigma_owned):
    """NodalFields (coordinates, displacement, stress, von_mises) of every node, each
    rank holding one range of the case order, from its owned nodes' displacements and
    stresses (collective)."""
    return NodalFields.in_case_order(mine.ids, {
        "coordinates": mine.points, "displacement": np.asarray(u_owned).reshape(len(mine.ids), -1),
        "stress": sigma_owned, "von_mises": materials.von_mises(problem.kin.stored_stress, sigma_owned)})


def gathered_fields(fields, cells):
    """{"fields": rank 0's whole nodal fields (None on the others), and for the cells
    of the projected formulation "cell_centres", "cell_pressure" on rank 0}
    (collective)."""
    out = {"fields": fields.gathered()}
    whole = None if cells is None else cells.gathered()
    if whole is not None:
        out["cell_centres"], out["cell_pressure"] = whole["centres"], whole["pressure"]
    return out


def integration_bytes(integration):
    """The bytes of an integration's cells (smoothing) or points and weights (Gauss)."""
    cells = getattr(integration, "cells", None)
    own = ([getattr(cells, f.name) for f in dataclasses.fields(cells)] if dataclasses.is_dataclass(cells) else
           [integration.quad.points, integration.quad.weights])
    return int(sum(a.nbytes for a in own if a is not None))


def performance_figures(problem, disc, mine, integration_held, system, ksp, layer):
    """--metrics' figures measured outside the timed stages (collective): one
    stiffness MatMult, the bytes per solver iteration, what each rank holds
    (integration_held: its integration's units and bytes, which it held until the
    loads; layer: its ghost layer in the partition stage, partitioned's)."""
    return {"matvec": metrics.matvec_throughput(system.A), "solve_model": metrics.solve_model(ksp),
            "holdings": holdings(problem, disc, mine, integration_held, system, layer)}


def holdings(problem, disc, mine, integration_held, system, layer):
    """What each rank holds after the partition stage (parallel.metrics.rank_holdings;
    collective): its owned nodes, its support nodes with their k-d tree, its
    integration's cells or points (units, bytes: integration_held), and its matrix;
    and in the partition stage its held nodes and the ghost layer's rings
    (`layer`)."""
    tree = disc.tree
    units, integration_size = integration_held
    arrays = {"owned nodes (case numbers, points, set members)": [mine.ids, mine.points, *mine.sets.values()],
              "support nodes and their k-d tree (points, index, solver and case numbers)":
              [tree.data, tree.indices, disc.order, disc.ids], "integration (own)": integration_size}
    ghost_dofs = system.A.getAttr(linalg.OFF_RANK_COLUMNS) or 0
    return metrics.rank_holdings(len(mine.ids), ghost_dofs // problem.dim, units,
                                 arrays, system.A, len(disc.nodes), layer)


def gathered_reactions(case, mine, dofs, values, dim):
    """{set: reaction (dim,)} from every rank's constrained solver DOFs and their
    reactions: each rank sums its own per set, then the sums are added (collective)."""
    names, totals = _reactions(case, mine, dofs, values, dim)
    return dict(zip(names, comm.sum_over_ranks(totals)))


def _results(case, problem, disc, mine, scheme, n_units, n_evaluations, minfo, sinfo, ksp, reactions,
             fields):
    """The results dict of a run (with a symmetry factor also the whole body's
    reactions; the sets, errors and probes on rank 0; collective:
    the sets are gathered, the errors summed over the ranks' rows of `fields`, the
    probes' support nodes' displacements sent to rank 0)."""
    rank = comm.rank()
    results = {
        "case": case.name, "n_nodes": mine.total, "n_dofs": problem.dim * mine.total, "n_ranks": comm.size(),
        "n_quadrature_points": int(n_units), "n_evaluation_points": int(n_evaluations),
        "integration": scheme, "nonzeros": minfo["nonzeros"], "mallocs": minfo["mallocs"],
        **{k: sinfo[k] for k in ("iterations", "residual_norm", "converged_reason", "ksp_type", "pc_type")},
        "reactions": reactions, "rtol": float(ksp.getTolerances()[0]),
        "formulation": case.formulation.type, "nu": float(problem.law.nu), "sets": gathered_sets(mine),
        "stress_components": problem.kin.stored_stress,
    }
    factor = case.output.symmetry_factor
    if factor != 1.0:  # a symmetric part of the body: its reactions scaled to the whole body
        results["symmetry_factor"] = factor
        results["reactions_full"] = {k: factor * np.asarray(v) for k, v in reactions.items()}
    if problem.exact is not None:
        rows = fields.rows
        errors = _errors(problem.kin, problem.exact, rows["coordinates"], rows["displacement"], rows["stress"])
        if rank == 0:
            results.update(errors)
    if case.output.probes:
        results.update(_probes(case, disc, fields))
    return results


def _probes(case, disc, fields):
    """Rank 0: {"probes", "probe_displacement"}, the displacements interpolated at the
    [output] probes from their support nodes' (sent by the ranks holding them);
    others: {} (collective)."""
    if comm.rank() != 0:
        fields.rows_at("displacement", None)
        return {}
    probes = np.asarray(case.output.probes, dtype=float)
    sup = disc.find(probes)
    sf = disc.shape_functions(probes, sup)
    nodes = disc.case_index(sup.index)  # (nprobes, n): -1 pads a short support
    used = np.unique(nodes[nodes >= 0])
    u = fields.rows_at("displacement", used)
    local = np.where(nodes >= 0, np.searchsorted(used, nodes), -1)
    return {"probes": probes, "probe_displacement": interpolate(sf.phi, local, u)}


def _reactions(case, mine, r_dofs, r_vals, dim):
    """(the names of the sets with prescribed displacements, sorted; (nsets, dim) the
    reactions summed over the DOFs of each set's owned members (RankNodes `mine`)
    among the constrained solver DOFs r_dofs with reactions r_vals)."""
    names = sorted({bc.set for bc in case.displacements})
    sort = np.argsort(r_dofs)
    r_dofs = np.append(np.asarray(r_dofs, dtype=np.int64)[sort], -1)  # -1: no DOF matches past the end
    r_vals = np.append(np.asarray(r_vals, dtype=float)[sort], 0.0)
    totals = np.zeros((len(names), dim))
    for row, name in enumerate(names):
        dofs = mine.set_dofs(name, dim)
        at = np.searchsorted(r_dofs[:-1], dofs)
        totals[row] = np.where(r_dofs[at] == dofs, r_vals[at], 0.0).sum(axis=0)
    return names, totals


def _errors(kin, exact, pts, u, stress):
    """Relative nodal (discrete l2) errors of displacement and in-plane stress (the
    Voigt components without the hoop stress) over every rank's rows pts, u, stress
    (collective: the squared norms are summed over the ranks)."""
    ue = exact.displacement(pts)
    se = exact.stress(pts)
    names = [n for i, n in enumerate(kin.strains) if i != kin.hoop]
    got = stress[:, [kin.stored_stress.index(n) for n in names]]
    want = se[:, [kin.strains.index(n) for n in names]]
    squares = np.array([np.sum((u - ue) ** 2), np.sum(ue ** 2), np.sum((got - want) ** 2), np.sum(want ** 2)])
    du, uu, ds, ss = comm.sum_over_ranks(squares)
    return {"error_displacement": float(np.sqrt(du / uu)), "error_stress": float(np.sqrt(ds / ss))}
