"""Spatially coherent orderings of points (used to partition nodes over ranks)."""

import numpy as np

BITS = 16  # bits per axis in 2D (kept: the partition of every 2D run depends on it)


def bits_per_axis(dim):
    """Quantisation bits per axis: 16 in 2D, else as many as fit a non-negative
    int64 key (63 // dim: 21 in 3D)."""
    return BITS if dim == 2 else 63 // dim


def hilbert_keys(points, lower, upper):
    """Hilbert-curve index (npoints,) int64 of points (npoints, dim), dim >= 2, in the
    box [lower, upper]; points close on the curve are close in space.  Each axis is
    quantised to bits_per_axis(dim) bits, then mapped by Skilling's transpose
    algorithm (J. Skilling, "Programming the Hilbert curve", AIP Conf. Proc. 707,
    2004), vectorised over the points.  In 2D it gives the same keys as the
    quadrant-rotation loop used before (checked bit for bit by tests/test_core.py)."""
    points = np.asarray(points, dtype=float)
    dim = points.shape[1]
    bits = bits_per_axis(dim)
    side = 1 << bits
    span = np.where(upper > lower, upper - lower, 1.0)
    q = np.clip(((points - lower) / span * (side - 1)).astype(np.int64), 0, side - 1)
    return lattice_hilbert_keys(q)


# Points per block of lattice_hilbert_keys: its ~10 temporaries per bit level are
# then 128 kB each, kept in cache and served by the heap however malloc is set up
# (whole-array temporaries of 10^6 points are 8 MB each: with the mmap threshold
# fixed at 1 MB, core/allocator.compact_heap, every one was mapped and faulted in
# afresh, 1.0 of the 3.2 GB faulted in a 1-rank run of scaling/indentation_0200k).
# Measured, 10^6 random lattice points, best of 3 (glibc's default malloc): 2D 0.129
# s whole, 0.068 s by blocks; 3D 0.242 / 0.133 s; with compact_heap's settings 0.070
# / 0.140 s by blocks.
KEY_BLOCK = 16384


def lattice_hilbert_keys(q):
    """Hilbert keys (npoints,) of integer lattice points q (npoints, dim), each axis
    in [0, 2^bits_per_axis(dim)): hilbert_keys after its quantisation (by blocks of
    KEY_BLOCK points; the keys do not depend on the blocks)."""
    q = np.asarray(q, dtype=np.int64)
    bits = bits_per_axis(q.shape[1])
    keys = np.empty(len(q), dtype=np.int64)
    for start in range(0, len(q), KEY_BLOCK):
        block = q[start:start + KEY_BLOCK]
        keys[start:start + len(block)] = _interleave(_axes_to_transpose(block, bits), bits)
    return keys


def _axes_to_transpose(q, bits):
    """Skilling's AxestoTranspose on integer coordinates q (npoints, dim) < 2^bits:
    the Hilbert index in transpose form, one int64 array per axis (bit b of axis i
    is bit dim*b + dim-1-i of the key)."""
    x = [q[:, i].copy() for i in range(q.shape[1])]  # contiguous columns: faster
    for level in range(bits - 1, 0, -1):  # inverse undo, from the top bit down
        p = (1 << level) - 1
        for i in range(len(x)):
            high = -((x[i] >> level) & 1)  # all ones where bit `level` of axis i is set
            x[0] ^= p & high  # bit set: invert the low bits of x0
            if i > 0:  # bit clear: exchange the low bits of x0 and xi
                t = (x[0] ^ x[i]) & p & ~high
                x[0] ^= t
                x[i] ^= t
    for i in range(1, len(x)):  # Gray encode
        x[i] ^= x[i - 1]
    t = np.zeros(len(q), dtype=np.int64)
    for level in range(bits - 1, 0, -1):
        t ^= ((1 << level) - 1) & -((x[-1] >> level) & 1)
    return [xi ^ t for xi in x]


def _interleave(x, bits):
    """Key (npoints,) from the transpose form: per bit level, most significant first,
    one bit of each axis in axis order."""
    key = np.zeros(len(x[0]), dtype=np.int64)
    for b in range(bits - 1, -1, -1):
        for xi in x:
            key <<= 1
            key |= (xi >> b) & 1
    return key


def balanced_ranges(n, nparts):
    """Start offsets (nparts + 1,) splitting n items into nparts contiguous near-equal parts."""
    return (np.arange(nparts + 1) * n) // nparts
