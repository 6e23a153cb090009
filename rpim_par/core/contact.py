"""Frictionless contact of surface nodes with the side wall of a rigid cylindrical punch
(axisymmetric; pure numpy).

The punch occupies r < radius above its face, which moves from face_y by travel * t
(the prescribed displacement of the bonded face nodes).  A candidate node whose
current position (R + u_r, Z + u_z) is inside (r < radius and z > face) is pushed out
through the nearer of the punch's two surfaces by a penalty force k d (d the depth
below that surface; per node: a force on the whole ring, as every nodal force of the
axisymmetric model): radially out of the side wall, or down out of the face (only
at the corner, where a node dragged down with the bonded face sits at the face's
level; an on/off wall force there made Newton cycle).  The wall is frictionless,
so its force is radial and adds nothing to the punch's axial force directly (it
changes the deformation, hence the face force).  Node-to-surface penalty: simple, local to the
node's own DOF (the tangent gets k on the u_r diagonal of active nodes), exact in the
limit k -> infinity; the penetration left is (contact force) / k and is reported.
Limit, measured on cases/indentation_neohookean_contact.toml (3,125 nodes): once the
first surface node touches the wall (2.7 mm into the indentation) Newton cycles
between two residual levels (1.8e-3 and 0.35), with penalties of 30 and 1000 mean
diagonals and line searches l2 and bt, and the step cannot be completed; a
variational-inequality solve (PETSc SNES vinewtonrsls with the bound u_r >= radius - R,
tried) stalled as well, and a softplus-smoothed penalty either left nodes resting up
to 0.35 mm off the wall (width 1% of the radius) or did not converge on the tube
(0.1%).  The contact is verified on a squeezed tube
(tests/test_finite_strain.py) and not yet usable at the punch edge.
"""

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class SideWallContact:
    """nodes (n,) candidate node ids (case order) and their reference coordinates
    points (n, 2); the punch radius, face_y and travel (length); k: penalty stiffness
    (force / length)."""

    nodes: np.ndarray
    points: np.ndarray
    radius: float
    face_y: float
    travel: float
    k: float

    def face(self, t):
        return self.face_y + self.travel * t

    def evaluate(self, u_nodes, t):
        """(active (n,) bool, penetration (n,) >= 0, force on each node (n, 2): (k d, 0)
        through the wall or (0, -k d) through the face) at the nodal displacements
        u_nodes (n, 2) of the candidates and the load factor t."""
        r = self.points[:, 0] + u_nodes[:, 0]
        z = self.points[:, 1] + u_nodes[:, 1]
        to_wall, to_face = self.radius - r, z - self.face(t)
        active = (to_wall > 0) & (to_face > 0)
        through_wall = to_wall <= to_face
        pen = np.where(active, np.minimum(to_wall, to_face), 0.0)
        force = np.zeros((len(r), 2))
        force[:, 0] = np.where(active & through_wall, self.k * pen, 0.0)
        force[:, 1] = np.where(active & ~through_wall, -self.k * pen, 0.0)
        return active, pen, force
