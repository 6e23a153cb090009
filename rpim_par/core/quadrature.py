"""Background-cell Gauss quadrature over a rectangle and Gauss line quadrature on its sides."""

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Quadrature:
    """points: (npoints, 2); weights: (npoints,) area (or length) weights;
    normals: (npoints, 2) outward unit normals for line quadrature, else None."""

    points: np.ndarray
    weights: np.ndarray
    normals: np.ndarray = None

    def __len__(self):
        return self.points.shape[0]


def gauss_legendre(order):
    """Gauss points and weights on [-1, 1] with `order` points."""
    return np.polynomial.legendre.leggauss(order)


def _line_rule(lo, hi, nseg, order):
    xg, wg = gauss_legendre(order)
    edges = np.linspace(lo, hi, nseg + 1)
    half = 0.5 * np.diff(edges)
    mid = 0.5 * (edges[1:] + edges[:-1])
    pts = (mid[:, None] + half[:, None] * xg[None, :]).ravel()
    wts = (half[:, None] * wg[None, :]).ravel()
    return pts, wts


def cell_quadrature(rectangle, cells, order):
    """Tensor Gauss rule of `order` points per direction on `cells` = (nx, ny) equal cells."""
    px, wx = _line_rule(rectangle.x0, rectangle.x1, cells[0], order)
    py, wy = _line_rule(rectangle.y0, rectangle.y1, cells[1], order)
    gx, gy = np.meshgrid(px, py, indexing="ij")
    weights = np.outer(wx, wy).ravel()
    return Quadrature(np.column_stack([gx.ravel(), gy.ravel()]), weights)


def side_quadrature(rectangle, side, nseg, order):
    """Gauss rule on one side ('left', 'right', 'bottom', 'top') of the rectangle, nseg segments."""
    if side in ("left", "right"):
        t, w = _line_rule(rectangle.y0, rectangle.y1, nseg, order)
        x = np.full_like(t, rectangle.x0 if side == "left" else rectangle.x1)
        pts = np.column_stack([x, t])
        normal = [-1.0, 0.0] if side == "left" else [1.0, 0.0]
    elif side in ("bottom", "top"):
        t, w = _line_rule(rectangle.x0, rectangle.x1, nseg, order)
        y = np.full_like(t, rectangle.y0 if side == "bottom" else rectangle.y1)
        pts = np.column_stack([t, y])
        normal = [0.0, -1.0] if side == "bottom" else [0.0, 1.0]
    else:
        raise ValueError(f"unknown side {side!r}")
    return Quadrature(pts, w, np.tile(normal, (len(w), 1)))
