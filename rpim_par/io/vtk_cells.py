"""Cells that draw a 3D node set as a body (for the .vtu only: the solver uses no mesh).

Nodes that are the corners of hexahedra get those hexahedra (VTK_HEXAHEDRON, corner
order of VTK: the lower face counter-clockwise seen from +z, then the upper face):
  generator "grid":   the cells between neighbouring nodes of the tensor grid
                      (core.nodes.grid numbering: x fastest, then y, then z);
  generator "octree": the leaf cells of the tree, rebuilt by core.octree.graded_leaves
                      from the case's parameters (graded_nodes made the nodes as their
                      corners); a corner of a small leaf on the face of a larger one
                      (a hanging node) makes the mesh non-conforming there, which
                      ParaView draws as well.
Other node sets (jittered, file) get the Delaunay tetrahedra, positively oriented.
"""

import numpy as np

from ..core import octree
from . import vtk

# VTK hexahedron corners as 0/1 offsets along (x, y, z)
HEX_CORNERS = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0],
                        [0, 0, 1], [1, 0, 1], [1, 1, 1], [0, 1, 1]], dtype=np.int64)
# the same cell, orientation reversed: a hexahedron's lower and upper faces swapped,
# a tetrahedron's first two corners
_FLIP = {8: [4, 5, 6, 7, 0, 1, 2, 3], 4: [1, 0, 2, 3]}


def body_cells(case, points):
    """Cells (ncells, 8) hexahedra or (ncells, 4) tetrahedra of the nodes `points`
    (N, 3) of `case`, every one positively oriented."""
    spec = case.nodes
    hexes = None
    if spec.generator == "grid" and np.prod(spec.n) == len(points):
        hexes = grid_hexahedra(spec.n)
    elif spec.generator == "octree":
        leaves = octree.graded_leaves(case.geometry, spec.h0[0], spec.slope, spec.focus, spec.h_max)
        hexes = octree_hexahedra(leaves, points, case.geometry)
    if hexes is None:
        return positive_tetrahedra(points, vtk.triangulate(points))
    return hexes


def grid_hexahedra(n):
    """(prod(n - 1), 8) node ids of the cells of a tensor grid of n = (nx, ny, nz) nodes."""
    nx, ny, nz = n
    k, j, i = np.meshgrid(np.arange(nz - 1), np.arange(ny - 1), np.arange(nx - 1), indexing="ij")
    lower = np.stack([i.ravel(), j.ravel(), k.ravel()], axis=1)
    c = lower[:, None, :] + HEX_CORNERS[None, :, :]
    return c[..., 0] + nx * (c[..., 1] + ny * c[..., 2])


def octree_hexahedra(leaves, points, box):
    """(nleaves, 8) node ids of the leaves [(lower corners (m, 3), sizes (3,))] of a
    tree on `box` whose corners are the nodes `points` (N, 3); None if a corner is
    not a node."""
    leaves = [(c, s) for c, s in leaves if len(c)]
    fine = np.min([s for _, s in leaves], axis=0)  # every corner lies on the finest leaves' lattice
    width = int(np.rint(box.lengths / fine).max()) + 1
    corners = np.concatenate([c[:, None, :] + HEX_CORNERS[None, :, :] * s for c, s in leaves])

    def key(x):  # one int64 per lattice point
        i = np.rint((x - np.asarray(box.lower)) / fine).astype(np.int64)
        return (i[..., 0] * width + i[..., 1]) * width + i[..., 2]

    node_key, corner_key = key(points), key(corners)
    order = np.argsort(node_key)
    pos = np.minimum(np.searchsorted(node_key, corner_key, sorter=order), len(order) - 1)
    ids = order[pos]
    return ids if np.array_equal(node_key[ids], corner_key) else None


def positive_tetrahedra(points, tets):
    """The tetrahedra (ntet, 4) with two corners swapped where the volume is negative."""
    d = points[tets[:, 1:]] - points[tets[:, :1]]
    return np.where((np.linalg.det(d) < 0)[:, None], tets[:, _FLIP[4]], tets)


def reflected(cells):
    """The cells of a reflected copy of the points, reordered to stay positively
    oriented (a reflection reverses the orientation)."""
    return cells[:, _FLIP[cells.shape[1]]]
