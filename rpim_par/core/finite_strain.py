"""Total-Lagrangian finite-strain assembly of a hyperelastic law over cached chunks
of displacement-gradient operators (pure numpy/scipy).

At each integration unit the displacement gradient is h = G u (core.kinematics:
the components kin.gradients of F - I, with the hoop stretch u_r / R in
axisymmetry), F = I + H, and the law gives the first Piola-Kirchhoff stress P and
A = dP/dF (core.hyperelastic).  Then

    f_int = sum_q w_q G_q^T P_q,     K = sum_q w_q G_q^T A_q G_q,

which holds the material and the geometric tangent at once.  The locking-free
(mean-dilatation) form adds, per volumetric cell V with theta_V = sum w J / W_V,
the energy W_V U(theta_V): with the cell pressure p_V = U'(theta_V) and the rows
g_V = sum_{q in V} w_q (J F^-T)_q^T G_q,

    f_int += p_V g_V^T,    K += sum_{q in V} w_q G^T (p_V d2J/dF2) G + U''/W_V g_V^T g_V.

The rank-one cell terms are the finite-strain counterpart of the projected
formulation's b_V^T kappa / W_V b_V (core.volumetric): at u = 0, g_V = b_V.
Smoothing cells compute the linear b_V as the exact boundary integral of
(2 pi r) u.n (core.strain_operators), which differs from sum w tr(H) where the hoop
stretch is taken at the cell centre (axisymmetry); the fixed linear correction
c_V = b_V - sum_q w_q I : G_q is added to theta_V W_V and to g_V, so that the small-strain
limit is the linear projected model exactly (c_V = 0 in plane strain and for Gauss
points), and c_V u / W_V vanishes with the cell size.
"""

import numpy as np
import scipy.sparse as sp

from .hyperelastic import jacobian_derivatives, reduce
from .rowsum import OwnedRows
from .volumetric import group_weights, sum_by_group


def deformation(kin, chunk, u1):
    """F (nunits, 3, 3) of a chunk at u1 = the displacement (ndof,) with a trailing 0
    (the dummy column of padded supports)."""
    h = (chunk.b @ u1).reshape(len(chunk.weights), -1)
    return kin.deformation_gradient(h)


def cell_dilatation(kin, chunks, u, groups, ngroups):
    """(theta (ngroups,) = (sum w J + c_V u) / W_V, W_V (ngroups,), c_V rows
    (ngroups, ndof + 1) or None) at the displacement u."""
    u1 = np.append(u, 0.0)
    vol = np.zeros(ngroups)
    weight = np.zeros(ngroups)
    correction = None
    for ch in chunks:
        J = np.linalg.det(deformation(kin, ch, u1))
        g = groups[ch.units]
        vol += np.bincount(g, weights=ch.weights * J, minlength=ngroups)
        weight += group_weights(ch.weights, g, ngroups)
        if ch.volume_rows is not None:
            c = sum_by_group(ch.volume_rows, g, ngroups) - _group_rows(kin, ch.b, ch.weights, _IDENTITY, g, ngroups)
            correction = c if correction is None else correction + c
    if correction is not None:
        vol += correction @ u1
    return vol / np.where(weight > 0, weight, 1.0), weight, correction


_IDENTITY = np.eye(3)[None]


def _group_rows(kin, b, weights, JQ, groups, ngroups):
    """g_V (ngroups, ncols) = sum_q w_q (J F^-T)_q^T G_q of a chunk (JQ (npts, 3, 3), or
    (1, 3, 3) the same at every point)."""
    ii = np.array([c[0] for c in kin.gradients])
    jj = np.array([c[1] for c in kin.gradients])
    vals = weights[:, None] * np.broadcast_to(JQ, (len(weights), 3, 3))[:, ii, jj]  # (npts, m)
    npts, m = vals.shape
    per_point = sp.csr_matrix((vals.ravel(), np.arange(npts * m), np.arange(0, npts * m + 1, m)),
                              shape=(npts, npts * m))
    return sum_by_group(per_point @ b, groups, ngroups)


def structural_rows(disc, chunks, rows, groups=None, ngroups=0):
    """(OwnedRows, g_V rows or None) with every entry a tangent or a g_V row can ever
    have: the products with random positive per-point tangents and J F^-T, so that no
    sum cancels.  A tangent at u = 0 has fewer entries (scipy drops products that sum
    to exactly 0, e.g. the in-plane/hoop couplings at F = I); the matrix of a Newton
    loop is created with this pattern and refilled (parallel.linalg.refill_from_csr)."""
    kin, ndof = disc.kin, disc.ndof
    m = len(kin.gradients)
    rng = np.random.default_rng(0)
    owned = OwnedRows(rows[0], rows[1], ndof, disc.dim)
    g_rows = sp.csr_matrix((ngroups, ndof + 1)) if groups is not None else None
    for ch in chunks:
        n = len(ch.weights)
        owned.add_product(ch.b, np.ones(n), 1.0 + rng.random((n, m, m)))
        if groups is not None:
            JQ = 1.0 + rng.random((n, 3, 3))
            g_rows = g_rows + _group_rows(kin, ch.b, np.ones(n), JQ, groups[ch.units], ngroups)
            if ch.volume_rows is not None:  # the correction rows c_V
                vr = ch.volume_rows.copy()
                vr.data = 1.0 + rng.random(vr.nnz)
                g_rows = g_rows + sum_by_group(vr, groups[ch.units], ngroups)
    if groups is not None:
        owned.add_product(g_rows.tocsr(), np.ones(ngroups), np.ones((1, 1)))
        g_rows = g_rows[:, :ndof].tocsr()
    return owned, g_rows


def tangent_and_residual(disc, chunks, law, u, rows, groups=None, ngroups=0, condense=0.0, cell_pressure=None,
                         tangent=True):
    """Tangent rows (core.rowsum.OwnedRows of the DOF rows [rows[0], rows[1])) and the
    internal force f_int (ndof,) of this rank's units at the displacement u (ndof,,
    solver numbering), for the chunks of displacement-gradient operators (b = G).

    With volumetric groups (groups: group of each unit, ngroups), the mean-dilatation
    part: the cell bulk modulus `condense` acts on theta_V (its rank-one term goes into
    the rows) and cell_pressure (ngroups,), if given, is an extra pressure per cell
    (the mixed form's unknowns).  Returns (rows, f_int, volumetric) with volumetric =
    None or dict(theta, weights, rows=g_V (ngroups, ndof) CSR, pressure p_V).
    tangent=False: the residual only (rows stay empty)."""
    kin, ndof = disc.kin, disc.ndof
    owned = OwnedRows(rows[0], rows[1], ndof, disc.dim)
    f = np.zeros(ndof)
    u1 = np.append(u, 0.0)
    vol = None
    if groups is not None:
        theta, W, g_rows = cell_dilatation(kin, chunks, u, groups, ngroups)
        p_cells = condense * (theta - 1.0) + (0.0 if cell_pressure is None else cell_pressure)
        if g_rows is not None:  # the internal force of the correction rows: p_V c_V
            f += np.asarray(g_rows.T @ p_cells).ravel()[:ndof]
    for ch in chunks:
        F = deformation(kin, ch, u1)
        P, A, _ = law.evaluate(F)
        if groups is not None:
            _, JQ, d2J = jacobian_derivatives(F)
            p = p_cells[groups[ch.units]]
            P = P + p[:, None, None] * JQ
            A = A + p[:, None, None, None, None] * d2J
            rows_g = _group_rows(kin, ch.b, ch.weights, JQ, groups[ch.units], ngroups)
            g_rows = rows_g if g_rows is None else g_rows + rows_g
        P_red, A_red = reduce(kin, P, A)
        if tangent:
            owned.add_product(ch.b, ch.weights, A_red)
        f += np.asarray(ch.b.T @ (ch.weights[:, None] * P_red).ravel()).ravel()[:ndof]
    if groups is not None:
        g_rows = g_rows if g_rows is not None else sp.csr_matrix((ngroups, ndof + 1))
        if tangent and condense > 0:  # U''(theta) / W_V g_V^T g_V
            used = W > 0
            scale = np.where(used, condense / np.where(used, W, 1.0), 0.0)
            owned.add_product(g_rows.tocsr(), scale, np.ones((1, 1)))
        vol = {"theta": theta, "weights": W, "rows": g_rows[:, :ndof].tocsr(), "pressure": p_cells}
    return owned, f, vol


def nodal_deformation(kin, grad, phi, index, u, r):
    """F (npoints, 3, 3) at points from nodal displacements u (N, dim) (case order,
    `index` the support node ids, grad (npoints, n, dim), phi (npoints, n)); in
    axisymmetry the hoop stretch 1 + u_r / R, on the axis (R = 0) 1 + du_r / dR."""
    safe = np.where(index >= 0, index, 0)
    un = u[safe]  # (npoints, n, dim)
    du = np.einsum("pnc,pnk->pck", un, grad)
    F = np.broadcast_to(np.eye(3), (len(index), 3, 3)).copy()
    F[:, :kin.dim, :kin.dim] += du
    if kin.hoop is not None:
        ur = np.einsum("pn,pn->p", phi, un[:, :, 0])
        on_axis = r <= 1e-12 * max(1.0, float(np.max(r, initial=0.0)))
        F[:, 2, 2] += np.where(on_axis, du[:, 0, 0], ur / np.where(on_axis, 1.0, r))
    return F
