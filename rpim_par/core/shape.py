"""RPIM shape functions and their first derivatives, batched over evaluation points.

For a point x with support nodes x_1..x_n, radial basis R and monomials p (m terms),
the moment matrix and right-hand side are (local coordinates xi = (x_i - x) / d_c)

    G = [[R0, P0], [P0^T, 0]],   R0_ij = R(|xi_i - xi_j|),   P0_ik = p_k(xi_i),
    G [phi; b] = [R(x); p(x)],   G [dphi; db] = [dR(x); dp(x)],

so the shape functions phi (n,) and their gradients (n, dim) come out of one solve
per point.  Two implementations: the compiled kernel of core.shape_kernel (numba;
2D and 3D), and the numpy code below (2D), which batches the solves of points with
the same support size.  RPIM_PAR_KERNEL=numpy|numba chooses; by default the kernel
is used once a process has evaluated KERNEL_AFTER_POINTS points (below).  Both leave phi = 0 and grad = 0 on padded entries and
raise the same NumericalError for the same first bad point.
"""

from dataclasses import dataclass

import numpy as np

from ..errors import NumericalError
from . import kernel_choice, polynomial

# Relative residual of the moment-matrix solve above which the matrix is deemed
# too ill-conditioned to trust (double precision gives ~1e-14 on healthy supports).
RESIDUAL_TOLERANCE = 1e-8
# |sum(phi) - 1| above which a basis with a constant term no longer reproduces constants.
UNITY_TOLERANCE = 1e-6
# Two support nodes closer than this (in units of d_c) count as coincident.
COINCIDENT_TOLERANCE = 1e-8
# Shape functions of healthy supports stay O(1) (measured: below 20 on the graded,
# jittered node sets of cases/); a support far too wide for the nodes near the point
# (e.g. the radius rule on a strongly graded set) gives |phi| of 1e2-1e4 while still
# reproducing linear fields: its moment matrix is so ill-conditioned that the size
# depends on the LAPACK build (the point of
# tests/test_shape_functions.py::test_a_support_far_wider...: 2e4 with the numpy of
# 2026-12-15, 797 with numpy 2.4.6's, 9.9e3 with the compiled kernel).  Such
# values are rejected; the limit sits near the geometric mean of 20 and 797.
PHI_LIMIT = 1e2
# Points per batched solve of the numpy path: the moment matrices of one block
# (block x (n+m)^2 doubles) stay in cache; measured on 12-node supports, 200k points:
# 41k points/s in one block, 101k in blocks of 29,000, 138k in blocks of 4,000, 147k
# of 1,000.  The kernel stores no moment matrices and is called once for all points,
# sorted by support size so that equal sizes share its SIMD lanes.  Measured
# (benchmarks/shape_kernel.py --variants; 2D radius 1.5 / nearest 12 / radius 2.5 /
# 3D sets, thousand points/s): one call 293 / 461 / 41.5 / 69; one call per support
# size and block of BLOCK points (as below) 279 / 391 / 40.7 / 61; one call on
# unsorted points 57 / 468 / 6.8 / 11.  The sorting matters, the blocks do not.
BLOCK = 2048
# RPIM_PAR_KERNEL: 'numba' (the compiled kernel), 'numpy' (the code below), or unset:
# numpy for the first KERNEL_AFTER_POINTS points a process evaluates, the kernel after.
# Importing numba and loading the cached kernel costs 0.5-0.8 s per rank (2 ranks
# loading at once), which the kernel wins back at 13-40 us per point (nearest 12 to
# radius 2.0 supports): a small case (the 2,673-node cantilever: 10,000 points per
# rank) is faster without it (measured 2.3 s against 2.1 s for the 697-node case).
KERNEL_VARIABLE = kernel_choice.VARIABLE
KERNEL_AFTER_POINTS = 50_000
_evaluated = [0]  # points this process has evaluated with the numpy path


@dataclass(frozen=True)
class ShapeFunctions:
    """phi: (npoints, n); grad: (npoints, n, dim) in 1/length; zero for padded entries."""

    phi: np.ndarray
    grad: np.ndarray

    def subset(self, rows, width):
        """The shape functions of the points `rows`, the first `width` support
        entries (that of core.support.Supports.subset of the same rows)."""
        return ShapeFunctions(self.phi[rows, :width], self.grad[rows, :width])


def _describe(point, count):
    coords = ", ".join(f"{c:.6g}" for c in point)
    return f"evaluation point ({coords}) with {int(count)} support nodes"


def n_terms(degree, dim):
    """Monomials of the polynomial basis `degree` in `dim` dimensions (2D: those of
    core.polynomial, 0/3/6; 3D: 0/4/10)."""
    if dim == 2:
        return polynomial.n_terms(degree)
    return {"none": 0, "linear": 1 + dim, "quadratic": 1 + dim + dim * (dim + 1) // 2}[degree]


def _compiled_kernel():
    """core.shape_kernel, or the ImportError that numba (or the module) raised."""
    return kernel_choice.load("shape_kernel")


def kernel(dim=2):
    """core.shape_kernel when the shape functions use it (core.kernel_choice; unset:
    built ahead of time, or once this process has evaluated KERNEL_AFTER_POINTS
    points, or in 3D), else None for the numpy path."""
    pays = dim != 2 or _evaluated[0] >= KERNEL_AFTER_POINTS or kernel_choice.ahead_of_time("shape_kernel")
    return kernel_choice.compiled(_compiled_kernel, pays)


def shape_functions(points, nodes, supports, basis, degree):
    """RPIM shape functions at `points` (npoints, dim) for `supports` (core.support.Supports).

    Supports must be left-packed (valid ids first, then -1 padding).  dim 3 needs the
    compiled kernel.  The numpy path groups points by support size, so each batched
    solve is as small as it can be."""
    points = np.asarray(points, dtype=float)
    index = supports.index
    npts, width = index.shape
    dim = points.shape[1]
    compiled = kernel(dim)
    if compiled is None and dim != 2:
        raise ValueError(f"the numpy shape functions are 2D only (points of dimension {dim}): "
                         f"install numba or set {KERNEL_VARIABLE}=numba")
    m = n_terms(degree, dim)
    phi = np.zeros((npts, width))
    grad = np.zeros((npts, width, dim))
    if npts == 0:
        return ShapeFunctions(phi, grad)
    too_small = supports.count < max(m, 1)
    if np.any(too_small):
        i = int(np.flatnonzero(too_small)[0])
        raise NumericalError(
            f"the moment matrix is singular at the {_describe(points[i], supports.count[i])}: "
            f"a '{degree}' polynomial needs at least {m} nodes in the support"
        )
    if compiled is not None:
        bad = _with_kernel(compiled, points, nodes, supports, basis, degree, phi, grad)
        if bad is not None:
            raise _untrusted_error(points[bad], supports.count[bad])
        return ShapeFunctions(phi, grad)
    _evaluated[0] += npts
    for n in np.unique(supports.count):
        same_size = np.flatnonzero(supports.count == n)
        for start in range(0, len(same_size), BLOCK):
            rows = same_size[start:start + BLOCK]
            p, g = _fixed_size(points[rows], nodes, index[rows, :n], supports.dc[rows], basis, degree)
            if p is None:
                i = int(rows[g])
                raise _untrusted_error(points[i], n)
            phi[rows, :n] = p
            grad[rows, :n] = g
    return ShapeFunctions(phi, grad)


def _untrusted_error(point, count):
    return NumericalError(
        f"the moment matrix is singular or ill-conditioned at the "
        f"{_describe(point, count)} "
        "(coincident or collinear nodes, too few nodes for the polynomial terms, or a support "
        "far wider than the local node spacing: try support = \"nearest\" or a smaller alpha_s)"
    )


def _with_kernel(compiled, points, nodes, supports, basis, degree, phi, grad):
    """Fill phi, grad with the compiled kernel; returns None, or the point the numpy
    path would report first when some moment matrices cannot be trusted."""
    count = np.ascontiguousarray(supports.count, dtype=np.int64)
    if count.max() > supports.index.shape[1]:
        raise ValueError("a support count exceeds the width of the support index")
    # the kernel solves equal sizes side by side (equal sizes everywhere, e.g. nearest
    # supports: the stable sort is the identity)
    uniform = len(count) == 0 or count.min() == count.max()
    order = np.arange(len(count)) if uniform else np.argsort(count, kind="stable")
    status = np.zeros(len(count), dtype=np.int8)
    code, p1, p2 = compiled.basis_parameters(basis)
    compiled.shape_kernel(
        np.ascontiguousarray(points, dtype=np.float64), np.ascontiguousarray(nodes, dtype=np.float64),
        np.ascontiguousarray(supports.index, dtype=np.int64), count, order,
        np.ascontiguousarray(supports.dc, dtype=np.float64), code, p1, p2, compiled.DEGREE_CODES[degree],
        RESIDUAL_TOLERANCE, UNITY_TOLERANCE, COINCIDENT_TOLERANCE, PHI_LIMIT, phi, grad, status)
    bad = np.flatnonzero(status)
    if bad.size == 0:
        return None
    return _first_reported(bad, status[bad], count)


def _first_reported(bad, status, count):
    """Among the failed points `bad` (with their kernel status), the one the numpy
    path reports: it visits support sizes in ascending order, each in blocks of
    BLOCK points, and within a block reports coincident nodes first, then an exactly
    singular matrix, then the first other failure."""
    order = np.argsort(count, kind="stable")
    position = np.empty(len(count), dtype=np.int64)
    position[order] = np.arange(len(count))
    group_start = np.searchsorted(count[order], count[bad])
    block = (position[bad] - group_start) // BLOCK
    first = np.lexsort((bad, status, block, count[bad]))[0]
    return int(bad[first])


def _fixed_size(points, nodes, index, dc, basis, degree):
    """(phi (npts, n), grad (npts, n, 2)) for supports that all have n nodes, or
    (None, first bad point) when a moment matrix cannot be trusted."""
    npts, n = index.shape
    m = polynomial.n_terms(degree)
    xs = nodes[index]  # (npts, n, 2)
    scale = 1.0 / dc[:, None, None]
    # R0 from node-node differences only: it does not depend on the evaluation point.
    # It is symmetric, so the basis is evaluated on the pairs i < j once (the same
    # entries, bit for bit: the lower triangle's differences are the negated upper
    # ones); measured on 2,048 points, 20 / 28 nodes: 22.6 -> 12.5 / 54.0 -> 31.5 ms.
    upper, lower = np.triu_indices(n, 1)
    x, y = np.ascontiguousarray(xs[:, :, 0]), np.ascontiguousarray(xs[:, :, 1])
    dx = (np.take(x, upper, axis=1) - np.take(x, lower, axis=1)) * scale[:, :, 0]
    dy = (np.take(y, upper, axis=1) - np.take(y, lower, axis=1)) * scale[:, :, 0]
    pair_dist2 = dx * dx + dy * dy  # (npts, n (n - 1) / 2)
    del x, y, dx, dy
    # coincident nodes make G singular, yet the solve may not notice (the system
    # stays consistent): find them from the node distances directly
    if n > 1:
        coincident = pair_dist2.min(axis=1) < COINCIDENT_TOLERANCE**2
        if np.any(coincident):
            return None, int(np.flatnonzero(coincident)[0])
    g = np.zeros((npts, n + m, n + m))
    pair_value = basis.value(pair_dist2)
    del pair_dist2
    g[:, upper, lower] = pair_value
    g[:, lower, upper] = pair_value
    diag = np.arange(n)
    diag_value = basis.value(np.zeros(1))
    g[:, diag, diag] = diag_value
    r0_max = np.abs(diag_value) if n == 1 else np.maximum(np.abs(pair_value).max(axis=1), np.abs(diag_value))
    del pair_value
    xi = (xs - points[:, None, :]) * scale  # (npts, n, 2)
    r_val, r_der = basis(np.einsum("pik,pik->pi", xi, xi))
    rhs = np.zeros((npts, n + m, 3))
    rhs[:, :n, 0] = r_val
    rhs[:, :n, 1:] = -2.0 * r_der[..., None] * xi  # dR/dx in units of 1/d_c
    if m:
        p0 = polynomial.monomials(xi, degree)
        g[:, :n, n:] = p0
        g[:, n:, :n] = np.swapaxes(p0, 1, 2)
        p_val, p_grad = polynomial.monomials_at_origin(degree)
        rhs[:, n:, 0] = p_val
        rhs[:, n:, 1:] = p_grad
    try:
        sol = np.linalg.solve(g, rhs)
    except np.linalg.LinAlgError:
        return None, _first_singular(g, rhs)
    bad = _untrusted(g, rhs, sol, xi, n, m, np.broadcast_to(r0_max, (npts,)))
    if bad.size:
        return None, int(bad[0])
    return sol[:, :n, 0], sol[:, :n, 1:] / dc[:, None, None]


def _first_singular(g, rhs):
    for i in range(g.shape[0]):
        try:
            np.linalg.solve(g[i], rhs[i])
        except np.linalg.LinAlgError:
            return i
    return 0


def _untrusted(g, rhs, sol, xi, n, m, r0_max):
    """Points whose solve is not finite, leaves a large residual, or (with a
    polynomial basis) fails to reproduce constant and linear fields; r0_max (npts,):
    the largest |entry| of each point's radial block g[:, :n, :n]."""
    phi = sol[:, :n, 0]
    ok = np.all(np.isfinite(sol), axis=(1, 2))
    phi = np.where(ok[:, None], phi, 0.0)
    resid = np.matmul(g[:, :, :n], phi[:, :, None])[:, :, 0] + np.matmul(
        g[:, :, n:], np.where(ok[:, None], sol[:, n:, 0], 0.0)[:, :, None])[:, :, 0] - rhs[:, :, 0]
    scale = r0_max * np.abs(phi).max(axis=1) + np.abs(rhs[:, :, 0]).max(axis=1)
    ok &= np.abs(resid).max(axis=1) < RESIDUAL_TOLERANCE * scale
    if m:
        ok &= np.abs(phi.sum(axis=1) - 1.0) < UNITY_TOLERANCE
        ok &= np.abs(np.einsum("pn,pnk->pk", phi, xi)).max(axis=1) < UNITY_TOLERANCE
    ok &= np.abs(phi).max(axis=1) < PHI_LIMIT
    return np.flatnonzero(~ok)


def interpolate(phi, index, values):
    """Field at points: sum_i phi_i values[index_i]; phi (npoints, n), values (N, c)."""
    safe = np.where(index >= 0, index, 0)
    return np.einsum("pn,pnc->pc", phi, values[safe])
