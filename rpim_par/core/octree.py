"""Dyadic refinement in any dimension (2D: quadtree, 3D: octree): graded node sets and
refined smoothing cells whose faces are shared across refinement levels.

Cells live on a level-0 grid of n[a] cells per axis of sizes h0[a]; a cell of level L
has integer index (i_0, ..., i_{dim-1}) and sizes h0 / 2^L.  Used for 3D (the 2D
quadtree of core.smoothing and core.nodes.quadtree is the same construction, kept
there because every 2D result depends on its exact numbering).
"""

import itertools

import numpy as np

from .cell_grid import rank_regions
from .smoothing import MAX_LEVELS, Leaves, SmoothingCells


def _corners(dim):
    """(2^dim, dim) 0/1 offsets of a cell's corners (or children)."""
    return np.array(list(itertools.product((0, 1), repeat=dim)), dtype=np.int64)


def graded_leaves(box, h0, slope, focus, h_max=None, region=None):
    """The leaf cells of the tree of graded_nodes: [(lower corners (m, dim), sizes (dim,))]
    per level; region (CellGrid, mask) or None: only the cells that meet its cells
    (and so may have a corner there, graded_nodes), in the whole tree's order."""
    focus = np.atleast_2d(np.asarray(focus, dtype=float))
    lengths = box.lengths
    dim = len(lengths)
    h_top = lengths.min() if h_max is None else min(h_max, lengths.min())
    n = np.maximum(1, np.ceil(lengths / h_top).astype(np.int64))
    size = lengths / n
    grid = np.stack(np.meshgrid(*[np.arange(c) for c in n], indexing="ij"), axis=-1).reshape(-1, dim)
    lo = np.asarray(box.lower) + grid * size
    offsets = _corners(dim)
    margin = 4e-9 * box.size  # a corner's lattice point may round across a region's side
    leaves = []
    while len(lo):
        if region is not None:
            lo = lo[region[0].boxes_meet(region[1], lo - margin, lo + size + margin)]
        centre = lo + 0.5 * size
        dist = np.min(np.linalg.norm(centre[:, None, :] - focus[None, :, :], axis=2), axis=1)
        target = h0 + slope * np.maximum(dist - 0.5 * np.linalg.norm(size), 0.0)
        split = size.max() > target
        if size.max() <= 0.5 * h0:  # finest level reached
            split[:] = False
        leaves.append((lo[~split], size.copy()))
        size = 0.5 * size
        lo = (lo[split][:, None, :] + offsets[None, :, :] * size).reshape(-1, dim)
    return leaves


def graded_nodes(box, h0, slope, focus, h_max=None):
    """Corners of the cells of a dyadic tree refined until each cell is no larger than
    h(x) = h0 + slope * (distance from x to the nearest focus point), capped at h_max
    (core.nodes.quadtree in any dimension: cells stay nearly cubic, so the node set is
    locally isotropic however strong the grading).  Returns (N, dim)."""
    return distinct_corners(box, graded_leaves(box, h0, slope, focus, h_max))


def graded_share(box, h0, slope, focus, h_max, rank, nranks):
    """This rank's share of graded_nodes(...) (n, dim): the corners whose point on the
    finest lattice lies in its regions (core.cell_grid.rank_regions), with the same
    coordinates as among all corners; every corner is in one rank's share."""
    region = rank_regions(box, rank, nranks)
    return distinct_corners(box, graded_leaves(box, h0, slope, focus, h_max, region), region,
                            finest_level(box, h0, h_max))


def finest_level(box, h0, h_max=None):
    """The deepest level graded_leaves can reach: its cells are the first no larger than
    h0 / 2 (a share's tree may stop before it; its lattice keys must not)."""
    lengths = box.lengths
    h_top = lengths.min() if h_max is None else min(h_max, lengths.min())
    size = (lengths / np.maximum(1, np.ceil(lengths / h_top))).max()
    level = 0
    while size > 0.5 * h0:
        size, level = 0.5 * size, level + 1
    return level


def distinct_corners(box, leaves, region=None, finest=None):
    """The distinct corners of graded_leaves' `leaves`, each where it first appears
    (the levels in order, each leaf's corners in _corners order).  A corner is given
    one int64 key, its integer coordinates on the finest level's lattice, and only the
    corners kept are formed (c + offset * s, as they would be among all), so that no
    array of every corner's coordinates exists: measured (punch3d_1000k, 361,793
    nodes, benchmarks/node_memory.py) a generator peak of +283 MB with it (the
    corners' coordinates and np.unique over their rows), +99 MB without, and 3.7 -> 0.9 s."""
    dim = box.dim
    offsets = _corners(dim)
    finest = len(leaves) - 1 if finest is None else finest
    size0, lower = leaves[0][1], np.asarray(box.lower, dtype=float)
    bits = [int(n * 2**finest).bit_length() for n in np.round(box.lengths / size0).astype(np.int64)]
    if sum(bits) > 63:  # a lattice too fine for one int64 key
        return distinct_corner_rows(box, leaves, region)

    def keys(level, c):
        corner = (np.round((c - lower) / (size0 / 2**level)).astype(np.int64)[:, None, :] + offsets) << (finest - level)
        key = corner[..., 0]
        for a in range(1, dim):
            key = (key << bits[a]) | corner[..., a]
        return key.reshape(-1)

    unique, first = np.unique(np.concatenate([keys(level, c) for level, (c, _) in enumerate(leaves)]),
                              return_index=True)
    if region is not None:  # the corners whose lattice point is in the region's cells
        point = np.empty((len(unique), dim))
        for a in reversed(range(dim)):
            point[:, a] = lower[a] + (unique & ((1 << bits[a]) - 1)) * (size0[a] / 2**finest)
            unique = unique >> bits[a]
        first = first[region[1].flat[region[0].cells_of(point)]]
    kept = np.sort(first)
    out, start = [], 0
    for c, s in leaves:
        n = len(c) * len(offsets)
        lo, hi = np.searchsorted(kept, [start, start + n])
        at = kept[lo:hi] - start
        out.append(c[at // len(offsets)] + offsets[at % len(offsets)] * s)
        start += n
    return np.concatenate(out)


def distinct_corner_rows(box, leaves, region=None):
    """distinct_corners from every corner's coordinates, rounded to 1e-9 of the box
    (the reference, and the way for lattices too fine for an int64 key)."""
    offsets = _corners(box.dim)
    pts = np.concatenate([(c[:, None, :] + offsets[None, :, :] * s).reshape(-1, box.dim) for c, s in leaves if len(c)])
    unit = 1e-9 * box.size
    key = np.round((pts - np.asarray(box.lower, dtype=float)) / unit).astype(np.int64)
    unique, first = np.unique(key, axis=0, return_index=True)
    if region is not None:
        first = first[region[1].flat[region[0].cells_of(np.asarray(box.lower) + unique * unit)]]
    return pts[np.sort(first)]


def _key(level, index, width):
    """One int64 per (level, index (m, dim)) cell address."""
    k = level.astype(np.int64)
    for a in range(index.shape[1]):
        k = k * width + index[:, a]
    return k


def _leaves(n, h0, lower, target, roots=None):
    """(level (m,), index (m, dim)) of the leaf cells and [(level, index) of the split
    cells] of the tree over the level-0 grid n with cell sizes h0 (its cells `roots`,
    bool (n), or all)."""
    dim = len(n)
    index = np.stack(np.meshgrid(*[np.arange(c) for c in n], indexing="ij"), axis=-1).reshape(-1, dim)
    if roots is not None:
        index = index[roots.ravel()]
    pending, leaves, split = (np.zeros(len(index), np.int64), index), [], []
    children = _corners(dim)
    for level in range(MAX_LEVELS + 1):
        lv, idx = pending
        if not len(lv):
            break
        h = h0 / 2.0**level
        refine = np.zeros(len(lv), dtype=bool)
        if target is not None and level < MAX_LEVELS:
            refine = h.max() > target(lower + (idx + 0.5) * h)
        leaves.append((lv[~refine], idx[~refine]))
        split.append((lv[refine], idx[refine]))
        child = (2 * idx[refine][:, None, :] + children[None, :, :]).reshape(-1, dim)
        pending = (np.full(len(child), level + 1, np.int64), child)
    return tuple(np.concatenate(x) for x in zip(*leaves)), split


def _face_pieces(lv, idx, n, split_keys, width):
    """(cell, level, index, axis, side) of every face piece of the leaves (level lv,
    index idx): each of a leaf's 2 dim faces, cut into the faces of its virtual
    children on that side while the same-level cell across is split (split_keys:
    sorted _key of the split cells)."""
    ncells, dim = idx.shape
    unit = np.eye(dim, dtype=np.int64)
    todo = [(np.repeat(np.arange(ncells), 2 * dim), np.repeat(lv, 2 * dim), np.repeat(idx, 2 * dim, axis=0),
             np.tile(np.repeat(np.arange(dim), 2), ncells), np.tile(np.tile([0, 1], dim), ncells))]
    done = []
    while todo:
        c, L, i, a, s = todo.pop()
        across = i + (2 * s - 1)[:, None] * unit[a]
        inside = np.all((across >= 0) & (across < n[None, :] * (2**L)[:, None]), axis=1)
        k = _key(L, np.where(inside[:, None], across, 0), width)
        pos = np.minimum(np.searchsorted(split_keys, k), max(len(split_keys) - 1, 0))
        is_split = inside & (split_keys[pos] == k) if len(split_keys) else np.zeros(len(k), bool)
        done.append(tuple(x[~is_split] for x in (c, L, i, a, s)))
        if np.any(is_split):
            c, L, i, a, s = (x[is_split] for x in (c, L, i, a, s))
            for off in _corners(dim):  # the 2^(dim-1) children of this cell on side (a, s)
                keep = off[a] == s
                todo.append((c[keep], L[keep] + 1, (2 * i + off)[keep], a[keep], s[keep]))
    return tuple(np.concatenate(x) for x in zip(*done))


def tree_leaves(box, cells, subcells=1, target=None, roots=None):
    """Leaves (core.smoothing.Leaves) of the tree over a box in any dimension:
    background `cells`, each split into subcells^dim, then (with target(points) ->
    sizes) split again while a cell's largest side exceeds target(centre).  roots:
    bool (cells x subcells), the level-0 cells to refine (default all)."""
    n = np.asarray(cells, dtype=np.int64) * subcells
    h0 = box.lengths / n
    lower = np.asarray(box.lower, dtype=float)
    (lv, idx), split = _leaves(n, h0, lower, target, roots)
    h = h0[None, :] / (2.0**lv)[:, None]
    return Leaves(lv, idx, lower + (idx + 0.5) * h, h, split, n, h0, lower)


def build_tree_cells(box, cells, subcells=1, target=None, ids=None, leaves=None):
    """Smoothing cells (core.smoothing.SmoothingCells) of the tree_leaves (or the given
    `leaves`), all of them or the leaves `ids` (ascending; numbered in that order).
    Faces (2D: edges) are cut where the cell across is finer, so that neighbours share
    every face piece and its Gauss points (the patch test holds across levels); a
    subset's faces are those of the same cells in the whole tree, in the same
    relative order (ranks that build their own cells share their face points)."""
    if leaves is None:
        leaves = tree_leaves(box, cells, subcells, target)
    n, h0, lower = leaves.grid, leaves.h0, leaves.lower
    dim = len(n)
    ids = np.arange(leaves.ncells) if ids is None else np.asarray(ids, dtype=np.int64)
    lv, idx = leaves.level[ids], leaves.index[ids]
    top = leaves.top
    width = int(n.max()) * 2 ** (top + 1) + 2
    split_keys = np.sort(np.concatenate([_key(L, i, width) for L, i in leaves.split]))
    c, L, i, a, s = _face_pieces(lv, idx, n, split_keys, width)
    unit = np.eye(dim, dtype=np.int64)
    # canonical face: axis, lattice lower corner on the finest level, level
    scale = 2 ** (top - L)
    start = i * scale[:, None]
    start[np.arange(len(a)), a] += s * scale
    key = np.column_stack([a, L, start])
    _, first, inc_seg = np.unique(key, axis=0, return_index=True, return_inverse=True)
    inc_seg = inc_seg.ravel()
    fine = h0 / 2.0**top
    seg_start = lower + start[first] * fine
    extent = (scale[first][:, None] * fine[None, :]) * (1 - unit[a[first]])
    seg_end = seg_start + extent
    normal = unit[a].astype(float) * (2 * s - 1)[:, None]
    order = np.argsort(c, kind="stable")
    return SmoothingCells(leaves.centres[ids], np.prod(leaves.sizes[ids], axis=1), seg_start, seg_end, c[order],
                          inc_seg[order], normal[order], lv, idx[:, 0], idx[:, 1], leaves.sizes[ids],
                          idx[:, 2] if dim == 3 else None)
