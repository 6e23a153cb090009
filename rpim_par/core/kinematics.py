"""What a model is kinematically: the dimension, the Voigt strain components and the
strain-displacement operator built from shape-function gradients.

Every model-dependent literal of the solver comes from here (DOFs per node, block
size, strain components, the volumetric identity, the ring weight 2 pi r of
axisymmetry), so that a new model (e.g. a 3D solid) is one more entry of MODELS.

Voigt order: plane [xx, yy, xy]; axisymmetric (x = r, y = z) [rr, zz, tt, rz];
solid [xx, yy, zz, yz, xz, xy]; engineering shear strains.  Local DOF order at a point
with n support nodes: [u_0(1), ..., u_{dim-1}(1), ..., u_0(n), ..., u_{dim-1}(n)].
"""

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Kinematics:
    """dim: spatial dimension = DOFs per node (= the PETSc block size);
    strains: Voigt strain names; normal: (axis of each normal component, its row);
    shear: ((axis a, axis b), row) of each engineering shear strain; hoop: row of
    u_r / r in axisymmetry, else None; stored: names of the stored stress components
    (plane strain adds sigma_zz)."""

    model: str
    dim: int
    strains: tuple
    normal: tuple
    shear: tuple
    hoop: int = None
    stored: tuple = None

    @property
    def gradients(self):
        """Components (i, j) of the 3 x 3 displacement gradient H = F - I that the
        displacement field moves, in the row order of gradient_operator: du_i / dX_j
        (in-plane in 2D, all nine in 3D), then in axisymmetry the hoop stretch u_r / R at (2, 2) (plane
        strain: H[2, 2] = 0; x = r, y = z, 2 = theta)."""
        comps = tuple((i, j) for i in range(self.dim) for j in range(self.dim))
        if self.hoop is not None:
            comps += ((2, 2),)
        return comps

    def gradient_operator(self, grad, phi=None, r=None):
        """G (npoints, len(gradients), dim n): G u = the displacement-gradient
        components at points, from shape-function gradients (npoints, n, dim); in
        axisymmetry also phi (npoints, n) and r (npoints,) > 0 for u_r / R."""
        npts, n, _ = grad.shape
        comps = self.gradients
        g = np.zeros((npts, len(comps), self.dim * n))
        for row, (i, j) in enumerate(comps):
            if i < self.dim:
                g[:, row, i::self.dim] = grad[:, :, j]
            else:
                g[:, row, 0::self.dim] = phi / r[:, None]
        return g

    def deformation_gradient(self, h):
        """F (npoints, 3, 3) = I + H from the gradient components h (npoints, len(gradients))."""
        F = np.broadcast_to(np.eye(3), (len(h), 3, 3)).copy()
        for row, (i, j) in enumerate(self.gradients):
            F[:, i, j] += h[:, row]
        return F

    @property
    def n_strain(self):
        return len(self.strains)

    @property
    def axisymmetric(self):
        return self.hoop is not None

    @property
    def stored_stress(self):
        return self.stored or self.strains

    @property
    def identity(self):
        """Voigt identity m (n_strain,): m . eps is the volumetric strain."""
        m = np.zeros(self.n_strain)
        m[[row for _, row in self.normal]] = 1.0
        if self.hoop is not None:
            m[self.hoop] = 1.0
        return m

    def dofs(self, node):
        """Global DOFs (..., dim) of solver node indices `node` (-1 stays -1)."""
        node = np.asarray(node)
        out = self.dim * node[..., None] + np.arange(self.dim)
        return np.where(node[..., None] >= 0, out, -1)

    def ring_weight(self, points):
        """Integration weight factor (npoints,): 2 pi r in axisymmetry (every integral
        over the whole ring, so reactions are total forces), else 1."""
        if self.hoop is None:
            return np.ones(len(points))
        return 2.0 * np.pi * points[:, 0]

    def tensor(self, voigt):
        """(dim, dim) tensors (npoints, dim, dim) from Voigt stresses (npoints,
        n_strain) (the hoop component, out of plane, is left out)."""
        t = np.zeros((len(voigt), self.dim, self.dim))
        for axis, row in self.normal:
            t[:, axis, axis] = voigt[:, row]
        for (a, c), row in self.shear:
            t[:, a, c] = t[:, c, a] = voigt[:, row]
        return t

    def strain_operator(self, grad, phi=None, r=None):
        """B (npoints, n_strain, dim n) from gradients (npoints, n, dim); axisymmetry
        also needs phi (npoints, n) and r (npoints,) > 0 for the hoop row."""
        npts, n, _ = grad.shape
        b = np.zeros((npts, self.n_strain, self.dim * n))
        for axis, row in self.normal:
            b[:, row, axis::self.dim] = grad[:, :, axis]
        for (a, c), row in self.shear:
            b[:, row, a::self.dim] = grad[:, :, c]
            b[:, row, c::self.dim] = grad[:, :, a]
        if self.hoop is not None:
            b[:, self.hoop, 0::self.dim] = phi / r[:, None]
        return b

    def strain(self, grad, index, displacement, phi=None, r=None):
        """Voigt strain (npoints, n_strain) at points from nodal displacements (N, dim);
        in axisymmetry on the axis (r = 0) e_tt = e_rr."""
        safe = np.where(index >= 0, index, 0)
        u = displacement[safe]  # (npoints, n, dim)
        du = np.einsum("pnc,pnk->pck", u, grad)  # du[:, c, k] = d u_c / d x_k
        eps = np.zeros((len(index), self.n_strain))
        for axis, row in self.normal:
            eps[:, row] = du[:, axis, axis]
        for (a, c), row in self.shear:
            eps[:, row] = du[:, a, c] + du[:, c, a]
        if self.hoop is not None:
            ur = np.einsum("pn,pn->p", phi, u[:, :, 0])
            on_axis = r <= 1e-12 * max(1.0, float(np.max(r, initial=0.0)))
            eps[:, self.hoop] = np.where(on_axis, du[:, 0, 0], ur / np.where(on_axis, 1.0, r))
        return eps


MODELS = {
    "plane_stress": Kinematics("plane_stress", 2, ("xx", "yy", "xy"), ((0, 0), (1, 1)), (((0, 1), 2),)),
    "plane_strain": Kinematics("plane_strain", 2, ("xx", "yy", "xy"), ((0, 0), (1, 1)), (((0, 1), 2),),
                               stored=("xx", "yy", "zz", "xy")),
    "axisymmetric": Kinematics("axisymmetric", 2, ("rr", "zz", "tt", "rz"), ((0, 0), (1, 1)), (((0, 1), 3),),
                               hoop=2),
    "solid": Kinematics("solid", 3, ("xx", "yy", "zz", "yz", "xz", "xy"), ((0, 0), (1, 1), (2, 2)),
                        (((1, 2), 3), ((0, 2), 4), ((0, 1), 5))),
}


def kinematics(model):
    """The Kinematics of `model` (a key of MODELS)."""
    try:
        return MODELS[model]
    except KeyError:
        raise ValueError(f"unknown model {model!r}") from None
