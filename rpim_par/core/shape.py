"""RPIM shape functions and their first derivatives, batched over evaluation points.

For a point x with support nodes x_1..x_n, radial basis R and monomials p (m terms),
the moment matrix and right-hand side are (local coordinates xi = (x_i - x) / d_c)

    G = [[R0, P0], [P0^T, 0]],   R0_ij = R(|xi_i - xi_j|),   P0_ik = p_k(xi_i),
    G [phi; b] = [R(x); p(x)],   G [dphi; db] = [dR(x); dp(x)],

so the shape functions phi (n,) and their gradients (n, dim) come out of one
batched solve.  Supports of different size are padded: a padded node gets an
identity row in G and a zero right-hand side, hence phi = 0 there exactly.
"""

from dataclasses import dataclass

import numpy as np

from ..errors import NumericalError
from . import polynomial

# Relative residual of the moment-matrix solve above which the matrix is deemed
# too ill-conditioned to trust (double precision gives ~1e-14 on healthy supports).
RESIDUAL_TOLERANCE = 1e-8
# |sum(phi) - 1| above which a basis with a constant term no longer reproduces constants.
UNITY_TOLERANCE = 1e-6


@dataclass(frozen=True)
class ShapeFunctions:
    """phi: (npoints, n); grad: (npoints, n, dim) in 1/length; zero for padded entries."""

    phi: np.ndarray
    grad: np.ndarray


def _describe(point, count):
    coords = ", ".join(f"{c:.6g}" for c in point)
    return f"evaluation point ({coords}) with {int(count)} support nodes"


def shape_functions(points, nodes, supports, basis, degree):
    """RPIM shape functions at `points` (npoints, 2) for `supports` (core.support.Supports)."""
    points = np.asarray(points, dtype=float)
    index = supports.index
    npts, n = index.shape
    m = polynomial.n_terms(degree)
    if npts == 0:
        return ShapeFunctions(np.zeros((0, n)), np.zeros((0, n, 2)))
    too_small = supports.count < max(m, 1)
    if np.any(too_small):
        i = int(np.flatnonzero(too_small)[0])
        raise NumericalError(
            f"the moment matrix is singular at the {_describe(points[i], supports.count[i])}: "
            f"a '{degree}' polynomial needs at least {m} nodes in the support"
        )
    valid = index >= 0
    dc = supports.dc[:, None, None]
    xi = (nodes[np.where(valid, index, 0)] - points[:, None, :]) / dc  # (npts, n, 2)
    xi = np.where(valid[..., None], xi, 0.0)

    diff = xi[:, :, None, :] - xi[:, None, :, :]
    r0, _ = basis(np.einsum("pijk,pijk->pij", diff, diff))
    pair = valid[:, :, None] & valid[:, None, :]
    eye = np.eye(n, dtype=bool)[None]
    r0 = np.where(pair, r0, np.where(eye, 1.0, 0.0))

    s = np.einsum("pik,pik->pi", xi, xi)
    r_val, r_der = basis(s)
    r_grad = -2.0 * r_der[..., None] * xi  # d/dx_eval of R(|x_i - x|) in xi units
    r_val = np.where(valid, r_val, 0.0)
    r_grad = np.where(valid[..., None], r_grad, 0.0)

    g = np.zeros((npts, n + m, n + m))
    g[:, :n, :n] = r0
    rhs = np.zeros((npts, n + m, 3))
    rhs[:, :n, 0] = r_val
    rhs[:, :n, 1:] = r_grad
    if m:
        p0 = np.where(valid[..., None], polynomial.monomials(xi, degree), 0.0)
        g[:, :n, n:] = p0
        g[:, n:, :n] = np.swapaxes(p0, 1, 2)
        p_val, p_grad = polynomial.monomials_at_origin(degree)
        rhs[:, n:, 0] = p_val
        rhs[:, n:, 1:] = p_grad

    try:
        sol = np.linalg.solve(g, rhs)
    except np.linalg.LinAlgError:
        sol = None
    bad = _bad_points(g, rhs, sol, n, m)
    if bad.size:
        i = int(bad[0])
        raise NumericalError(
            f"the moment matrix is singular or ill-conditioned at the "
            f"{_describe(points[i], supports.count[i])} "
            "(coincident or collinear nodes, or too few nodes for the polynomial terms)"
        )
    phi = sol[:, :n, 0]
    grad = sol[:, :n, 1:] / dc
    return ShapeFunctions(phi, grad)


def _bad_points(g, rhs, sol, n, m):
    """Indices of points whose moment-matrix solve cannot be trusted."""
    if sol is None:  # some matrix in the batch is exactly singular: find which
        bad = []
        for i in range(g.shape[0]):
            try:
                np.linalg.solve(g[i], rhs[i])
            except np.linalg.LinAlgError:
                bad.append(i)
        return np.asarray(bad, dtype=int)
    finite = np.all(np.isfinite(sol), axis=(1, 2))
    resid = np.einsum("pij,pjk->pik", g, np.where(np.isfinite(sol), sol, 0.0)) - rhs
    scale = np.abs(g).max(axis=(1, 2)) * np.abs(sol).max(axis=(1, 2)) + np.abs(rhs).max(axis=(1, 2))
    rel = np.abs(resid).max(axis=(1, 2)) / np.where(scale > 0, scale, 1.0)
    ok = finite & (rel < RESIDUAL_TOLERANCE)
    if m:
        ok &= np.abs(sol[:, :n, 0].sum(axis=1) - 1.0) < UNITY_TOLERANCE
    return np.flatnonzero(~ok)
