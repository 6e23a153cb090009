"""Background-cell Gauss quadrature over a box (2D or 3D) and Gauss quadrature on its
sides (lines in 2D, faces in 3D)."""

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Quadrature:
    """points: (npoints, dim); weights: (npoints,) area/volume (or length/area on a
    side) weights; normals: (npoints, dim) outward unit normals on a side, else None."""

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


def _tensor_rule(lo, hi, cells, order):
    """Tensor product of the 1D rules: points (npoints, len(lo)), weights (npoints,)."""
    rules = [_line_rule(a, b, n, order) for a, b, n in zip(lo, hi, cells)]
    pts = np.meshgrid(*[p for p, _ in rules], indexing="ij")
    wts = np.meshgrid(*[w for _, w in rules], indexing="ij")
    return np.column_stack([p.ravel() for p in pts]), np.prod([w.ravel() for w in wts], axis=0)


def cell_quadrature(box, cells, order):
    """Tensor Gauss rule of `order` points per direction on `cells` = (nx, ny[, nz])
    equal cells of the box."""
    pts, wts = _tensor_rule(box.lower, box.upper, cells, order)
    return Quadrature(pts, wts)


def side_quadrature(box, side, nseg, order):
    """Gauss rule on one side of the box (core.geometry: 'left', 'right', 'bottom',
    'top', in 3D also 'front', 'back'): nseg segments (2D), or nseg = the cells
    (n_a, n_b) along the face's two axes in increasing axis order (3D)."""
    try:
        axis, value = box.side_coordinate(side)
    except KeyError:
        raise ValueError(f"unknown side {side!r}") from None
    others = [a for a in range(box.dim) if a != axis]
    counts = np.atleast_1d(nseg)
    counts = np.broadcast_to(counts, (len(others),))
    t, w = _tensor_rule([box.lower[a] for a in others], [box.upper[a] for a in others], counts, order)
    pts = np.empty((len(w), box.dim))
    pts[:, axis] = value
    pts[:, others] = t
    return Quadrature(pts, w, np.tile(box.side_normal(side), (len(w), 1)))
