"""The nodes of a case: made or read whole (build_nodes: tools, tests and a CSV node
file), or each rank its share (node_share: a NodeShare, issue #14), checked (one
CaseError sentence naming the file and key)."""

from dataclasses import dataclass

import numpy as np

from .core import nodes as node_gen, octree
from .core.ordering import balanced_ranges
from .errors import CaseError
from .io import node_files
from .parallel import comm


@dataclass(frozen=True)
class NodeShare:
    """A rank's share of the case's nodes before the partition: points (n, dim) and
    ids (n,), their case indices, or where numbered is False keys that order ties
    (nodes.tie_keys: the case order is then the partition's, by Hilbert key and
    these keys); total the case's node count; distinct: whether the nodes are known
    to be distinct (made so, or checked whole); else check_distinct on the nodes a
    rank holds (driver.partitioned)."""

    points: np.ndarray
    ids: np.ndarray
    total: int
    numbered: bool = True
    distinct: bool = True


def node_share(case, dim, rank, nranks):
    """This rank's NodeShare of the case's nodes (collective).  Quadtree and octree
    nodes are made in parts, each rank its share of the regions
    (core.nodes.quadtree_share, core.octree.graded_share); tensor grids by an equal
    range of case indices each (TENSOR_GENERATORS), and an HDF5 node file by such
    ranges of rows, a CSV node file by such ranges of its data rows (each rank reads
    the file through and keeps its own: docs/architecture.md, "What each rank
    holds")."""
    spec = case.nodes
    if spec.generator in ("quadtree", "octree"):
        pts, keys = comm.collectively(_tree_share, case, rank, nranks)
        total = comm.sum_over_ranks(len(pts))
        _check_count(case, total, dim)
        return NodeShare(pts, keys, total, numbered=False)
    if spec.generator in TENSOR_GENERATORS:
        total = node_gen.tensor_count(tensor_axes(case))
        _check_count(case, total, dim)
        lo, hi = balanced_ranges(total, nranks)[rank:rank + 2]
        pts = comm.collectively(_tensor_share, case, dim, (lo, hi))
        return NodeShare(pts, np.arange(lo, hi, dtype=np.int64), total)
    if spec.file.endswith(".csv"):  # a node file: this rank's rows
        total = comm.collectively(_file_call, case, node_files.csv_rows, spec.file, dim)
    else:
        total = comm.collectively(_file_call, case, node_files.hdf5_rows, spec.file, spec.dataset)
    _check_count(case, total, dim)
    lo, hi = balanced_ranges(total, nranks)[rank:rank + 2]
    pts = comm.collectively(_file_share, case, dim, (lo, hi))
    return NodeShare(pts, np.arange(lo, hi, dtype=np.int64), total, distinct=False)


def _file_call(case, fn, *args):
    """fn(*args) reading the case's node file; a failure is a CaseError naming it."""
    try:
        return fn(*args)
    except (OSError, ValueError, KeyError, IndexError, TypeError) as e:
        raise CaseError(f"{case.path}: [nodes] file {case.nodes.file!r} could not be read ({e})") from None


def _file_share(case, dim, rows):
    """The rows rows[0]..rows[1]-1 of the case's node file, checked as build_nodes
    checks a whole node set but for coincident nodes (check_distinct, later)."""
    spec = case.nodes
    if spec.file.endswith(".csv"):
        pts = _file_call(case, node_files.read_csv, spec.file, dim, rows)
    else:
        pts = _file_call(case, node_files.read_hdf5, spec.file, spec.dataset, dim, rows)
    pts = np.ascontiguousarray(pts, dtype=float)
    if pts.ndim != 2 or pts.shape[1] != dim:
        raise _too_few(case, dim)
    _check_nodes(case, pts)
    return pts


def check_distinct(case, points, ids):
    """A CaseError naming the first pair (by case indices ids (n,), sorted) of points
    (n, dim) closer than 1e-10 x the geometry's size."""
    pairs = node_gen.coincident_pairs(points, 1e-10 * case.geometry.size)
    if len(pairs):
        i, j = min(tuple(sorted(pair)) for pair in ids[pairs].tolist())
        at = points[np.searchsorted(ids, i)]
        raise CaseError(f"{case.path}: [nodes] nodes {i} and {j} coincide at {_point(at)}; RPIM needs distinct nodes")


def _tensor_share(case, dim, rows):
    """The nodes rows[0]..rows[1]-1 of the case's tensor grid, checked as build_nodes
    checks a whole node set (they are distinct by construction: a jittered node stays
    within less than half a spacing of its grid point, [nodes] jitter < 0.5)."""
    pts = build_nodes(case, dim, rows)
    _check_nodes(case, pts)
    return pts


def _too_few(case, dim):
    """The CaseError of a node set too small for dim, or of the wrong shape."""
    return CaseError(f"{case.path}: [nodes] must give at least {dim + 1} points with {dim} coordinates each")


def _check_count(case, total, dim):
    """A CaseError if a node set of `total` nodes is too small for dim."""
    if total < dim + 1:
        raise _too_few(case, dim)


def _tree_share(case, rank, nranks):
    """(points, tie keys) of this rank's share of the case's quadtree or octree nodes,
    checked as build_nodes checks a whole node set (the corners are distinct by
    construction: cells of at least h0 / 2, told apart on a lattice)."""
    spec, box = case.nodes, case.geometry
    args = (box, spec.h0[0], spec.slope, spec.focus, spec.h_max, rank, nranks)
    if spec.generator == "quadtree":
        pts, keys = node_gen.quadtree_share(*args)
    else:
        pts = octree.graded_share(*args)
        keys = node_gen.tie_keys(box, pts)
    _check_nodes(case, pts)
    return pts, keys


# Generators of tensor grids: a rank makes a range of their nodes (rank_problem).
TENSOR_GENERATORS = ("grid", "jittered", "graded", "expanding")


def tensor_axes(case):
    """The axes (each (n_a,)) of the case's tensor-grid generator (TENSOR_GENERATORS)."""
    spec, rect = case.nodes, case.geometry
    if spec.generator in ("grid", "jittered"):
        return node_gen.grid_axes(rect, spec.n)
    if spec.generator == "graded":
        return node_gen.graded_axes(rect, spec.n, spec.ratio, spec.toward)
    return node_gen.expanding_axes(rect, spec.h0, spec.fine, spec.growth, spec.toward)


def build_nodes(case, dim=2, rows=None):
    """Node coordinates (N, dim) of the case, in the case's fixed order; rows (lo, hi):
    only the nodes lo..hi-1 of a tensor grid (TENSOR_GENERATORS), unchecked."""
    spec, rect = case.nodes, case.geometry
    if spec.generator == "grid":
        pts = node_gen.grid(rect, spec.n, rows)
    elif spec.generator == "jittered":
        pts = node_gen.jittered(rect, spec.n, spec.jitter, spec.seed, rows)
    elif spec.generator == "octree":  # in the order of the parts that ranks make (rank_problem)
        pts = node_gen.in_curve_order(rect, octree.graded_nodes(rect, spec.h0[0], spec.slope, spec.focus, spec.h_max))
    elif spec.generator == "quadtree":  # in the order of the parts that ranks make (rank_problem)
        pts = node_gen.in_curve_order(rect, node_gen.quadtree(rect, spec.h0[0], spec.slope, spec.focus, spec.h_max))
    elif spec.generator == "expanding":
        pts = node_gen.expanding(rect, spec.h0, spec.fine, spec.growth, spec.toward, spec.jitter, spec.seed, rows)
    elif spec.generator == "graded":
        pts = node_gen.graded(rect, spec.n, spec.ratio, spec.toward, spec.jitter, spec.seed, rows)
    else:
        pts = _file_call(case, node_files.read_nodes, spec.file, spec.dataset, dim)
    pts = np.ascontiguousarray(pts, dtype=float)
    if rows is not None:
        return pts
    if pts.ndim != 2 or pts.shape[1] != dim or len(pts) < dim + 1:
        raise _too_few(case, dim)
    _check_nodes(case, pts)
    check_distinct(case, pts, np.arange(len(pts)))
    return pts


def _check_nodes(case, pts):
    """A CaseError for non-finite coordinates or a node outside [geometry] in pts (n, dim)."""
    if not np.all(np.isfinite(pts)):
        raise CaseError(f"{case.path}: [nodes] contains non-finite coordinates")
    tol = 1e-6 * case.geometry.size
    outside = ~case.geometry.contains(pts, tol)
    if np.any(outside):
        i = int(np.flatnonzero(outside)[0])
        raise CaseError(f"{case.path}: [nodes] node {i} at {_point(pts[i])} lies outside [geometry]")


def _point(p):
    return "(" + ", ".join(f"{c:.6g}" for c in p) + ")"
