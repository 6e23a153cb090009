"""Batched weak-form kernels of 2D linear elasticity.

Local DOF order at a point with n support nodes: [u_x(1), u_y(1), ..., u_x(n), u_y(n)].
"""

import numpy as np


def strain_matrix(grad, phi=None, r=None):
    """B (npoints, k, 2n) from shape-function gradients (npoints, n, 2).
    Plane (phi, r None): strain [e_xx, e_yy, g_xy].  Axisymmetric (x = r, y = z):
    [e_rr, e_zz, e_tt = u_r / r, g_rz], which needs phi (npoints, n) and r (npoints,) > 0."""
    npts, n, _ = grad.shape
    axi = r is not None
    b = np.zeros((npts, 4 if axi else 3, 2 * n))
    shear = 3 if axi else 2
    b[:, 0, 0::2] = grad[:, :, 0]
    b[:, 1, 1::2] = grad[:, :, 1]
    b[:, shear, 0::2] = grad[:, :, 1]
    b[:, shear, 1::2] = grad[:, :, 0]
    if axi:
        b[:, 2, 0::2] = phi / r[:, None]
    return b


def interpolate(phi, index, values):
    """Field at points: sum_i phi_i values[index_i]; phi (npoints, n), values (N, c)."""
    safe = np.where(index >= 0, index, 0)
    return np.einsum("pn,pnc->pc", phi, values[safe])


def strain(grad, index, displacement, phi=None, r=None):
    """Voigt strain at points from nodal displacements (N, 2): (npoints, 3), or with
    phi and r the axisymmetric (npoints, 4); on the axis (r = 0) e_tt = e_rr."""
    safe = np.where(index >= 0, index, 0)
    u = displacement[safe]  # (npoints, n, 2)
    exx = np.einsum("pn,pn->p", grad[:, :, 0], u[:, :, 0])
    eyy = np.einsum("pn,pn->p", grad[:, :, 1], u[:, :, 1])
    gxy = np.einsum("pn,pn->p", grad[:, :, 1], u[:, :, 0]) + np.einsum("pn,pn->p", grad[:, :, 0], u[:, :, 1])
    if r is None:
        return np.column_stack([exx, eyy, gxy])
    ur = np.einsum("pn,pn->p", phi, u[:, :, 0])
    on_axis = r <= 1e-12 * max(1.0, float(np.max(r, initial=0.0)))
    ett = np.where(on_axis, exx, ur / np.where(on_axis, 1.0, r))
    return np.column_stack([exx, eyy, ett, gxy])
