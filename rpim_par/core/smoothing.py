"""Cell-based strain smoothing: the smoothed strain of a cell is the boundary integral

    eps~(cell) = 1/A * int_{boundary} [u_x n_x, u_y n_y, u_x n_y + u_y n_x] dGamma,

so it needs shape-function values only (no derivatives), on the cell edges.  Each
edge point has one support and one set of shape functions, shared by the cells on
either side, so the divergence theorem holds cell by cell: a linear field is
reproduced exactly (the patch test passes to round-off), which background-cell
Gauss integration of RPIM does not achieve (see tests/test_patch.py).

Smoothing cells are the leaves of a quadtree over the background cells: either a
uniform split into s x s sub-cells, or a refinement until every cell is no larger
than a given fraction of the local nodal spacing (for graded node sets).  Where a
cell borders finer cells, its side is integrated over the same segments as theirs,
so neighbouring cells always share their edge points.

In 3D (core.octree.build_tree_cells, the same tree in any dimension) the cells are
hexahedra and the "segments" are face pieces: axis-aligned rectangles stored by
their lower and upper corners (equal along the face's normal axis), integrated by
an order x order Gauss rule, each shared by the cells on either side (the
divergence theorem again holds cell by cell).
"""

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from .quadrature import gauss_legendre

MAX_LEVELS = 20


@dataclass(frozen=True)
class SmoothingCells:
    """ncells cells with nseg edge segments (3D: faces); an incidence (cell, segment,
    normal) says that the segment is part of the cell's boundary with that outward
    unit normal.

    centres (ncells, dim), areas (ncells,) (volumes in 3D); seg_start, seg_end
    (nseg, dim) (3D: a face's lower and upper corners); inc_cell, inc_seg (ninc,) and
    inc_normal (ninc, dim), sorted by cell; level, i, j (ncells,): the quadtree
    address of each cell (level 0 = the grid of cells x subcells; None in 3D);
    sizes (ncells, dim): the side lengths of each (rectangular) cell."""

    centres: np.ndarray
    areas: np.ndarray
    seg_start: np.ndarray
    seg_end: np.ndarray
    inc_cell: np.ndarray
    inc_seg: np.ndarray
    inc_normal: np.ndarray
    level: np.ndarray = None
    i: np.ndarray = None
    j: np.ndarray = None
    sizes: np.ndarray = None
    k: np.ndarray = None  # 3D: the third index of the tree address

    @property
    def ncells(self):
        return len(self.areas)

    @property
    def dim(self):
        return self.centres.shape[1]

    @cached_property
    def inc_start(self):
        """(ncells + 1,): the first incidence row of each cell (inc_cell is sorted)."""
        return np.searchsorted(self.inc_cell, np.arange(self.ncells + 1))

    def incidences(self, cells):
        """Incidence rows of the (sorted) `cells`."""
        lo = self.inc_start[cells]
        counts = self.inc_start[np.asarray(cells) + 1] - lo
        starts = np.repeat(lo - np.cumsum(counts) + counts, counts)
        return np.arange(counts.sum()) + starts


def _key(level, i, j, width):
    return (level * width + i) * width + j


@dataclass(frozen=True)
class Leaves:
    """The leaf cells of a smoothing-cell tree, without their edges (faces): enough to
    place them, to assign them to ranks and to nest them (containing_cell); a rank
    builds the edges of its own leaves only (build_cells(..., ids), octree.tree_cells).

    level (m,), index (m, dim): the tree address of each leaf; centres, sizes (m, dim);
    split: [(level, index (s, dim))] of the cells that were split; grid (dim,) the
    level-0 grid, h0 (dim,) its cell sizes, lower (dim,) the box's lower corner."""

    level: np.ndarray
    index: np.ndarray
    centres: np.ndarray
    sizes: np.ndarray
    split: list
    grid: np.ndarray
    h0: np.ndarray
    lower: np.ndarray

    @property
    def ncells(self):
        return len(self.level)

    @property
    def dim(self):
        return self.index.shape[1]

    @property
    def top(self):
        """The finest level of the whole tree (the lattice of its edge end points)."""
        return int(self.level.max()) if len(self.level) else 0

    @property
    def i(self):
        return self.index[:, 0]

    @property
    def j(self):
        return self.index[:, 1]

    @property
    def k(self):
        return self.index[:, 2] if self.dim == 3 else None


def quadtree_leaves(rectangle, cells, subcells=1, target=None, roots=None):
    """Leaves of the quadtree on the rectangle: background `cells` = (nx, ny), each
    split into subcells x subcells; with `target(points) -> sizes`, a leaf is split
    again while its larger side exceeds target(centre).  roots: bool (nx, ny), the
    level-0 cells to refine (default all); the leaves of a subset come in the order
    they have among all leaves."""
    nx, ny = cells[0] * subcells, cells[1] * subcells
    h0 = ((rectangle.x1 - rectangle.x0) / nx, (rectangle.y1 - rectangle.y0) / ny)
    (lv, ci, cj), split = _leaves(rectangle, nx, ny, h0, target, roots)
    hx, hy = h0[0] / 2.0**lv, h0[1] / 2.0**lv
    centres = np.column_stack([rectangle.x0 + (ci + 0.5) * hx, rectangle.y0 + (cj + 0.5) * hy])
    return Leaves(lv, np.column_stack([ci, cj]), centres, np.column_stack([hx, hy]),
                  [(L, np.column_stack([i, j])) for L, i, j in split], np.array([nx, ny]), np.array(h0),
                  np.array([rectangle.x0, rectangle.y0]))


def build_cells(rectangle, cells, subcells=1, target=None, ids=None, leaves=None):
    """Smoothing cells on the rectangle: the quadtree_leaves (or the given `leaves`),
    all of them or the leaves `ids` (ascending; the cells are numbered in that order).
    The edges of a subset are those of the same cells in the whole tree, in the same
    relative order, so that ranks that build their own cells share their edge points."""
    if leaves is None:
        leaves = quadtree_leaves(rectangle, cells, subcells, target)
    nx, ny = (int(x) for x in leaves.grid)
    h0 = tuple(leaves.h0)
    ids = np.arange(leaves.ncells) if ids is None else np.asarray(ids, dtype=np.int64)
    lv, ci, cj = leaves.level[ids], leaves.i[ids], leaves.j[ids]
    top = leaves.top
    width = max(nx, ny) * 2 ** (top + 1) + 2
    split = leaves.split
    split_keys = (np.sort(np.concatenate([_key(L, x[:, 0], x[:, 1], width) for L, x in split])) if split
                  else np.zeros(0, np.int64))
    hx, hy = h0[0] / 2.0**lv, h0[1] / 2.0**lv
    c, L, i_, j_, d = _sides(lv, ci, cj, nx, ny, split_keys, width)
    seg_start, seg_end, inc_seg = _segments(rectangle, L, i_, j_, d, nx, ny, h0, top)
    order = np.argsort(c, kind="stable")
    return SmoothingCells(leaves.centres[ids], hx * hy, seg_start, seg_end, c[order], inc_seg.ravel()[order],
                          _NORMALS[d[order]], lv, ci, cj, leaves.sizes[ids])


# sides 0..3 = left, right, bottom, top: outward normals and the offset of the cell across
_NORMALS = np.array([[-1.0, 0.0], [1.0, 0.0], [0.0, -1.0], [0.0, 1.0]])
_SHIFT = np.array([[-1, 0], [1, 0], [0, -1], [0, 1]])


def _leaves(rectangle, nx, ny, h0, target, roots=None):
    """((level, i, j) of the leaf cells, [(level, i, j) of the cells that were split])
    of the quadtree over the nx x ny level-0 grid of cell sizes h0 (its cells
    `roots`, bool (nx, ny), or all)."""
    i, j = np.meshgrid(np.arange(nx), np.arange(ny), indexing="ij")
    i, j = i.ravel().astype(np.int64), j.ravel().astype(np.int64)
    if roots is not None:
        i, j = i[roots.ravel()], j[roots.ravel()]
    pending = [(np.zeros(len(i), dtype=np.int64), i, j)]
    leaves, split = [], []
    level = 0
    while pending and level <= MAX_LEVELS:
        lv, ci, cj = pending.pop()
        hx, hy = h0[0] / 2**level, h0[1] / 2**level
        if target is not None and level < MAX_LEVELS:
            centre = np.column_stack([rectangle.x0 + (ci + 0.5) * hx, rectangle.y0 + (cj + 0.5) * hy])
            refine = max(hx, hy) > target(centre)
        else:
            refine = np.zeros(len(ci), dtype=bool)
        leaves.append((lv[~refine], ci[~refine], cj[~refine]))
        if np.any(refine):
            split.append((lv[refine], ci[refine], cj[refine]))
            si, sj = 2 * ci[refine], 2 * cj[refine]
            ci2 = np.concatenate([si, si + 1, si, si + 1])
            cj2 = np.concatenate([sj, sj, sj + 1, sj + 1])
            pending.append((np.full(len(ci2), level + 1, dtype=np.int64), ci2, cj2))
        level += 1
    return tuple(np.concatenate(x) for x in zip(*leaves)), split


def _sides(lv, ci, cj, nx, ny, split_keys, width):
    """Boundary pieces (cell, level, i, j, side) of every leaf: a side is split in two
    while the same-level cell across it is itself split, so that neighbours share
    their pieces."""
    cell_ids = np.arange(len(lv))
    todo = [(np.repeat(cell_ids, 4), np.repeat(lv, 4), np.repeat(ci, 4), np.repeat(cj, 4),
             np.tile(np.arange(4), len(lv)))]
    done = []
    while todo:
        c, L, i_, j_, d = todo.pop()
        ni, nj = i_ + _SHIFT[d, 0], j_ + _SHIFT[d, 1]
        inside = (ni >= 0) & (nj >= 0) & (ni < nx * 2**L) & (nj < ny * 2**L)
        k = _key(L, np.where(inside, ni, 0), np.where(inside, nj, 0), width)
        if len(split_keys):
            pos = np.minimum(np.searchsorted(split_keys, k), len(split_keys) - 1)
            is_split = inside & (split_keys[pos] == k)
        else:
            is_split = np.zeros(len(k), dtype=bool)
        done.append((c[~is_split], L[~is_split], i_[~is_split], j_[~is_split], d[~is_split]))
        if np.any(is_split):
            c, L, i_, j_, d = (x[is_split] for x in (c, L, i_, j_, d))
            # the two children of this cell that touch side d
            a_i = np.where(d == 1, 2 * i_ + 1, 2 * i_)
            a_j = np.where(d == 3, 2 * j_ + 1, 2 * j_)
            b_i = np.where(d >= 2, a_i + 1, a_i)
            b_j = np.where(d >= 2, a_j, a_j + 1)
            todo.append((np.concatenate([c, c]), np.concatenate([L, L]) + 1, np.concatenate([a_i, b_i]),
                         np.concatenate([a_j, b_j]), np.concatenate([d, d])))
    return tuple(np.concatenate(x) for x in zip(*done))


def _segments(rectangle, L, i_, j_, d, nx, ny, h0, top):
    """(segment starts (nseg, 2), ends (nseg, 2), segment of each side piece): pieces
    shared by two cells become one segment."""
    # segment end points in units of the finest lattice, made canonical for sharing
    scale = 2 ** (top - L)
    x_lo, y_lo = i_ * scale, j_ * scale
    x_a = np.where(d == 1, x_lo + scale, x_lo)
    y_a = np.where(d == 3, y_lo + scale, y_lo)
    x_b = np.where(d >= 2, x_a + scale, x_a)
    y_b = np.where(d >= 2, y_a, y_a + scale)
    # one int64 per segment: start point, orientation and level fix it (the end
    # point follows); a 1-D unique is ~5x faster than np.unique(axis=0) on 4 columns
    span_y = ny * 2**top + 1
    if (nx * 2**top + 1) * span_y * 2 * (MAX_LEVELS + 1) < 2**62:
        seg_key = ((x_a * span_y + y_a) * 2 + (d >= 2)) * (MAX_LEVELS + 1) + L
        _, first, inc_seg = np.unique(seg_key, return_index=True, return_inverse=True)
        unique = np.column_stack([x_a[first], y_a[first], x_b[first], y_b[first]])
    else:
        unique, inc_seg = np.unique(np.column_stack([x_a, y_a, x_b, y_b]), axis=0, return_inverse=True)
    fx, fy = h0[0] / 2.0**top, h0[1] / 2.0**top
    seg_start = np.column_stack([rectangle.x0 + unique[:, 0] * fx, rectangle.y0 + unique[:, 1] * fy])
    seg_end = np.column_stack([rectangle.x0 + unique[:, 2] * fx, rectangle.y0 + unique[:, 3] * fy])
    return seg_start, seg_end, inc_seg


def containing_cell(coarse, fine):
    """For each cell of `fine`, the index of the `coarse` cell containing it; both are
    trees (quadtree, octree) on the same level-0 grid and `fine` is nowhere coarser
    than `coarse` (dyadic cells either nest or are disjoint)."""
    axes = ("i", "j") if coarse.k is None else ("i", "j", "k")
    c_idx = [getattr(coarse, a) for a in axes]
    f_idx = [getattr(fine, a) for a in axes]
    width = int(max(max(x.max() for x in c_idx), max(x.max() for x in f_idx))) + 2
    top = int(max(coarse.level.max(), fine.level.max())) + 1

    def key(level, idx):
        k = level.astype(np.int64)
        for x in idx:
            k = k * width + x
        return k

    keys = key(coarse.level, c_idx)
    sort = np.argsort(keys)
    keys = keys[sort]
    found = np.full(fine.ncells, -1, dtype=np.int64)
    for up in range(top):
        lv = fine.level - up
        todo = (found < 0) & (lv >= 0)
        if not np.any(todo):
            break
        k = key(lv[todo], [x[todo] >> up for x in f_idx])
        pos = np.minimum(np.searchsorted(keys, k), len(keys) - 1)
        hit = keys[pos] == k
        idx = np.flatnonzero(todo)
        found[idx[hit]] = sort[pos[hit]]
    if np.any(found < 0):
        raise ValueError("a fine cell is not inside any coarse cell")
    return found


def segment_points(cells, segments, order):
    """Gauss points (nseg, g, dim) and weights (nseg, g) on segments: g = order points
    per segment (weights: length) in 2D; order x order per face (area) in 3D."""
    xg, wg = gauss_legendre(order)
    a, b = cells.seg_start[segments], cells.seg_end[segments]
    t = 0.5 * (1.0 + xg)
    if a.shape[1] == 2:
        d = b - a
        pts = a[:, None, :] + t[None, :, None] * d[:, None, :]
        length = np.sqrt(d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1])  # np.linalg.norm(d, axis=1), ~4x faster
        return pts, 0.5 * length[:, None] * wg[None, :]
    # an axis-aligned face: its two tangent axes are where the corners differ
    d = b - a
    tangent = np.argsort(np.abs(d) == 0.0, axis=1, kind="stable")[:, :2]  # (nseg, 2) axes with d != 0
    rows = np.arange(len(a))[:, None]
    e1 = np.zeros_like(d)
    e2 = np.zeros_like(d)
    e1[rows[:, 0], tangent[:, 0]] = d[rows[:, 0], tangent[:, 0]]
    e2[rows[:, 0], tangent[:, 1]] = d[rows[:, 0], tangent[:, 1]]
    u, v = np.meshgrid(t, t, indexing="ij")
    pts = a[:, None, :] + u.ravel()[None, :, None] * e1[:, None, :] + v.ravel()[None, :, None] * e2[:, None, :]
    area = np.abs(np.prod(np.take_along_axis(d, tangent, axis=1), axis=1))
    return pts, 0.25 * area[:, None] * np.outer(wg, wg).ravel()[None, :]


def facet_points(order, dim):
    """Gauss points per segment (2D) or face (3D) of segment_points."""
    return order ** (dim - 1)


def side_quadrature(cells, box, side, order):
    """Gauss rule (core.quadrature.Quadrature) on the boundary segments (3D: faces) of
    the cells that lie on one side of the box, so that loads use the cells' own edge
    points."""
    from .quadrature import Quadrature

    axis, value = box.side_coordinate(side)
    tol = 1e-9 * box.size
    on = (np.abs(cells.seg_start[:, axis] - value) < tol) & (np.abs(cells.seg_end[:, axis] - value) < tol)
    segs = np.flatnonzero(on)
    pts, wts = segment_points(cells, segs, order)
    return Quadrature(pts.reshape(-1, box.dim), wts.ravel(), np.tile(box.side_normal(side), (wts.size, 1)))


def cell_gauss_points(cells, chosen, order):
    """Tensor Gauss rule of `order` points per direction in each of the cells `chosen`:
    points (nchosen * order^dim, dim), cell by cell, and their weights (area/volume)."""
    dim = cells.dim
    xg, wg = gauss_legendre(order)
    grids = np.meshgrid(*([xg] * dim), indexing="ij")
    ref = np.column_stack([g.ravel() for g in grids])  # (order^dim, dim) on [-1, 1]^dim
    wref = np.prod(np.meshgrid(*([wg] * dim), indexing="ij"), axis=0).ravel()
    half = 0.5 * cells.sizes[chosen]  # (nchosen, dim)
    pts = cells.centres[chosen][:, None, :] + half[:, None, :] * ref[None, :, :]
    wts = np.prod(half, axis=1)[:, None] * wref[None, :]
    return pts.reshape(-1, dim), wts.ravel()
