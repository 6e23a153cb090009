"""Spatially coherent orderings of points (used to partition nodes over ranks)."""

import numpy as np

BITS = 16


def hilbert_keys(points, lower, upper):
    """Hilbert-curve index (npoints,) int64 of 2D points in the box [lower, upper];
    points close on the curve are close in space."""
    span = np.where(upper > lower, upper - lower, 1.0)
    side = 1 << BITS
    q = np.clip(((points - lower) / span * (side - 1)).astype(np.int64), 0, side - 1)
    x, y = q[:, 0].copy(), q[:, 1].copy()
    key = np.zeros(len(points), dtype=np.int64)
    s = side >> 1
    while s > 0:
        rx = (x & s) > 0
        ry = (y & s) > 0
        key += s * s * ((3 * rx) ^ ry)
        # rotate the quadrant so that the curve stays continuous
        flip = ~ry
        swap_x = np.where(flip & rx, s - 1 - x, x)
        swap_y = np.where(flip & rx, s - 1 - y, y)
        x = np.where(flip, swap_y, swap_x)
        y = np.where(flip, swap_x, swap_y)
        x &= s - 1  # keep the lower bits only (bits above s are already encoded)
        y &= s - 1
        s >>= 1
    return key


def balanced_ranges(n, nparts):
    """Start offsets (nparts + 1,) splitting n items into nparts contiguous near-equal parts."""
    return (np.arange(nparts + 1) * n) // nparts
