"""Frictionless contact of surface nodes with the side wall of a rigid cylindrical punch
(axisymmetric; pure numpy).

The punch occupies r < radius above its face, which moves from face_y by travel * t
(the prescribed displacement of the bonded face nodes).  A candidate node whose
current position (R + u_r, Z + u_z) is inside (r < radius and z > face) is pushed out
radially by a penalty force k (radius - r) (per node: a force on the whole ring, as
every nodal force of the axisymmetric model); the wall is vertical and frictionless,
so the force is radial and adds nothing to the punch's axial force directly (it changes
the deformation, hence the face force).  Node-to-surface penalty: simple, local to the
node's own DOF (the tangent gets k on the u_r diagonal of active nodes), exact in the
limit k -> infinity; the penetration left is (contact force) / k and is reported.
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
        """(active (n,) bool, penetration (n,) >= 0, radial force on each node (n,)) at
        the nodal displacements u_nodes (n, 2) of the candidates and the load factor t."""
        r = self.points[:, 0] + u_nodes[:, 0]
        z = self.points[:, 1] + u_nodes[:, 1]
        active = (r < self.radius) & (z > self.face(t))
        pen = np.where(active, self.radius - r, 0.0)
        return active, pen, self.k * pen
