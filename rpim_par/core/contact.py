"""Frictionless contact of surface nodes with the side wall of a rigid cylindrical punch
(axisymmetric; pure numpy).

The punch occupies r < radius above its face, which moves from face_y by travel * t
(the prescribed displacement of the bonded face nodes).  A candidate node whose
current position (R + u_r, Z + u_z) is inside (r < radius and z > face) is pushed out
through the nearer of the punch's two surfaces (radially out of the side wall, or
down out of the face: only at the corner, where a node dragged down with the bonded
face sits at the face's level), by a force per node (a ring force, as every nodal
force of the axisymmetric model).  The wall is frictionless, so its force is radial
and adds nothing to the punch's axial force directly (it changes the deformation,
hence the face force).

Method: augmented Lagrangian with the active set held fixed during each Newton solve
(fixed_set_force: lambda + k d on the active nodes, a smooth problem for Newton), then
Uzawa updates of lambda and of the active set (update) until the set holds and the
penetration is below 1e-4 of the radius (parallel/newton.py).  Measured: a plain
penalty k max(d, 0) inside Newton cycles between two active sets as soon as a node
touches (squeezed tube; the punch at 2.7 mm: residuals alternating 1.8e-3 and 0.35,
penalties 30 and 1000 mean diagonals, line searches l2 and bt); so did a
variational-inequality solve (SNES vinewtonrsls, u_r >= radius - R) and a
softplus-smoothed penalty (nodes resting up to 0.35 mm off the wall, or no
convergence); starting an entering node's multiplier at k d overshoots and cycles,
starting it at 0 does not.  Limit: at the punch (cases/indentation_neohookean_contact.toml,
3,125 nodes) the step at 2.75 mm, where the first node touches, still fails: the
Newton solve with the active set fixed does not converge in 12 iterations, with
penalties of 10 and 1000 mean diagonals (not yet understood; the same step without
contact converges in 3).
"""

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class SideWallContact:
    """nodes (n,) candidate node ids (case order) and their reference coordinates
    points (n, 2); the punch radius, face_y and travel (length); k: the augmented
    Lagrangian's penalty stiffness (force / length)."""

    nodes: np.ndarray
    points: np.ndarray
    radius: float
    face_y: float
    travel: float
    k: float

    def face(self, t):
        return self.face_y + self.travel * t

    def _gaps(self, u_nodes, t):
        r = self.points[:, 0] + u_nodes[:, 0]
        z = self.points[:, 1] + u_nodes[:, 1]
        to_wall, to_face = self.radius - r, z - self.face(t)
        return to_wall, to_face, to_face > 0, to_wall <= to_face

    def depth(self, u_nodes, t, through_wall):
        """Depth (n,) below the wall (through_wall) or the face, negative outside."""
        to_wall, to_face, _, _ = self._gaps(u_nodes, t)
        return np.where(through_wall, to_wall, to_face)

    def fixed_set_force(self, u_nodes, t, state):
        """Force (n, 2) and stiffness (n, 2) of an augmented-Lagrangian step with the
        active set held fixed (state: ContactState): lambda + k d on the active nodes,
        in the direction of their surface, whatever the sign (so that Newton sees a
        smooth problem); zero elsewhere."""
        d = self.depth(u_nodes, t, state.wall)
        magnitude = np.where(state.active, state.lam + self.k * d, 0.0)
        force = np.zeros((len(d), 2))
        stiffness = np.zeros((len(d), 2))
        force[:, 0] = np.where(state.wall, magnitude, 0.0)
        force[:, 1] = np.where(state.wall, 0.0, -magnitude)
        stiffness[:, 0] = np.where(state.active & state.wall, self.k, 0.0)
        stiffness[:, 1] = np.where(state.active & ~state.wall, self.k, 0.0)
        return force, stiffness

    def update(self, u_nodes, t, state):
        """The next ContactState (Uzawa update): an active node keeps lambda <- lambda + k d
        while that is positive (above the face); a node that enters the punch becomes
        active with lambda = 0 (its first solve is the plain penalty: starting from
        k d of the unconstrained state overshoots and the active set cycles, measured
        on the squeezed tube); each node's surface is the nearer one when it enters."""
        to_wall, to_face, above, wall = self._gaps(u_nodes, t)
        wall = np.where(state.active, state.wall, wall)  # an active node keeps its surface
        d = np.where(wall, to_wall, to_face)
        trial = state.lam + self.k * d
        stays = state.active & above & (trial > 0)
        enters = ~state.active & above & (d > 0)
        active = stays | enters
        return ContactState(np.where(stays, trial, 0.0), active, wall)


@dataclass(frozen=True)
class ContactState:
    """Augmented-Lagrangian state of the candidates: multipliers lam (n,) (force), the
    active set (n,) and whether each pushes through the wall (else the face) (n,)."""

    lam: np.ndarray
    active: np.ndarray
    wall: np.ndarray

    @classmethod
    def empty(cls, n):
        return cls(np.zeros(n), np.zeros(n, dtype=bool), np.ones(n, dtype=bool))
