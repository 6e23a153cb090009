"""Compiled (numba) RPIM shape functions, 2D and 3D: core.shape calls shape_kernel.

For each evaluation point the kernel gathers its support nodes (the first count[p]
ids of its row: padding is never read), scales them by 1/d_c, builds the moment
matrix G = [[R0, P0], [P0^T, 0]] and the right-hand sides [R; p(0)] and [dR; dp(0)]
(conventions of core.shape and core.rbf), solves, and runs the trust checks of
core.shape._untrusted (finite; residual relative to |R0| |phi| + |rhs|; unity and
linear reproduction; |phi| < PHI_LIMIT; coincident nodes from the node distances).
It stores nothing of size (npoints, n, n).  The dimension is that of the points.

Layout: LANES = 8 points of equal support size are solved side by side, one per
SIMD lane (core.shape passes the points sorted by support size).  Lanes never mix,
so every point gets the scalar algorithm's operations in its order.  Measured on
one core of the Xeon (AVX-512) this was written on, multiquadric, linear: 2.92 us a
point solved one at a time, 1.24 us in lanes (12-node supports); 5.73 / 2.72 us
(radius rule, 9-19 nodes); 39 / 18-21 us (radius rule, ~40 nodes).

Solver: Gaussian elimination with partial pivoting on [G | rhs], every lane with
its own pivots and row swaps, then back substitution: the algorithm of LAPACK's
dgesv behind the numpy path, so that both agree to the rounding the conditioning of
G allows.  G is symmetric but indefinite (the zero polynomial block; the
thin-plate spline's zero diagonal), so Cholesky does not apply; Householder QR
would need no pivoting but twice the flops.  A symmetric indefinite factorisation
(Bunch-Kaufman) would halve the row updates at the price of per-lane 1x1/2x2 pivot
blocks; measured, at 12 nodes the elimination takes 0.46 of 1.24 us a point, of
which pivot search and swaps 0.19, so it would save about 0.13 us (10%); at ~40
nodes the elimination is 6.8 of 13.6 us.  The basis values (0.33 us at 12 nodes)
are the other large part.

Basis values: exp and log are evaluated here (_exp, _log), so that the loops over
the n(n-1)/2 + n squared distances of a batch compile to SIMD code: 1.7 ns an
entry for exp, 4-5 ns for a multiquadric power, against 37 ns for the C library's
pow that numba calls (measured).

Monomials, in local coordinates xi: 'none' (no terms); 'linear' 1, x, y[, z];
'quadratic' adds x^2, xy, y^2 in 2D (the order of core.polynomial) and x^2, xy, xz,
y^2, yz, z^2 in 3D.  The order only affects the internal coefficients b, not phi.
"""

import math
from decimal import Context, Decimal
from fractions import Fraction

import numpy as np
from llvmlite import ir
from numba import njit, types
from numba.core import cgutils
from numba.extending import intrinsic

# the calling convention (codes and basis_parameters), numba-free for the
# ahead-of-time build (core.aot_kernels)
from .shape_kernel_abi import (  # noqa: F401  (callers read them from this module too)
    COINCIDENT, DEGREE_CODES, GAUSSIAN, MULTIQUADRIC, OK, SINGULAR, THIN_PLATE_SPLINE, UNTRUSTED, basis_parameters)
# points solved side by side, one per SIMD lane (module docstring): 8 doubles are
# one AVX-512 register (two AVX2 ones).  Measured, us a point at 12 / ~40 nodes:
# 4 lanes 1.55 / 20.5, 8 lanes 1.23 / 17.9, 16 lanes 1.20 / 19.8.
LANES = 8


# ---------------------------------------------------------------- exp and log
# ln 2 in two parts: LN2_HI has its 32 low mantissa bits cleared, so k * LN2_HI is
# exact for the |k| < 2^11 of double exponents (Cody-Waite argument reduction).
_DECIMAL = Context(prec=40)
_LN2 = _DECIMAL.ln(Decimal(2))
LN2_HI = float(np.int64(np.float64(float(_LN2)).view(np.int64) & ~np.int64(2**32 - 1)).view(np.float64))
LN2_LO = float(_DECIMAL.subtract(_LN2, Decimal(LN2_HI)))
INV_LN2 = float(_DECIMAL.divide(Decimal(1), _LN2))
SQRT2 = math.sqrt(2.0)
# exp(r) on |r| <= ln(2)/2 by its Taylor series to r^13 (relative truncation < 1e-17)
_E = tuple(float(Fraction(1, math.factorial(j))) for j in range(14))
# log(m) = 2 atanh(f), f = (m - 1)/(m + 1), |f| <= 0.172 on m in [1/sqrt 2, sqrt 2]:
# 2 sum_j f^(2j+1) / (2j+1) to j = 10 (relative truncation < 1e-18)
_L = tuple(float(Fraction(2, 2 * j + 1)) for j in range(11))


@intrinsic
def _bits(typingctx, x):
    """The IEEE bits of a double as int64 (no conversion)."""
    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], ir.IntType(64))
    return types.int64(types.float64), codegen


@intrinsic
def _double(typingctx, i):
    """The double whose IEEE bits are the int64 i."""
    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], ir.DoubleType())
    return types.float64(types.int64), codegen


# ---------------------------------------------------------------- lane operations
# Entry e of lane l of a lane array is at e * LANES + l, so LANES doubles at a time
# are one SIMD operation.  numba unrolls a loop as short as LANES into scalar code
# instead of vectorising it (its SLP vectoriser is off), so the loops of the solve
# are written here as LLVM IR on vectors of LANES doubles.  Lanes combine no values;
# each gets the IEEE operations of the scalar loop, in its order, and no fused
# multiply-add.

def _lanes(context, builder, array_type, array):
    """(data pointer, vector type) of a 1D float64 or int64 lane array."""
    data = context.make_array(array_type)(context, builder, array).data
    return data, ir.VectorType(context.get_data_type(array_type.dtype), LANES)


def _at(builder, data, vector, offset):
    """Pointer to the LANES entries data[offset:offset + LANES]."""
    return builder.bitcast(builder.gep(data, [offset]), vector.as_pointer())


def _load(builder, data, vector, offset):
    return builder.load(_at(builder, data, vector, offset), align=8)


def _store(builder, value, data, vector, offset):
    builder.store(value, _at(builder, data, vector, offset), align=8)


def _step(builder, start, t, stride):
    return builder.add(start, builder.mul(t, stride))


def _splat(builder, value, vector):
    """`value` in every lane of a vector of type `vector`."""
    first = builder.insert_element(ir.Constant(vector, None), value, ir.Constant(ir.IntType(32), 0))
    return builder.shuffle_vector(first, ir.Constant(vector, ir.Undefined),
                                  ir.Constant(ir.VectorType(ir.IntType(32), LANES), None))


@intrinsic
def _lanes_update(typingctx, dst, d, d_stride, src, s, s_stride, coef, c, count):
    """dst[d + t d_stride] -= coef[c] * src[s + t s_stride] for t < count (LANES each):
    a row update of the elimination."""
    def codegen(context, builder, signature, args):
        dst_data, vec = _lanes(context, builder, signature.args[0], args[0])
        src_data, _ = _lanes(context, builder, signature.args[3], args[3])
        coef_data, _ = _lanes(context, builder, signature.args[6], args[6])
        factor = _load(builder, coef_data, vec, args[7])
        with cgutils.for_range(builder, args[8]) as loop:
            at_dst = _step(builder, args[1], loop.index, args[2])
            product = builder.fmul(factor, _load(builder, src_data, vec, _step(builder, args[4], loop.index, args[5])))
            _store(builder, builder.fsub(_load(builder, dst_data, vec, at_dst), product), dst_data, vec, at_dst)
        return context.get_dummy_value()
    return types.void(dst, d, d_stride, src, s, s_stride, coef, c, count), codegen


@intrinsic
def _lanes_dot(typingctx, dst, d, x, a, a_stride, y, b, b_stride, count):
    """dst[d] -= x[a + t a_stride] * y[b + t b_stride], t = 0, 1, .., count - 1 in turn
    (LANES each): back substitution and residual."""
    def codegen(context, builder, signature, args):
        dst_data, vec = _lanes(context, builder, signature.args[0], args[0])
        x_data, _ = _lanes(context, builder, signature.args[2], args[2])
        y_data, _ = _lanes(context, builder, signature.args[5], args[5])
        total = cgutils.alloca_once(builder, vec)
        builder.store(_load(builder, dst_data, vec, args[1]), total)
        with cgutils.for_range(builder, args[8]) as loop:
            u = _load(builder, x_data, vec, _step(builder, args[3], loop.index, args[4]))
            v = _load(builder, y_data, vec, _step(builder, args[6], loop.index, args[7]))
            builder.store(builder.fsub(builder.load(total), builder.fmul(u, v)), total)
        _store(builder, builder.load(total), dst_data, vec, args[1])
        return context.get_dummy_value()
    return types.void(dst, d, x, a, a_stride, y, b, b_stride, count), codegen


@intrinsic
def _lanes_pivot(typingctx, a, at, stride, count, first, largest, pivot):
    """Partial pivoting in every lane: largest = max_t |a[at + t stride]| over t < count
    (the first maximum), pivot = first + its t (int64 lanes)."""
    def codegen(context, builder, signature, args):
        data, vec = _lanes(context, builder, signature.args[0], args[0])
        largest_data, _ = _lanes(context, builder, signature.args[5], args[5])
        pivot_data, ivec = _lanes(context, builder, signature.args[6], args[6])
        fabs = cgutils.get_or_insert_function(builder.module, ir.FunctionType(vec, [vec]), f"llvm.fabs.v{LANES}f64")
        best = cgutils.alloca_once(builder, vec)
        row = cgutils.alloca_once(builder, ivec)
        builder.store(builder.call(fabs, [_load(builder, data, vec, args[1])]), best)
        builder.store(ir.Constant(ivec, None), row)
        with cgutils.for_range(builder, args[3], start=ir.Constant(ir.IntType(64), 1)) as loop:
            value = builder.call(fabs, [_load(builder, data, vec, _step(builder, args[1], loop.index, args[2]))])
            greater = builder.fcmp_ordered(">", value, builder.load(best))
            builder.store(builder.select(greater, value, builder.load(best)), best)
            builder.store(builder.select(greater, _splat(builder, loop.index, ivec), builder.load(row)), row)
        zero = ir.Constant(ir.IntType(64), 0)
        _store(builder, builder.load(best), largest_data, vec, zero)
        _store(builder, builder.add(builder.load(row), _splat(builder, args[4], ivec)), pivot_data, ivec, zero)
        return context.get_dummy_value()
    return types.void(a, at, stride, count, first, largest, pivot), codegen


@intrinsic
def _lanes_swap(typingctx, a, at_k, at_i, count, pivot, row):
    """Swap a[at_k + t LANES] and a[at_i + t LANES], t < count, in the lanes whose
    pivot is `row` (the row swaps of partial pivoting)."""
    def codegen(context, builder, signature, args):
        data, vec = _lanes(context, builder, signature.args[0], args[0])
        pivot_data, ivec = _lanes(context, builder, signature.args[4], args[4])
        wanted = _splat(builder, args[5], ivec)
        mask = builder.icmp_signed("==", _load(builder, pivot_data, ivec, ir.Constant(ir.IntType(64), 0)), wanted)
        lanes = ir.Constant(ir.IntType(64), LANES)
        with cgutils.for_range(builder, args[3]) as loop:
            at_k = _step(builder, args[1], loop.index, lanes)
            at_i = _step(builder, args[2], loop.index, lanes)
            u = _load(builder, data, vec, at_k)
            v = _load(builder, data, vec, at_i)
            _store(builder, builder.select(mask, v, u), data, vec, at_k)
            _store(builder, builder.select(mask, u, v), data, vec, at_i)
        return context.get_dummy_value()
    return types.void(a, at_k, at_i, count, pivot, row), codegen


@intrinsic
def _lanes_quotient(typingctx, dst, d, x, a, y, b):
    """dst[d] = x[a] / y[b] (LANES each)."""
    def codegen(context, builder, signature, args):
        dst_data, vec = _lanes(context, builder, signature.args[0], args[0])
        x_data, _ = _lanes(context, builder, signature.args[2], args[2])
        y_data, _ = _lanes(context, builder, signature.args[4], args[4])
        value = builder.fdiv(_load(builder, x_data, vec, args[3]), _load(builder, y_data, vec, args[5]))
        _store(builder, value, dst_data, vec, args[1])
        return context.get_dummy_value()
    return types.void(dst, d, x, a, y, b), codegen


@intrinsic
def _lanes_copy(typingctx, dst, d, d_stride, src, s, s_stride, count):
    """dst[d + t d_stride] = src[s + t s_stride] for t < count."""
    def codegen(context, builder, signature, args):
        dst_data, vec = _lanes(context, builder, signature.args[0], args[0])
        src_data, _ = _lanes(context, builder, signature.args[3], args[3])
        with cgutils.for_range(builder, args[6]) as loop:
            value = _load(builder, src_data, vec, _step(builder, args[4], loop.index, args[5]))
            _store(builder, value, dst_data, vec, _step(builder, args[1], loop.index, args[2]))
        return context.get_dummy_value()
    return types.void(dst, d, d_stride, src, s, s_stride, count), codegen


def _squared_differences(accumulate):
    """The intrinsic op(dst, d, x, a, y, b, scale, count): for t < count,
    dst[d + t LANES] (+)= ((x[a] - y[b + t LANES]) * scale[0])^2."""

    @intrinsic
    def operation(typingctx, dst, d, x, a, y, b, scale, count):
        def codegen(context, builder, signature, args):
            dst_data, vec = _lanes(context, builder, signature.args[0], args[0])
            x_data, _ = _lanes(context, builder, signature.args[2], args[2])
            y_data, _ = _lanes(context, builder, signature.args[4], args[4])
            scale_data, _ = _lanes(context, builder, signature.args[6], args[6])
            zero = ir.Constant(ir.IntType(64), 0)
            lanes = ir.Constant(ir.IntType(64), LANES)
            fixed = _load(builder, x_data, vec, args[3])
            factor = _load(builder, scale_data, vec, zero)
            with cgutils.for_range(builder, args[7]) as loop:
                diff = builder.fmul(builder.fsub(fixed, _load(builder, y_data, vec, _step(builder, args[5], loop.index, lanes))), factor)
                square = builder.fmul(diff, diff)
                at = _step(builder, args[1], loop.index, lanes)
                if accumulate:
                    square = builder.fadd(_load(builder, dst_data, vec, at), square)
                _store(builder, square, dst_data, vec, at)
            return context.get_dummy_value()
        return types.void(dst, d, x, a, y, b, scale, count), codegen

    return operation


# squared distances, one coordinate at a time: the first sets, the others add
_lanes_square_first = _squared_differences(False)
_lanes_square_add = _squared_differences(True)


def _extremum(smaller, absolute):
    """The intrinsic op(dst, src, s, count): dst[0:LANES] = the min (smaller) or max of
    itself and (|.| if absolute) src[s + t LANES], t < count; NaN entries are skipped."""

    @intrinsic
    def operation(typingctx, dst, src, s, count):
        def codegen(context, builder, signature, args):
            dst_data, vec = _lanes(context, builder, signature.args[0], args[0])
            src_data, _ = _lanes(context, builder, signature.args[1], args[1])
            zero = ir.Constant(ir.IntType(64), 0)
            lanes = ir.Constant(ir.IntType(64), LANES)
            fabs = cgutils.get_or_insert_function(builder.module, ir.FunctionType(vec, [vec]), f"llvm.fabs.v{LANES}f64")
            best = cgutils.alloca_once(builder, vec)
            builder.store(_load(builder, dst_data, vec, zero), best)
            with cgutils.for_range(builder, args[3]) as loop:
                value = _load(builder, src_data, vec, _step(builder, args[2], loop.index, lanes))
                if absolute:
                    value = builder.call(fabs, [value])
                better = builder.fcmp_ordered("<" if smaller else ">", value, builder.load(best))
                builder.store(builder.select(better, value, builder.load(best)), best)
            _store(builder, builder.load(best), dst_data, vec, zero)
            return context.get_dummy_value()
        return types.void(dst, src, s, count), codegen

    return operation


_lanes_min = _extremum(True, False)
_lanes_max_abs = _extremum(False, True)


@njit(cache=True, error_model="numpy", inline="always")
def _exp(y):
    """e^y to 1 ulp for finite y; 0 below -708, inf above 709.7."""
    k = math.floor(y * INV_LN2 + 0.5)
    r = (y - k * LN2_HI) - k * LN2_LO
    p = _E[13]
    p = p * r + _E[12]
    p = p * r + _E[11]
    p = p * r + _E[10]
    p = p * r + _E[9]
    p = p * r + _E[8]
    p = p * r + _E[7]
    p = p * r + _E[6]
    p = p * r + _E[5]
    p = p * r + _E[4]
    p = p * r + _E[3]
    p = p * r + _E[2]
    p = p * r + _E[1]
    p = p * r + _E[0]
    k = min(max(k, -1022.0), 1023.0)
    value = p * _double((np.int64(k) + 1023) << 52)
    if y < -708.0:
        value = 0.0
    if y > 709.7:
        value = np.inf
    return value


@njit(cache=True, error_model="numpy", inline="always")
def _log(x):
    """ln x to 3 ulp for positive normal x (used only on x > 0)."""
    bits = _bits(x)
    exponent = np.float64((bits >> 52) - 1023)
    m = _double((bits & 0x000FFFFFFFFFFFFF) | 0x3FF0000000000000)  # in [1, 2)
    if m > SQRT2:
        m *= 0.5
        exponent += 1.0
    f = (m - 1.0) / (m + 1.0)
    f2 = f * f
    p = _L[10]
    p = p * f2 + _L[9]
    p = p * f2 + _L[8]
    p = p * f2 + _L[7]
    p = p * f2 + _L[6]
    p = p * f2 + _L[5]
    p = p * f2 + _L[4]
    p = p * f2 + _L[3]
    p = p * f2 + _L[2]
    p = p * f2 + _L[1]
    p = p * f2 + _L[0]
    return exponent * LN2_HI + (exponent * LN2_LO + f * p)


@njit(cache=True, error_model="numpy", inline="always")
def _whole_power(b, k):
    """b^k for an integer k in 0..4 (no loop, so that loops over b vectorise)."""
    value = 1.0
    if k >= 1:
        value = b
    if k >= 2:
        value *= b
    if k >= 3:
        value *= b
    if k >= 4:
        value *= b
    return value


@njit(cache=True, error_model="numpy", fastmath={"contract"})
def _radial_values(code, p1, p2, s, out, count):
    """out[:count] = f(s[:count]) of the basis (code, p1, p2) of basis_parameters.

    A power b^e (multiquadric: b = s + alpha_c^2, e = q; thin-plate spline: b = s,
    e = eta/2) is b^k b^(e - k), k = ceil(e - 1/2) in 0..4, the fraction as sqrt(b)
    or 1/sqrt(b) when e - k = +-1/2 and as exp((e - k) log b) otherwise.  Measured
    against core.rbf (numpy) over s in [0, 60] and [1e-13, 1e13]: within 2 ulp for
    q = 1.03, 1.5, 0.5, -0.5 and eta = 3, 4.001, 5; the Gaussian within 1 ulp.  One
    loop per case, so that each compiles to SIMD code."""
    if code == GAUSSIAN:
        for t in range(count):
            out[t] = _exp(-p1 * s[t])
        return
    exponent = p2 if code == MULTIQUADRIC else p1
    shift = p1 if code == MULTIQUADRIC else 0.0
    k = int(min(max(math.ceil(exponent - 0.5), 0.0), 4.0))
    frac = exponent - k
    if frac == 0.5:
        for t in range(count):
            b = s[t] + shift
            out[t] = _whole_power(b, k) * math.sqrt(b)
    elif frac == -0.5:
        for t in range(count):
            b = s[t] + shift
            out[t] = _whole_power(b, k) / math.sqrt(b)
    else:
        for t in range(count):
            b = s[t] + shift
            out[t] = _whole_power(b, k) * _exp(frac * _log(b))
    if code == THIN_PLATE_SPLINE or exponent > 0.0:  # R(0) = 0 (thin-plate spline), 0^e = 0
        for t in range(count):
            if s[t] + shift == 0.0:
                out[t] = 0.0


@njit(cache=True, error_model="numpy")
def shape_kernel(points, nodes, index, count, order, dc, code, p1, p2, degree,
                 residual_tolerance, unity_tolerance, coincident_tolerance, phi_limit,
                 phi, grad, status):
    """RPIM shape functions of every point into phi (npts, >= n) and grad (npts, >= n,
    dim) (1/length; entries past count[p] untouched), and status (npts,) int8: OK, or
    COINCIDENT / SINGULAR / UNTRUSTED (phi, grad of that point then left as they were).

    points (npts, dim), nodes (N, dim), index (npts, >= n) node ids of which the first
    count[p] are used, order (npts,) the points sorted by count (LANES points of equal
    count are solved side by side), dc (npts,) d_c; basis (code, p1, p2) from
    basis_parameters; degree a DEGREE_CODES value; tolerances as in core.shape."""
    npts, dim = points.shape
    if degree == 0:
        m = 0
    elif degree == 1:
        m = 1 + dim
    else:
        m = 1 + dim + dim * (dim + 1) // 2
    nmax = 1
    for p in range(npts):
        nmax = max(nmax, count[p])
    ncols = 1 + dim  # value, d/dx, d/dy[, d/dz]
    sizemax = nmax + m
    npairs_max = nmax * (nmax - 1) // 2
    L = LANES
    # lane arrays: entry e of lane l at e * L + l
    lane_point = np.empty(L, np.int64)
    scale = np.empty(L)
    xs = np.empty(dim * nmax * L)  # node coordinates: (d, i) at d * nmax + i
    xi = np.empty(dim * nmax * L)  # the same in local coordinates
    s = np.empty((npairs_max + nmax) * L)  # squared distances: node pairs, then point-node
    r = np.empty((npairs_max + nmax) * L)  # their basis values
    g = np.empty(sizemax * sizemax * L)  # G, kept for the residual: (i, j) at i * size + j
    aug = np.empty(sizemax * (sizemax + ncols) * L)  # [G | rhs] eliminated in place: i * w + j
    rhs = np.empty(sizemax * L)  # value column of the right-hand side
    sol = np.empty(sizemax * ncols * L)  # solution: (i, c) at i * ncols + c
    acc = np.empty(L)
    factor = np.empty(L)
    closest = np.empty(L)
    largest = np.empty(L)
    pivot = np.empty(L, np.int64)
    swap = np.zeros(sizemax, np.bool_)  # rows that some lane swaps with row k
    lane_status = np.empty(L, np.int8)
    largest_g = np.empty(L)
    largest_phi = np.empty(L)
    largest_rhs = np.empty(L)
    largest_resid = np.empty(L)
    nonfinite = np.empty(L)
    total = np.empty(L)
    moment = np.empty((dim, L))
    zeros = np.zeros(L)
    ones = np.ones(L)
    zero = np.zeros(1)
    one = np.empty(1)
    _radial_values(code, p1, p2, zero, one, np.int64(1))  # int64: one compiled version
    r_origin = one[0]
    coincident2 = coincident_tolerance * coincident_tolerance
    start = 0
    while start < npts:
        n = count[order[start]]
        used = 1
        while used < L and start + used < npts and count[order[start + used]] == n:
            used += 1
        for l in range(L):  # unused lanes repeat the batch's first point
            lane_point[l] = order[start + l] if l < used else order[start]
        size = n + m
        w = size + ncols
        npairs = n * (n - 1) // 2
        # gather the support nodes, local coordinates xi = (x_i - x) / d_c
        for l in range(L):
            p = lane_point[l]
            scale[l] = 1.0 / dc[p]
            for i in range(n):
                node = index[p, i]
                for d in range(dim):
                    xs[(d * nmax + i) * L + l] = nodes[node, d]
                    xi[(d * nmax + i) * L + l] = (nodes[node, d] - points[p, d]) * scale[l]
        # squared distances (pairs i < j in row order); coincident nodes make G
        # singular without the elimination necessarily noticing, so they are found
        # from the distances
        t = 0
        for i in range(n - 1):
            _lanes_square_first(s, t * L, xs, i * L, xs, (i + 1) * L, scale, n - 1 - i)
            for d in range(1, dim):
                _lanes_square_add(s, t * L, xs, (d * nmax + i) * L, xs, (d * nmax + i + 1) * L, scale, n - 1 - i)
            t += n - 1 - i
        for l in range(L):
            closest[l] = np.inf
        _lanes_min(closest, s, 0, npairs)
        _lanes_square_first(s, t * L, zeros, 0, xi, 0, ones, n)  # |xi|^2 = (0 - xi)^2 exactly
        for d in range(1, dim):
            _lanes_square_add(s, t * L, zeros, 0, xi, d * nmax * L, ones, n)
        _radial_values(code, p1, p2, s, r, (t + n) * L)
        # G = [[R0, P0], [P0^T, 0]]
        for l in range(L):
            largest_g[l] = abs(r_origin)
        _lanes_max_abs(largest_g, r, 0, npairs)
        t = 0
        for i in range(n):
            for l in range(L):
                g[(i * size + i) * L + l] = r_origin
            _lanes_copy(g, (i * size + i + 1) * L, L, r, t * L, L, n - 1 - i)
            _lanes_copy(g, ((i + 1) * size + i) * L, size * L, r, t * L, L, n - 1 - i)
            t += n - 1 - i
        if m:
            for i in range(n):
                for l in range(L):
                    g[(i * size + n) * L + l] = 1.0
                for d in range(dim):
                    for l in range(L):
                        g[(i * size + n + 1 + d) * L + l] = xi[(d * nmax + i) * L + l]
                if degree == 2:
                    c = n + 1 + dim
                    for d in range(dim):
                        for e in range(d, dim):
                            for l in range(L):
                                g[(i * size + c) * L + l] = xi[(d * nmax + i) * L + l] * xi[(e * nmax + i) * L + l]
                            c += 1
                for c in range(n, size):
                    for l in range(L):
                        g[(c * size + i) * L + l] = g[(i * size + c) * L + l]
            for c in range(n, size):
                for e in range(n, size):
                    for l in range(L):
                        g[(c * size + e) * L + l] = 0.0
        # [G | rhs]: rhs = [R; p(0)] and [dR/dx; dp/dxi(0)] (d/dx in units of 1/d_c)
        for i in range(size):
            _lanes_copy(aug, i * w * L, L, g, i * size * L, L, size)
            for j in range(ncols * L):
                aug[(i * w + size) * L + j] = 0.0
            for l in range(L):
                rhs[i * L + l] = 0.0
        for i in range(n):
            if code == MULTIQUADRIC:
                for l in range(L):
                    factor[l] = -2.0 * (p2 * r[(npairs + i) * L + l] / (s[(npairs + i) * L + l] + p1))
            elif code == GAUSSIAN:
                for l in range(L):
                    factor[l] = -2.0 * (-p1 * r[(npairs + i) * L + l])
            else:
                for l in range(L):
                    sq = s[(npairs + i) * L + l]
                    factor[l] = -2.0 * (p1 * r[(npairs + i) * L + l] / sq if sq > 0.0 else 0.0)
            for l in range(L):
                rhs[i * L + l] = r[(npairs + i) * L + l]
                aug[(i * w + size) * L + l] = r[(npairs + i) * L + l]
            for d in range(dim):
                for l in range(L):
                    aug[(i * w + size + 1 + d) * L + l] = factor[l] * xi[(d * nmax + i) * L + l]
        if m:
            for l in range(L):
                rhs[n * L + l] = 1.0
                aug[(n * w + size) * L + l] = 1.0
            for d in range(dim):
                for l in range(L):
                    aug[((n + 1 + d) * w + size + 1 + d) * L + l] = 1.0
        # Gaussian elimination with partial pivoting, every lane its own pivots
        for l in range(L):
            lane_status[l] = COINCIDENT if closest[l] < coincident2 else OK
        for k in range(size):
            _lanes_pivot(aug, (k * w + k) * L, w * L, size - k, k, largest, pivot)
            for l in range(L):
                if largest[l] == 0.0 and lane_status[l] == OK:
                    lane_status[l] = SINGULAR
                if pivot[l] != k:
                    swap[pivot[l]] = True
            for i in range(k + 1, size):
                if swap[i]:
                    swap[i] = False
                    _lanes_swap(aug, (k * w + k) * L, (i * w + k) * L, w - k, pivot, i)
            for i in range(k + 1, size):
                _lanes_quotient(factor, 0, aug, (i * w + k) * L, aug, (k * w + k) * L)
                _lanes_update(aug, (i * w + k + 1) * L, L, aug, (k * w + k + 1) * L, L, factor, 0, w - k - 1)
        # back substitution
        for c in range(ncols):
            for i in range(size - 1, -1, -1):
                _lanes_copy(acc, 0, L, aug, (i * w + size + c) * L, L, 1)
                _lanes_dot(acc, 0, aug, (i * w + i + 1) * L, L, sol, ((i + 1) * ncols + c) * L, ncols * L, size - i - 1)
                _lanes_quotient(sol, (i * ncols + c) * L, acc, 0, aug, (i * w + i) * L)
        # trust checks: finite, residual of the value column relative to
        # |R0| |phi| + |rhs|, reproduction of constants and linear fields, |phi| bounded
        for l in range(L):
            nonfinite[l] = 0.0
            largest_phi[l] = 0.0
            largest_rhs[l] = 0.0
            largest_resid[l] = 0.0
            total[l] = 0.0
        for j in range(size * ncols):
            for l in range(L):
                nonfinite[l] += sol[j * L + l] * 0.0  # NaN once any entry is inf or NaN
        for i in range(size):
            _lanes_copy(acc, 0, L, rhs, i * L, L, 1)
            _lanes_dot(acc, 0, g, i * size * L, L, sol, 0, ncols * L, size)
            for l in range(L):
                largest_resid[l] = max(largest_resid[l], abs(acc[l]))
                largest_rhs[l] = max(largest_rhs[l], abs(rhs[i * L + l]))
        for i in range(n):
            for l in range(L):
                value = sol[i * ncols * L + l]
                largest_phi[l] = max(largest_phi[l], abs(value))
                total[l] += value
        for d in range(dim):
            for l in range(L):
                moment[d, l] = 0.0
            for i in range(n):
                for l in range(L):
                    moment[d, l] += sol[i * ncols * L + l] * xi[(d * nmax + i) * L + l]
        for l in range(used):
            ok = nonfinite[l] == 0.0
            ok = ok and largest_resid[l] < residual_tolerance * (largest_g[l] * largest_phi[l] + largest_rhs[l])
            if m:
                ok = ok and abs(total[l] - 1.0) < unity_tolerance
                for d in range(dim):
                    ok = ok and abs(moment[d, l]) < unity_tolerance
            ok = ok and largest_phi[l] < phi_limit
            if lane_status[l] == OK and not ok:
                lane_status[l] = UNTRUSTED
            p = lane_point[l]
            status[p] = lane_status[l]
            if lane_status[l] == OK:
                for i in range(n):
                    phi[p, i] = sol[i * ncols * L + l]
                    for d in range(dim):
                        grad[p, i, d] = sol[(i * ncols + 1 + d) * L + l] / dc[p]
        start += used
