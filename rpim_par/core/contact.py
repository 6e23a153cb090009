"""Frictionless contact of surface nodes with a rigid cylindrical punch whose edge may be
rounded (axisymmetric; pure numpy).

The punch occupies r < radius above its face, which moves from face_y by travel * t
(the prescribed displacement of the bonded face nodes).  Its edge is rounded with
edge_radius rho: in the (r, z) plane the punch is the set of points within rho of the
core r < radius - rho, z > face + rho, so its surface is the flat face up to
r = radius - rho, a quarter circle of radius rho, and the side wall r = radius above
z = face + rho.  A candidate node at the current position p = (R + u_r, Z + u_z) has the
depth d(p) (the distance it is inside the punch; negative outside) and the outward
normal n(p) of the closest surface point; both are continuous wherever rho > 0, the
normal turning along the rounded edge.  rho = 0 is the sharp edge: then a node inside
is pushed out through the nearer of the wall and the face.

Force on an active node: (lambda + k d) n, a ring force like every nodal force of the
axisymmetric model.  Frictionless: on the side wall the force is radial and adds
nothing to the punch's axial force directly; on the rounded edge it has an axial part,
which is part of the punch's force (the contact report gives both components).

Method: augmented Lagrangian with the active set held fixed during each Newton solve
(fixed_set_force: lambda + k d on the active nodes, whatever its sign, and its
consistent derivative, so that Newton sees a smooth problem), then Uzawa updates of
lambda and of the active set (update) until the set holds and every active node is
within 1e-4 of the radius of the surface (parallel/load_steps.py).  A predicted state
only activates the nodes it puts inside (enter), with lambda = 0.  Measured before
(a plain penalty k max(d, 0) inside Newton, a variational-inequality solve with SNES
vinewtonrsls and a softplus-smoothed penalty): each cycled between active sets or
stalled as soon as a node touched; starting an entering node's multiplier at k d
overshoots and cycles, starting it at 0 does not.  Two faults made the punch fail
until 2026-12-21: the penalty's unit, the mean diagonal, was taken over the mixed
form's pressure rows too and came out negative (parallel/newton.py now takes the
displacement rows), and the predicted state's penetration went into lambda.
"""

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class SideWallContact:
    """nodes (n,) candidate node ids (case order) and their reference coordinates
    points (n, 2); the punch radius, face_y, travel and edge_radius (length); k: the
    augmented Lagrangian's penalty stiffness (force / length)."""

    nodes: np.ndarray
    points: np.ndarray
    radius: float
    face_y: float
    travel: float
    k: float
    edge_radius: float = 0.0

    def face(self, t):
        return self.face_y + self.travel * t

    def closest(self, u_nodes, t):
        """(depth (n,) inside the punch, negative outside; outward normal (n, 2) of the
        closest surface point; curvature (n,): 1 / distance to the edge's centre on the
        rounded edge, else 0) at the displacements u_nodes (n, 2)."""
        rho = self.edge_radius
        r = self.points[:, 0] + u_nodes[:, 0]
        z = self.points[:, 1] + u_nodes[:, 1]
        dr = r - (self.radius - rho)       # > 0: beside the core
        dz = self.face(t) + rho - z         # > 0: below the core
        to_wall, to_face = self.radius - r, z - self.face(t)
        edge = (dr > 0) & (dz > 0)
        dist = np.hypot(dr, dz)
        safe = np.where(edge, dist, 1.0)
        through_wall = (dz <= 0) & ((dr > 0) | (to_wall <= to_face))  # beside the wall, or nearer it in the core
        depth = np.where(edge, rho - dist, np.where(through_wall, to_wall, to_face))
        normal = np.where(through_wall[:, None], [1.0, 0.0], [0.0, -1.0])
        normal = np.where(edge[:, None], np.stack([dr, -dz], axis=1) / safe[:, None], normal)
        return depth, normal, np.where(edge, 1.0 / safe, 0.0)

    def fixed_set_force(self, u_nodes, t, state):
        """Force (n, 2) on the candidates and its derivative dforce/du (n, 2, 2) in an
        augmented-Lagrangian step with the active set held fixed (state: ContactState):
        (lambda + k d) n on the active nodes whatever the sign, zero elsewhere;
        dforce/du = -k n n^T + (lambda + k d) kappa (I - n n^T), the last term from the
        normal turning along the rounded edge (curvature kappa; without it Newton
        converges linearly, measured on the punch)."""
        depth, normal, curvature = self.closest(u_nodes, t)
        magnitude = np.where(state.active, state.lam + self.k * depth, 0.0)
        force = magnitude[:, None] * normal
        nn = normal[:, :, None] * normal[:, None, :]
        tangential = np.eye(2)[None] - nn
        derivative = -self.k * nn + (magnitude * curvature)[:, None, None] * tangential
        derivative[~state.active] = 0.0
        return force, derivative

    def enter(self, u_nodes, t, state):
        """state with the inactive nodes that are inside the punch made active (lambda = 0),
        the others' multipliers kept: the active set of a predicted state, which is no
        equilibrium, so no Uzawa update (that one took the predictor's penetration into
        lambda: a node held 0.066 mm off the edge by a multiplier 600 times its force,
        on the coarse punch of tests/test_finite_strain.py)."""
        depth, _, _ = self.closest(u_nodes, t)
        return ContactState(state.lam, state.active | (depth > 0))

    def update(self, u_nodes, t, state):
        """The next ContactState (Uzawa update): an active node keeps lambda <- lambda + k d
        while that is positive; a node that enters the punch (d > 0) becomes active with
        lambda = 0 (its first solve is the plain penalty: starting from k d of the
        unconstrained state overshoots and the active set cycles, measured on the
        squeezed tube)."""
        depth, _, _ = self.closest(u_nodes, t)
        trial = state.lam + self.k * depth
        stays = state.active & (trial > 0)
        enters = ~state.active & (depth > 0)
        return ContactState(np.where(stays, trial, 0.0), stays | enters)


@dataclass(frozen=True)
class ContactState:
    """Augmented-Lagrangian state of the candidates: multipliers lam (n,) (force) and the
    active set (n,)."""

    lam: np.ndarray
    active: np.ndarray

    @classmethod
    def empty(cls, n):
        return cls(np.zeros(n), np.zeros(n, dtype=bool))
