"""The problem a case poses, independent of how it is integrated and solved: the
nodes, the node sets, the material law (and its volumetric split for the projected
formulation), the exact solution if any, the prescribed displacements and the
traction loads."""

from dataclasses import dataclass, replace

import numpy as np

from .case_nodes import build_nodes, node_share
from .core import assembly, materials, volumetric
from .core.exact import BentBar, LameCylinder, LinearField, TimoshenkoCantilever
from .core.geometry import select_nodes
from .core.hyperelastic import NeoHookean
from .core.kinematics import Kinematics, kinematics
from .errors import CaseError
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


def rank_problem(case, rank, nranks):
    """(the Problem without whole-node arrays, this rank's case_nodes.NodeShare;
    collective).  The node sets and the prescribed DOFs are evaluated on the owned
    nodes after the partition (rank_nodes)."""
    problem = _problem(case)
    return problem, node_share(case, problem.dim, rank, nranks)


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
