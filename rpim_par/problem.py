"""The problem a case poses, independent of how it is integrated and solved: the
nodes, the node sets, the material law (and its volumetric split for the projected
formulation), the exact solution if any, the prescribed displacements and the
traction loads."""

from dataclasses import dataclass, replace

import numpy as np

from .core import assembly, materials, nodes as node_gen, octree, volumetric
from .core.exact import BentBar, LameCylinder, LinearField, TimoshenkoCantilever
from .core.geometry import select_nodes
from .core.hyperelastic import NeoHookean
from .core.kinematics import Kinematics, kinematics
from .core.ordering import balanced_ranges
from .errors import CaseError
from .io import node_files
from .parallel import comm, linalg


@dataclass(frozen=True)
class Problem:
    """kin: the model's Kinematics; law: the material law (core.materials, or
    core.hyperelastic for finite strain); vol: the volumetric split of the (linear)
    law (core.volumetric) for the projected formulation, else None;
    mixed: whether the projected formulation is solved as a mixed u-p system; exact:
    the exact solution or None; nodes (N, dim) in the case's order; sets {name: ids};
    prescribed: (DOFs dim * node + c in case numbering, values (length))."""

    kin: Kinematics
    law: object
    vol: object
    mixed: bool
    exact: object
    nodes: np.ndarray
    sets: dict
    prescribed: tuple

    @property
    def dim(self):
        return self.kin.dim

    @property
    def finite_strain(self):
        return isinstance(self.law, NeoHookean)


def make_problem(case):
    """The Problem of a case (io.case.Case) with its whole-node arrays (tools and
    tests; a run uses rank_problem); a CaseError names what is wrong."""
    problem = _problem(case)
    pts = build_nodes(case, problem.dim)
    sets = node_sets(case, pts)
    prescribed = prescribed_dofs(case, pts, sets, problem.exact, problem.dim)
    return replace(problem, nodes=pts, sets=sets, prescribed=prescribed)


@dataclass(frozen=True)
class NodeShare:
    """A rank's share of the case's nodes before the partition: points (n, dim) and
    ids (n,), their case indices, or where numbered is False keys that order ties
    (nodes.tie_keys: the case order is then the partition's, by Hilbert key and
    these keys); total the case's node count."""

    points: np.ndarray
    ids: np.ndarray
    total: int
    numbered: bool = True


def rank_problem(case, rank, nranks):
    """(the Problem without whole-node arrays, this rank's NodeShare; collective).
    Quadtree and octree nodes are made in parts, each rank its share of the regions
    (core.nodes.quadtree_share, core.octree.graded_share); other node sets are still
    made whole on every rank and cut into equal ranges of case indices (docs/architecture.md, "What each rank
    holds").  The node sets and the prescribed DOFs are evaluated on the owned nodes
    after the partition (rank_nodes)."""
    problem = _problem(case)
    spec, dim = case.nodes, problem.dim
    if spec.generator in ("quadtree", "octree"):
        pts, keys = comm.collectively(_tree_share, case, rank, nranks)
        total = comm.sum_over_ranks(len(pts))
        if total < dim + 1:
            raise CaseError(f"{case.path}: [nodes] must give at least {dim + 1} points with {dim} coordinates each")
        return problem, NodeShare(pts, keys, total, numbered=False)
    pts = build_nodes(case, dim)
    lo, hi = balanced_ranges(len(pts), nranks)[rank:rank + 2]
    return problem, NodeShare(pts[lo:hi].copy(), np.arange(lo, hi, dtype=np.int64), len(pts))


def _tree_share(case, rank, nranks):
    """(points, tie keys) of this rank's share of the case's quadtree or octree nodes,
    checked as build_nodes checks a whole node set (the corners are distinct by
    construction: cells of at least h0 / 2, told apart on a lattice)."""
    spec, box = case.nodes, case.geometry
    args = (box, spec.h0[0], spec.slope, spec.focus, spec.h_max, rank, nranks)
    if spec.generator == "quadtree":
        pts, keys = node_gen.quadtree_share(*args)
    else:
        pts = octree.graded_share(*args)
        keys = node_gen.tie_keys(box, pts)
    _check_nodes(case, pts)
    return pts, keys


def _problem(case):
    """The Problem of a case without nodes (nodes, sets, prescribed None)."""
    kin = kinematics(case.model)
    law = materials.LinearElastic(kin, case.material.E, case.material.nu)
    projected = case.formulation.type == "projected"
    vol = volumetric.split(law, case.formulation.point_bulk) if projected else None
    exact = exact_solution(case, law.D)
    if case.material.law == "neo_hookean":  # the same (E, nu) and bulk split, at finite strain
        law = NeoHookean(kin, case.material.E, case.material.nu,
                         None if vol is None else vol.kappa - vol.kappa_cells)
    return Problem(kin, law, vol, projected and case.formulation.solve == "mixed", exact, None, None, None)


def build_nodes(case, dim=2):
    """Node coordinates (N, dim) of the case, in the case's fixed order."""
    spec, rect = case.nodes, case.geometry
    if spec.generator == "grid":
        pts = node_gen.grid(rect, spec.n)
    elif spec.generator == "jittered":
        pts = node_gen.jittered(rect, spec.n, spec.jitter, spec.seed)
    elif spec.generator == "octree":  # in the order of the parts that ranks make (rank_problem)
        pts = node_gen.in_curve_order(rect, octree.graded_nodes(rect, spec.h0[0], spec.slope, spec.focus, spec.h_max))
    elif spec.generator == "quadtree":  # in the order of the parts that ranks make (rank_problem)
        pts = node_gen.in_curve_order(rect, node_gen.quadtree(rect, spec.h0[0], spec.slope, spec.focus, spec.h_max))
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
    _check_nodes(case, pts)
    pairs = node_gen.coincident_pairs(pts, 1e-10 * case.geometry.size)
    if len(pairs):
        i, j = pairs[0]
        raise CaseError(
            f"{case.path}: [nodes] nodes {i} and {j} coincide at {_point(pts[i])}; "
            "RPIM needs distinct nodes"
        )
    return pts


def _check_nodes(case, pts):
    """A CaseError for non-finite coordinates or a node outside [geometry] in pts (n, dim)."""
    if not np.all(np.isfinite(pts)):
        raise CaseError(f"{case.path}: [nodes] contains non-finite coordinates")
    tol = 1e-6 * case.geometry.size
    outside = ~case.geometry.contains(pts, tol)
    if np.any(outside):
        i = int(np.flatnonzero(outside)[0])
        raise CaseError(f"{case.path}: [nodes] node {i} at {_point(pts[i])} lies outside [geometry]")


def _point(p):
    return "(" + ", ".join(f"{c:.6g}" for c in p) + ")"


def node_sets(case, pts):
    """{name: sorted node ids}; an empty set is a CaseError."""
    sets = selected_nodes(case, pts)
    check_sets(case, {name: len(ids) for name, ids in sets.items()})
    return sets


def selected_nodes(case, pts):
    """{name: sorted positions (into pts (n, dim)) of the nodes each [sets] rule selects}."""
    return {name: select_nodes(pts, rule, case.geometry) for name, rule in case.sets.items()}


def check_sets(case, sizes):
    """A CaseError for the first set of sizes {name: members} that selects no node."""
    for name, size in sizes.items():
        if size == 0:
            raise CaseError(f"{case.path}: [sets.{name}] selects no node")


def exact_solution(case, D):
    """The [exact] solution of the case (or None): an object with displacement(points)
    and stress(points) (in-plane Voigt)."""
    if case.exact is None:
        return None
    g = case.geometry
    if case.exact.type == "linear":
        return LinearField(np.array(case.exact.coefficients), D)
    if case.exact.type == "bending":
        centre = 0.5 * (np.asarray(g.lower) + np.asarray(g.upper))
        return BentBar(case.exact.curvature, case.material.E, case.material.nu, origin=(g.x0, centre[1], centre[2]))
    if case.exact.type == "lame":
        if g.x0 <= 0:
            raise CaseError(f"{case.path}: [exact] type 'lame' needs an inner radius x0 > 0")
        return LameCylinder(a=g.x0, b=g.x1, p=case.exact.pressure, E=case.material.E, nu=case.material.nu)
    return TimoshenkoCantilever(
        L=g.x1 - g.x0, D=g.y1 - g.y0, E=case.material.E, nu=case.material.nu,
        P=case.exact.P, plane_strain=case.model == "plane_strain",
        origin=(g.x0, 0.5 * (g.y0 + g.y1)),
    )


def prescribed_dofs(case, pts, sets, exact, dim, ids=None):
    """Constrained node DOFs (dim * node + c, node a position in pts (n, dim), which
    sets {name: positions} index) and their values; conflicting values for one DOF
    are a CaseError, which names the node by its case index ids[node] (default node)."""
    values = {}
    origin = {}
    for bc in case.displacements:
        ids = sets[bc.set]
        if bc.exact:
            u = exact.displacement(pts[ids])
            comps = [(c, u[:, c]) for c in range(dim)]
        else:
            comps = [(c, np.full(ids.size, v)) for c, v in bc.components]
        for c, vals in comps:
            for node, v in zip(ids, vals):
                dof = dim * int(node) + c
                if dof in values and abs(values[dof] - v) > 1e-12 * max(1.0, abs(v)):
                    raise CaseError(
                        f"{case.path}: [[displacement]] sets {origin[dof]!r} and {bc.set!r} prescribe "
                        f"different values for u_{'xyz'[c]} of node {node if ids is None else ids[node]}"
                    )
                values[dof] = float(v)
                origin[dof] = bc.set
    dofs = np.fromiter(values.keys(), dtype=np.int64, count=len(values))
    vals = np.fromiter(values.values(), dtype=float, count=len(values))
    keep = np.argsort(dofs)
    return dofs[keep], vals[keep]


def owned_loads(case, disc, integration, exact, dof_ranges):
    """This rank's rows of the load vector (hi - lo,), dof_ranges (nranks + 1,) the DOF
    offsets of the ranks: each rank integrates the tractions on its share of the
    boundary rule (traction_loads), and sends the entries it touched to their
    owners, who sum them in rank order (collective)."""
    dofs, values = comm.collectively(traction_loads, case, disc, integration, exact)
    rank = comm.rank()
    lo, hi = int(dof_ranges[rank]), int(dof_ranges[rank + 1])
    mine, received = linalg.entries_to_owners(dofs, values, np.asarray(dof_ranges))
    f = np.zeros(hi - lo)
    np.add.at(f, mine - lo, received)
    return f


def traction_loads(case, disc, integration, exact):
    """The loads from the [[traction]] conditions, as (sorted solver DOFs, values): on
    the integration's own boundary rule (core.integration: with smoothing cells their
    edge points, so that a linear field balances exactly: the patch test); a rank's
    integration gives that rank's share (owned_loads sums them)."""
    parts = [(np.zeros(0, dtype=np.int64), np.zeros(0))]
    for tr in case.tractions:
        quad = integration.boundary(tr.side)
        if len(quad) == 0:  # none of this side's rule is this rank's
            continue
        if tr.exact:  # t = sigma n from the exact in-plane stress tensor
            t = np.einsum("pab,pb->pa", disc.kin.tensor(exact.stress(quad.points)), quad.normals)
        else:
            t = np.tile(np.asarray(tr.value, dtype=float), (len(quad), 1))
        parts.append(assembly.load_entries(disc, quad, disc.find(quad.points), t))
    return assembly.summed_entries(np.concatenate([d for d, _ in parts]), np.concatenate([v for _, v in parts]))
