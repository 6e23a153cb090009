"""Cell-based strain smoothing: the smoothed strain of a cell is the boundary integral

    eps~(cell) = 1/A * int_{boundary} [u_x n_x, u_y n_y, u_x n_y + u_y n_x] dGamma,

so it needs shape-function values only (no derivatives), on the cell edges.  Each
edge point has one support and one set of shape functions, shared by the two cells
on either side, so the divergence theorem holds cell by cell: a linear field is
reproduced exactly (the patch test passes to round-off), which background-cell
Gauss integration of RPIM does not achieve (see tests/test_patch.py).

The smoothing cells are the background cells split into s x s sub-cells.
"""

from dataclasses import dataclass

import numpy as np

from .quadrature import gauss_legendre


@dataclass(frozen=True)
class SmoothingGrid:
    """Regular grid of nx x ny smoothing cells on a rectangle; cell c = j * nx + i."""

    x0: float
    y0: float
    hx: float
    hy: float
    nx: int
    ny: int

    @property
    def ncells(self):
        return self.nx * self.ny

    @property
    def area(self):
        return self.hx * self.hy

    def centres(self, cells=None):
        cells = np.arange(self.ncells) if cells is None else np.asarray(cells)
        i, j = cells % self.nx, cells // self.nx
        return np.column_stack([self.x0 + (i + 0.5) * self.hx, self.y0 + (j + 0.5) * self.hy])


def smoothing_grid(rectangle, cells, subcells):
    nx, ny = cells[0] * subcells, cells[1] * subcells
    return SmoothingGrid(rectangle.x0, rectangle.y0, (rectangle.x1 - rectangle.x0) / nx,
                         (rectangle.y1 - rectangle.y0) / ny, nx, ny)


def cell_edges(grid, cells):
    """Edge ids (ncells, 4) [left, right, bottom, top] and outward normals (4, 2).
    Vertical edge (i, j) has id i * ny + j; horizontal edge (i, j) has id V + j * nx + i
    with V = (nx + 1) * ny."""
    cells = np.asarray(cells)
    i, j = cells % grid.nx, cells // grid.nx
    vert = (grid.nx + 1) * grid.ny
    ids = np.column_stack([i * grid.ny + j, (i + 1) * grid.ny + j,
                           vert + j * grid.nx + i, vert + (j + 1) * grid.nx + i])
    normals = np.array([[-1.0, 0.0], [1.0, 0.0], [0.0, -1.0], [0.0, 1.0]])
    return ids, normals


def edge_points(grid, edge_ids, order):
    """Gauss points (nedges, order, 2) and weights (nedges, order) (length) on edges."""
    xg, wg = gauss_legendre(order)
    edge_ids = np.asarray(edge_ids)
    vert = (grid.nx + 1) * grid.ny
    is_v = edge_ids < vert
    pts = np.empty((len(edge_ids), order, 2))
    wts = np.empty((len(edge_ids), order))
    iv, jv = edge_ids // grid.ny, edge_ids % grid.ny
    h = edge_ids - vert
    jh, ih = h // grid.nx, h % grid.nx
    # vertical edges: x fixed, y along the edge
    x_v = grid.x0 + iv * grid.hx
    y_v = grid.y0 + (jv[:, None] + 0.5 * (1.0 + xg[None, :])) * grid.hy
    # horizontal edges: y fixed, x along the edge
    x_h = grid.x0 + (ih[:, None] + 0.5 * (1.0 + xg[None, :])) * grid.hx
    y_h = grid.y0 + jh * grid.hy
    pts[..., 0] = np.where(is_v[:, None], x_v[:, None], x_h)
    pts[..., 1] = np.where(is_v[:, None], y_v, y_h[:, None])
    wts[:] = np.where(is_v[:, None], 0.5 * grid.hy * wg[None, :], 0.5 * grid.hx * wg[None, :])
    return pts, wts
