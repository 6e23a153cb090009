"""Batched weak-form kernels of 2D linear elasticity.

Local DOF order at a point with n support nodes: [u_x(1), u_y(1), ..., u_x(n), u_y(n)].
"""

import numpy as np


def strain_matrix(grad):
    """B (npoints, 3, 2n) from shape-function gradients (npoints, n, 2);
    strain = B u_local in Voigt order [e_xx, e_yy, g_xy]."""
    npts, n, _ = grad.shape
    b = np.zeros((npts, 3, 2 * n))
    b[:, 0, 0::2] = grad[:, :, 0]
    b[:, 1, 1::2] = grad[:, :, 1]
    b[:, 2, 0::2] = grad[:, :, 1]
    b[:, 2, 1::2] = grad[:, :, 0]
    return b


def stiffness_blocks(grad, D, weights):
    """Local stiffness w B^T D B: (npoints, 2n, 2n) for gradients (npoints, n, 2)."""
    b = strain_matrix(grad)
    db = np.einsum("ij,pjk->pik", D, b)
    return np.einsum("pji,pjk,p->pik", b, db, weights)


def interpolate(phi, index, values):
    """Field at points: sum_i phi_i values[index_i]; phi (npoints, n), values (N, c)."""
    safe = np.where(index >= 0, index, 0)
    return np.einsum("pn,pnc->pc", phi, values[safe])


def strain(grad, index, displacement):
    """Voigt strain (npoints, 3) at points from nodal displacements (N, 2)."""
    safe = np.where(index >= 0, index, 0)
    u = displacement[safe]  # (npoints, n, 2)
    exx = np.einsum("pn,pn->p", grad[:, :, 0], u[:, :, 0])
    eyy = np.einsum("pn,pn->p", grad[:, :, 1], u[:, :, 1])
    gxy = np.einsum("pn,pn->p", grad[:, :, 1], u[:, :, 0]) + np.einsum("pn,pn->p", grad[:, :, 0], u[:, :, 1])
    return np.column_stack([exx, eyy, gxy])
