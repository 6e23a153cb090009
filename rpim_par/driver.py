"""One case, start to end: nodes -> partition -> supports -> shape functions and
assembly -> boundary conditions -> solve -> stresses and reactions -> output.

Every step runs inside a collective `Stage`, which times it, shows it in PETSc's
-log_view, and turns an error on any rank into the same error on every rank.
"""

import numpy as np
from scipy.spatial import cKDTree

from .core import assembly, materials, nodes as node_gen
from .core import smoothing, volumetric
from .core.discretisation import Discretisation
from .core.exact import LameCylinder, LinearField, TimoshenkoCantilever
from .core.geometry import select_nodes
from .core.kinematics import kinematics
from .core.ordering import hilbert_keys
from .core.partition import make_partition
from .core.quadrature import cell_quadrature, side_quadrature
from .core.rbf import make_basis
from .core.shape import interpolate
from .core.support import characteristic_length, find_supports
from .errors import CaseError
from .io import node_files, output
from .parallel import bcs, comm, linalg, metrics, mixed, solver


def build_nodes(case, dim=2):
    """Node coordinates (N, dim) of the case, in the case's fixed order."""
    spec, rect = case.nodes, case.geometry
    if spec.generator == "grid":
        pts = node_gen.grid(rect, spec.n)
    elif spec.generator == "jittered":
        pts = node_gen.jittered(rect, spec.n, spec.jitter, spec.seed)
    elif spec.generator == "quadtree":
        pts = node_gen.quadtree(rect, spec.h0[0], spec.slope, spec.focus, spec.h_max)
    elif spec.generator == "expanding":
        pts = node_gen.expanding(rect, spec.h0, spec.fine, spec.growth, spec.toward, spec.jitter, spec.seed)
    elif spec.generator == "graded":
        pts = node_gen.graded(rect, spec.n, spec.ratio, spec.toward, spec.jitter, spec.seed)
    else:
        try:
            pts = node_files.read_nodes(spec.file, spec.dataset, dim)
        except (OSError, ValueError, KeyError, IndexError) as e:
            raise CaseError(f"{case.path}: [nodes] file {spec.file!r} could not be read ({e})") from None
    pts = np.ascontiguousarray(pts, dtype=float)
    if pts.ndim != 2 or pts.shape[1] != dim or len(pts) < dim + 1:
        raise CaseError(f"{case.path}: [nodes] must give at least {dim + 1} points with {dim} coordinates each")
    if not np.all(np.isfinite(pts)):
        raise CaseError(f"{case.path}: [nodes] contains non-finite coordinates")
    tol = 1e-6 * case.geometry.size
    outside = ~case.geometry.contains(pts, tol)
    if np.any(outside):
        i = int(np.flatnonzero(outside)[0])
        raise CaseError(f"{case.path}: [nodes] node {i} at ({pts[i, 0]:.6g}, {pts[i, 1]:.6g}) lies outside [geometry]")
    pairs = node_gen.coincident_pairs(pts, 1e-10 * case.geometry.size)
    if len(pairs):
        i, j = pairs[0]
        raise CaseError(
            f"{case.path}: [nodes] nodes {i} and {j} coincide at ({pts[i, 0]:.6g}, {pts[i, 1]:.6g}); "
            "RPIM needs distinct nodes"
        )
    return pts


def node_sets(case, pts):
    """{name: sorted node ids}; an empty set is a CaseError."""
    sets = {}
    for name, rule in case.sets.items():
        ids = select_nodes(pts, rule, case.geometry)
        if ids.size == 0:
            raise CaseError(f"{case.path}: [sets.{name}] selects no node")
        sets[name] = ids
    return sets


def exact_solution(case, D):
    """The [exact] solution of the case (or None): an object with displacement(points)
    and stress(points) (in-plane Voigt)."""
    if case.exact is None:
        return None
    g = case.geometry
    if case.exact.type == "linear":
        return LinearField(np.array(case.exact.coefficients), D)
    if case.exact.type == "lame":
        if g.x0 <= 0:
            raise CaseError(f"{case.path}: [exact] type 'lame' needs an inner radius x0 > 0")
        return LameCylinder(a=g.x0, b=g.x1, p=case.exact.pressure, E=case.material.E, nu=case.material.nu)
    return TimoshenkoCantilever(
        L=g.x1 - g.x0, D=g.y1 - g.y0, E=case.material.E, nu=case.material.nu,
        P=case.exact.P, plane_strain=case.model == "plane_strain",
        origin=(g.x0, 0.5 * (g.y0 + g.y1)),
    )


def prescribed_dofs(case, pts, sets, exact, dim):
    """Constrained node DOFs (case order, dim * node + c) and their values; conflicting
    values for one DOF are a CaseError."""
    values = {}
    origin = {}
    for bc in case.displacements:
        ids = sets[bc.set]
        if bc.exact:
            u = exact.displacement(pts[ids])
            comps = [(c, u[:, c]) for c in range(dim)]
        else:
            comps = [(c, np.full(ids.size, v)) for c, v in ((0, bc.ux), (1, bc.uy)) if v is not None]
        for c, vals in comps:
            for node, v in zip(ids, vals):
                dof = dim * int(node) + c
                if dof in values and abs(values[dof] - v) > 1e-12 * max(1.0, abs(v)):
                    raise CaseError(
                        f"{case.path}: [[displacement]] sets {origin[dof]!r} and {bc.set!r} prescribe "
                        f"different values for u_{'xy'[c]} of node {node}"
                    )
                values[dof] = float(v)
                origin[dof] = bc.set
    dofs = np.fromiter(values.keys(), dtype=np.int64, count=len(values))
    vals = np.fromiter(values.values(), dtype=float, count=len(values))
    keep = np.argsort(dofs)
    return dofs[keep], vals[keep]


def smoothing_cells(case, pts, tree=None, refine_to=None):
    """The smoothing cells of the case: background cells split into sub-cells, or
    refined until no larger than refine_to (default: [quadrature] refine_to) times
    the local nodal spacing."""
    qs = case.quadrature
    refine_to = refine_to or qs.refine_to
    if refine_to is None:
        return smoothing.build_cells(case.geometry, qs.cells, qs.subcells)
    tree = tree or cKDTree(pts)
    k = min(9, len(pts))

    def target(centres):
        """refine_to x the spacing at each centre; the k-d tree queries are split
        over the ranks (every rank builds the same cells)."""
        share = np.array_split(np.arange(len(centres)), comm.size())[comm.rank()]
        d, _ = tree.query(centres[share], k=k)
        spacing = np.concatenate(comm.allgather(characteristic_length(d.reshape(len(share), -1)[:, -1], k)))
        return refine_to * spacing

    return smoothing.build_cells(case.geometry, qs.cells, 1, target)


def traction_loads(case, disc, exact, cells=None):
    """Load vector f (ndof,) in solver numbering from the [[traction]] conditions.
    With smoothing cells, the line integrals use the cells' boundary edge points,
    so that a linear field balances exactly (patch test)."""
    f = np.zeros(disc.ndof)
    g, q = case.geometry, case.quadrature
    for tr in case.tractions:
        axis = 1 if tr.side in ("left", "right") else 0
        if cells is not None:
            quad = smoothing.side_quadrature(cells, g, tr.side, q.edge_order)
        else:
            quad = side_quadrature(g, tr.side, q.cells[axis], q.edge_order)
        if tr.exact:  # t = sigma n from the exact in-plane stress tensor
            t = np.einsum("pab,pb->pa", disc.kin.tensor(exact.stress(quad.points)), quad.normals)
        else:
            t = np.tile(np.asarray(tr.value, dtype=float), (len(quad), 1))
        f += assembly.load_vector(disc, quad, disc.find(quad.points), t)
    return f


def run(case, output_dir=None, log=None, measure=False):
    """Run `case` (an io.case.Case) on all ranks of COMM_WORLD; returns the results
    dict on every rank (fields only on rank 0).  `log(msg)` prints progress on rank 0.
    measure: also time one stiffness MatMult and model the bytes per solver
    iteration (parallel.metrics), outside the timed stages."""
    rank, nranks = comm.rank(), comm.size()
    say = (lambda msg: log(msg)) if (log is not None and rank == 0) else (lambda msg: None)
    timings = {}
    rp = case.rpim
    basis = make_basis(rp.basis, alpha_c=rp.alpha_c, q=rp.q, eta=rp.eta)
    kin = kinematics(case.model)
    dim = kin.dim
    law = materials.LinearElastic(kin, case.material.E, case.material.nu)
    D = law.D
    exact = exact_solution(case, D)
    projected = case.formulation.type == "projected"
    is_mixed = projected and case.formulation.solve == "mixed"
    vol = volumetric.split(law, case.formulation.point_bulk) if projected else None

    def stage(name):
        return comm.Stage(name, timings)

    with stage("nodes"):
        pts = build_nodes(case, dim)
        sets = node_sets(case, pts)
        n_nodes, n_dofs = len(pts), dim * len(pts)
    say(f"nodes: {n_nodes}  DOFs: {n_dofs}  ranks: {nranks}")

    with stage("partition"):
        tree = cKDTree(pts)

        def find(points):
            """Supports of `points` by the case's rule."""
            return find_supports(tree, points, rp.support, rp.n_support, rp.alpha_s)

        part = make_partition(pts, nranks)
        order = part.order
        disc = Discretisation(pts, order, kin, basis, rp.polynomial, find)
        owned = part.owned_nodes(rank)
        qs = case.quadrature
        cells = None
        if qs.scheme == "gauss":
            quad_all = cell_quadrature(case.geometry, qs.cells, qs.order)
            group_all, group_centres = volumetric_groups(case, pts, tree, quad_all.points, None)
            mine = _in_curve_order(part, quad_all.points,
                                   np.flatnonzero(_owner(part, quad_all.points, group_all, group_centres) == rank))
            quad = type(quad_all)(quad_all.points[mine], quad_all.weights[mine])
            my_group_ids = group_all[mine] if projected else None
            n_quad = comm.sum_over_ranks(len(quad))
        else:
            cells = smoothing_cells(case, pts, tree)
            group_all, group_centres = volumetric_groups(case, pts, tree, cells.centres, cells)
            my_cells = _in_curve_order(part, cells.centres,
                                       np.flatnonzero(_owner(part, cells.centres, group_all, group_centres) == rank))
            my_group_ids = group_all[my_cells] if projected else None
            n_quad = comm.sum_over_ranks(len(my_cells))
        # projected formulation: the volumetric groups of this rank, numbered locally
        vol_args = {}
        if projected:
            my_groups, groups = np.unique(my_group_ids, return_inverse=True)
            mu = law.shear_modulus
            k1, k2 = mixed.bulk_split(vol.kappa_cells, mu) if is_mixed else (vol.kappa_cells, 0.0)
            vol_args = dict(vol=vol, groups=groups, ngroups=len(my_groups), condense=k1)

    with stage("support_search"):  # (smoothing cells search per chunk, inside the kernel)
        supports = find(quad.points) if qs.scheme == "gauss" else None

    lo, hi = part.ranges[rank], part.ranges[rank + 1]
    dof_rows = (dim * lo, dim * hi)
    tangent = law.evaluate(np.zeros((0, kin.n_strain)))[1]  # linear: one D everywhere
    with stage("shape_functions"):  # shape functions and local matrices, streamed in chunks
        if qs.scheme == "gauss":
            owned_rows, kernel_times, (vol_rows, vol_weights) = assembly.stiffness_rows(
                disc, quad, supports, tangent, dof_rows, events=comm.event, **vol_args)
        else:
            owned_rows, kernel_times, (vol_rows, vol_weights) = assembly.smoothed_stiffness_rows(
                disc, cells, my_cells, qs.edge_order, tangent, dof_rows, events=comm.event, **vol_args)
    n_evaluations = comm.sum_over_ranks(kernel_times["evaluations"])
    # the chunked kernel interleaves both; report their shares (max over ranks)
    timings["shape_functions"] = comm.max_over_ranks(kernel_times["shape_functions"])
    timings["local_matrices"] = comm.max_over_ranks(kernel_times["assembly"])
    with stage("assembly"):
        if is_mixed:
            layout = mixed.MixedLayout(dim * lo, dim * (hi - lo), len(my_groups), dim)
            A = mixed.create(layout, mixed.mixed_triplets(layout, owned_rows.triplets(), vol_rows, vol_weights, k2))
            to_row = layout.u_index  # matrix row of a solver DOF
        else:
            A = linalg.create_matrix_from_rows(owned_rows, n_dofs, dim * part.ranges, dim)
            to_row = lambda d: d  # noqa: E731
        del owned_rows
        minfo = linalg.matrix_info(A)
    what = "Gauss points" if qs.scheme == "gauss" else "smoothing cells"
    say(f"{what}: {n_quad}  matrix nonzeros: {minfo['nonzeros']}  mallocs: {minfo['mallocs']}")

    with stage("boundary_conditions"):
        c_dofs_case, c_vals = prescribed_dofs(case, pts, sets, exact, dim)
        c_dofs = dim * order[c_dofs_case // dim] + c_dofs_case % dim  # solver numbering
        owned_mask = (c_dofs >= dof_rows[0]) & (c_dofs < dof_rows[1])
        c_owned, v_owned = c_dofs[owned_mask], c_vals[owned_mask]
        sort = np.argsort(c_owned)
        c_owned, v_owned = c_owned[sort], v_owned[sort]
        f_full = traction_loads(case, disc, exact, cells)
        rhs = f_full[dof_rows[0]:dof_rows[1]]
        if is_mixed:
            rhs = np.concatenate([rhs, np.zeros(layout.n_p)])
        b = linalg.vector_from_owned(A, rhs, bsize=1 if is_mixed else dim)
        K_c = bcs.reaction_rows(A, to_row(c_owned))
        bcs.apply_dirichlet(A, b, to_row(c_owned), v_owned)

    with stage("solver_setup"):
        def modes(like):
            return linalg.rigid_body_modes(like, pts[owned])  # also in axisymmetry (see there)

        if is_mixed:
            is_u, is_p, near = mixed.field_splits(layout, modes)
            k_points = vol.kappa - vol.kappa_cells  # also stiffens the displacement block
            schur = mixed.schur_preconditioner(layout, vol_weights, (k1 + k_points, k2), mu)
            ksp = solver.make_ksp(A, None, splits=[("u", is_u), ("p", is_p)], schur=schur)
        else:
            near = modes(A)
            ksp = solver.make_ksp(A, near)
        solver.setup(ksp)
    with stage("solve"):
        x = A.createVecRight()
        sinfo = solver.solve(ksp, b, x)
    say(f"KSP {sinfo['ksp_type']}+{sinfo['pc_type']}: {sinfo['iterations']} iterations, "
        f"{sinfo['converged_reason']}, residual norm {sinfo['residual_norm']:.3e}")
    performance = {}
    if measure:
        performance = {"matvec": metrics.matvec_throughput(A), "solve_model": metrics.solve_model(ksp)}

    with stage("stress_recovery"):
        if is_mixed:
            u_local, q_local = mixed.split_solution(layout, x)
            u_solver = np.concatenate(comm.allgather(u_local)).reshape(-1, dim)
        else:
            u_solver = linalg.gather_to_all(x).reshape(-1, dim)
        u = u_solver[order]  # case node order
        node_sup = find(pts[owned])
        sf = disc.shape_functions(pts[owned], node_sup)
        eps = kin.strain(sf.grad, node_sup.index, u, sf.phi, pts[owned, 0])
        if projected:  # deviatoric stress at the nodes, pressure from the cell projection
            centres = group_centres[my_groups]
            if is_mixed:  # q = k2 theta_cell
                p_cells = -(vol.kappa / k2) * q_local
            else:
                p_cells = -vol.kappa * (vol_rows @ u_solver.ravel()) / vol_weights
            gathered = comm.allgather((centres, p_cells))
            cell_centres = np.concatenate([g[0] for g in gathered])
            cell_pressure = np.concatenate([g[1] for g in gathered])
            p_nodes = volumetric.nodal_pressure(pts[owned], cell_centres, cell_pressure)
            sigma_owned = volumetric.recovered_stress(vol, law, eps, p_nodes)
        else:
            sigma_owned = law.stored_stress(law.evaluate(eps)[0])
        sigma_solver = linalg.gather_rows_to_zero(sigma_owned)
        # reactions R = K u - f at the constrained DOFs (solver numbering)
        r_vec = K_c.createVecLeft()
        K_c.mult(x, r_vec)
        r_local = r_vec.getArray() - f_full[c_owned]
        gathered = comm.allgather((c_owned, r_local))
        r_dofs = np.concatenate([g[0] for g in gathered])
        r_vals = np.concatenate([g[1] for g in gathered])
        reactions = _reactions(case, sets, order, r_dofs, r_vals, dim)

    results = {
        "case": case.name, "n_nodes": n_nodes, "n_dofs": n_dofs, "n_ranks": nranks,
        "n_quadrature_points": int(n_quad), "n_evaluation_points": int(n_evaluations),
        "integration": qs.scheme,
        "nonzeros": minfo["nonzeros"], "mallocs": minfo["mallocs"],
        **{k: sinfo[k] for k in ("iterations", "residual_norm", "converged_reason", "ksp_type", "pc_type")},
        "reactions": reactions, "timings": timings, "rtol": float(ksp.getTolerances()[0]), **performance,
    }
    fields = None
    if rank == 0:
        stress = np.empty_like(sigma_solver)
        stress[part.node_of] = sigma_solver
        fields = {"coordinates": pts, "displacement": u, "stress": stress,
                  "von_mises": materials.von_mises(kin.stored_stress, stress)}
        if exact is not None:
            results.update(_errors(kin, exact, pts, u, stress))
        if case.output.probes:
            probes = np.asarray(case.output.probes, dtype=float)
            psup = find(probes)
            psf = disc.shape_functions(probes, psup)
            results["probes"] = probes
            results["probe_displacement"] = interpolate(psf.phi, psup.index, u)
    if projected:
        results["cell_centres"], results["cell_pressure"] = cell_centres, cell_pressure
    results["formulation"] = case.formulation.type
    results["fields"] = fields
    results["sets"] = sets
    results["stress_components"] = kin.stored_stress

    with stage("output"):
        results["files"] = output.write(case, results, output_dir) if rank == 0 else []
    results["peak_rss_mb"] = metrics.peak_rss_mb()
    for obj in (A, K_c, b, x, ksp, near) + ((schur, is_u, is_p) if is_mixed else ()):
        obj.destroy()
    return results


def volumetric_groups(case, pts, tree, points, cells):
    """(group of each integration point or smoothing cell, group centres) of the projected
    formulation, or (None, None): a uniform grid of volumetric cells, or a quadtree
    refined to [formulation] refine_to x the local spacing that the smoothing cells refine."""
    fs = case.formulation
    if fs.type != "projected":
        return None, None
    if fs.refine_to is None:
        return (volumetric.background_cell_of(points, case.geometry, fs.cells),
                volumetric.background_cell_centres(case.geometry, fs.cells))
    coarse = smoothing_cells(case, pts, tree, fs.refine_to)
    return smoothing.containing_cell(coarse, cells), coarse.centres


def _in_curve_order(part, points, ids):
    """`ids` sorted along the partition's Hilbert curve by their `points`, so that
    consecutive chunks of them are compact in space."""
    keys = hilbert_keys(points[ids], part.lower, part.upper)
    return ids[np.argsort(keys, kind="stable")]


def _owner(part, points, groups, group_centres):
    """Rank integrating each point: by its own position, or (projected formulation) by
    its volumetric group's centre, so that each group lives on one rank."""
    if groups is None:
        return part.owner_of_points(points)
    return part.owner_of_points(group_centres)[groups]


def _reactions(case, sets, order, r_dofs, r_vals, dim):
    """{set: reaction (dim,)} summed over the set's constrained DOFs (N)."""
    lookup = dict(zip(r_dofs.tolist(), r_vals.tolist()))
    out = {}
    for name in sorted({bc.set for bc in case.displacements}):
        total = np.zeros(dim)
        for node in sets[name]:
            for c in range(dim):
                total[c] += lookup.get(dim * int(order[node]) + c, 0.0)
        out[name] = total
    return out


def _errors(kin, exact, pts, u, stress):
    """Relative nodal (discrete l2) errors of displacement and in-plane stress (the
    Voigt components without the hoop stress)."""
    ue = exact.displacement(pts)
    se = exact.stress(pts)
    names = [n for i, n in enumerate(kin.strains) if i != kin.hoop]
    got = stress[:, [kin.stored_stress.index(n) for n in names]]
    want = se[:, [kin.strains.index(n) for n in names]]
    return {
        "error_displacement": float(np.linalg.norm(u - ue) / np.linalg.norm(ue)),
        "error_stress": float(np.linalg.norm(got - want) / np.linalg.norm(want)),
    }
