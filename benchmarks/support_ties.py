"""Ties in nearest-node supports (core.support's tie rule; issue #14, rank-local trees):
on the smoothing-cell edge points of a case (one rank), the share of points whose k-th
and (k+1)-th nearest nodes are equally far (to the last bit), and the share whose
support set changes when the k-d tree is built with another leaf size (what a tree
over a rank's own nodes would also do), for cKDTree's own k nearest and for the tie
rule (core.support.nearest_nodes: zero by construction).  Then the mean offset of the
support's centroid from the point, in units of the k-th distance, on the midpoints of
nearest node pairs, for three ways of breaking the ties: cKDTree's, the smaller node
number first, and core.support.tie_order (the one used).

    .venv/bin/python benchmarks/support_ties.py [CASE.toml ...]   (default: three shipped cases)
    .venv/bin/python benchmarks/support_ties.py --time cases/scaling/indentation_0200k.toml \
        cases/scaling_3d/punch3d_0086k.toml
        (the cost of the rule: cKDTree's k nearest against nearest_nodes with margins
        4, 8, 12 on nearest-pair midpoints, best of 2: core.support.TIE_MARGIN; and the
        default margin with the keys computed once, numpy against core.support_kernel;
        then the selection alone on the case's smoothing-cell edge points)
    .venv/bin/python benchmarks/support_ties.py --trees CASE.toml ...
        (the k + margin query on the edge points: cKDTree against core.node_tree.NodeTree)
    .venv/bin/python benchmarks/support_ties.py --batches CASE.toml ...
        (core.support.batch_nearest's bucket grid against nearest_nodes on the edge
        points in Hilbert order, in batches of ~12,000 points as a chunk of 4,096 cells
        has; best of 3, the answers checked equal to the bit; the share of points the
        grid answered)
    .venv/bin/python benchmarks/support_ties.py --margins CASE.toml ...
        (nearest_nodes as a run calls it, NodeTree, keys computed once, the compiled
        selection, in chunks of the edge points, with margins 1, 2, 3, 4, 6, 8, best of
        3, the supports checked equal across margins: core.support.TIE_MARGIN)
"""

import os
import sys
import time

import numpy as np
from scipy.spatial import cKDTree

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)

from rpim_par.core import kernel_choice  # noqa: E402
from rpim_par.core.partition import make_partition  # noqa: E402
from rpim_par.core.smoothing import segment_points  # noqa: E402
from rpim_par.core.support import nearest_nodes, tie_order  # noqa: E402
from rpim_par.io.case import load_case  # noqa: E402
from rpim_par.problem import make_problem  # noqa: E402
from rpim_par.rank_integration import rank_integration  # noqa: E402

DEFAULT_CASES = ["cases/indentation_projected.toml", "cases/scaling/indentation_0050k.toml",
                 "cases/indentation_3d.toml"]


def edge_points(case, nodes):
    """The smoothing-cell edge points of the case (one rank), (npoints, dim)."""
    tree = cKDTree(nodes)
    integration, _, _ = rank_integration(case, nodes, tree, make_partition(nodes, 1).curve, 0, False)
    cells = integration.cells
    pts, _ = segment_points(cells, np.arange(len(cells.seg_start)), case.quadrature.edge_order)
    return pts.reshape(-1, nodes.shape[1])


def changed_by_leaf_size(nodes, points, k, search):
    """Share of points whose support set differs between trees of leaf size 16 and 8."""
    sets = [np.sort(search(cKDTree(nodes, leafsize=leafsize), points, k), axis=1) for leafsize in (16, 8)]
    return np.mean(np.any(sets[0] != sets[1], axis=1))


def centroid_offsets(nodes, k):
    """{rule: mean (support centroid - point) / d_k, (dim,)} on nearest-pair midpoints."""
    tree = cKDTree(nodes)
    points = 0.5 * (nodes + nodes[tree.query(nodes, k=2)[1][:, 1]])
    dist, index = tree.query(points, k=k + 12)
    keys = {"cKDTree": np.broadcast_to(np.arange(k + 12), index.shape), "smaller number": index,
            "tie_order": tie_order(nodes[index])}
    offsets = {}
    for rule, key in keys.items():
        chosen = np.take_along_axis(index, np.lexsort((key, dist), axis=1)[:, :k], 1)
        offsets[rule] = ((nodes[chosen].mean(axis=1) - points) / dist[:, k - 1:k]).mean(axis=0)
    return offsets


def time_rule(path, margins=(4, 8, 12)):
    """Seconds of cKDTree.query(k) and of nearest_nodes(k) with each margin, on the
    midpoints of each node's two nearest neighbours (at most 400,000 points, lattice
    ties included), best of 2, the answers checked equal across margins."""
    case = load_case(path)
    nodes = make_problem(case).nodes
    k, tree = case.rpim.n_support, cKDTree(nodes)
    near = tree.query(nodes, k=3)[1]
    points = np.concatenate([0.5 * (nodes + nodes[near[:, 1]]), 0.5 * (nodes + nodes[near[:, 2]])])[:400_000]
    keys = tie_order(tree.data)  # as a run computes them: once per tree

    def with_kernel(choice, search):  # RPIM_PAR_KERNEL = numpy | numba for one search
        def run():
            os.environ[kernel_choice.VARIABLE] = choice
            try:
                return search()
            finally:
                del os.environ[kernel_choice.VARIABLE]
        return run

    searches = {"cKDTree k nearest": lambda: tree.query(points, k=k)}
    searches.update({f"margin {m}": with_kernel("numpy", lambda m=m: nearest_nodes(tree, points, k, margin=m))
                     for m in margins})
    searches.update({f"default margin, keys given, {choice}": with_kernel(choice, lambda: nearest_nodes(tree, points, k,
                                                                                                        keys=keys))
                     for choice in ("numpy", "numba")})
    with_kernel("numba", lambda: nearest_nodes(tree, points[:10], k, keys=keys))()  # compile or load the cache
    best, answers = {}, {}
    for _ in range(2):
        for name, search in searches.items():
            t0 = time.perf_counter()
            answers[name] = search()[1]
            best[name] = min(best.get(name, np.inf), time.perf_counter() - t0)
    assert all(np.array_equal(answers[name], answers[f"margin {margins[0]}"]) for name in searches if name[0] != "c")
    print(f"{path}: {len(points):,} points, k = {k}: " + ", ".join(f"{n} {t:.3f} s" for n, t in best.items()))


def time_selection(path):
    """Seconds of the tie rule's selection alone (after the tree's k + margin query) on
    the case's smoothing-cell edge points: numpy (core.support._select_nearest) against
    the compiled kernel (core.support_kernel.select_nearest), best of 3, the answers
    checked equal."""
    from rpim_par.core import support, support_kernel
    case = load_case(path)
    nodes = make_problem(case).nodes
    k, tree = case.rpim.n_support, cKDTree(nodes)
    points = edge_points(case, nodes)
    keys = tie_order(tree.data)
    t0 = time.perf_counter()
    dist, index = tree.query(points, k=k + support.TIE_MARGIN[nodes.shape[1]])
    query = time.perf_counter() - t0
    support_kernel.select_nearest(dist[:10], index[:10], keys, k)  # compile or load the cache
    best, answers = {}, {}
    for _ in range(3):
        for name, select in (("numpy", lambda: support._select_nearest(tree, dist, index.astype(np.int64), k, keys)),
                             ("numba", lambda: support_kernel.select_nearest(dist, index, keys, k))):
            t0 = time.perf_counter()
            answers[name] = select()
            best[name] = min(best.get(name, np.inf), time.perf_counter() - t0)
    assert all(np.array_equal(a, b) for a, b in zip(answers["numpy"], answers["numba"]))
    print(f"{path}: {len(points):,} edge points, k = {k}: the tree's query {query:.3f} s; selection "
          + ", ".join(f"{n} {t:.3f} s" for n, t in best.items()))


def time_trees(path):
    """Seconds of the k + margin query on the case's smoothing-cell edge points (in
    chunks of 4,096 cells, as the runs search them): cKDTree against
    core.node_tree.NodeTree (pykdtree's queries), best of 2, the distances checked
    equal to the last bit."""
    from rpim_par.core import support
    from rpim_par.core.node_tree import NodeTree
    case = load_case(path)
    nodes = make_problem(case).nodes
    k = case.rpim.n_support + support.TIE_MARGIN[nodes.shape[1]]
    points = edge_points(case, nodes)
    chunks = np.array_split(points, max(1, len(points) // 12_000))
    best, answers = {}, {}
    for _ in range(2):
        for name, tree in (("cKDTree", cKDTree(nodes)), ("NodeTree", NodeTree(nodes))):
            t0 = time.perf_counter()
            answers[name] = [tree.query(c, k=k)[0] for c in chunks]
            best[name] = min(best.get(name, np.inf), time.perf_counter() - t0)
    assert all(a.tobytes() == b.tobytes() for a, b in zip(answers["cKDTree"], answers["NodeTree"]))
    print(f"{path}: {len(points):,} edge points, k = {k}: " + ", ".join(f"{n} {t:.3f} s" for n, t in best.items()))


def time_margins(path, margins=(1, 2, 3, 4, 6, 8)):
    """Seconds of nearest_nodes on the case's smoothing-cell edge points with each tie
    margin (a run's search: NodeTree, keys once, chunks of ~12,000 points), best of 3;
    the supports are checked equal across margins (they are by the tie rule)."""
    from rpim_par.core.node_tree import NodeTree
    case = load_case(path)
    nodes = make_problem(case).nodes
    k = case.rpim.n_support
    points = edge_points(case, nodes)
    tree = NodeTree(nodes)
    keys = tie_order(tree.data)
    chunks = np.array_split(points, max(1, len(points) // 12_000))
    best, answers = {}, {}
    for _ in range(3):
        for m in margins:
            t0 = time.perf_counter()
            answers[m] = np.concatenate([nearest_nodes(tree, c, k, margin=m, keys=keys)[1] for c in chunks])
            best[m] = min(best.get(m, np.inf), time.perf_counter() - t0)
    assert all(np.array_equal(answers[m], answers[margins[0]]) for m in margins)
    dist, _ = tree.query(points, k=k + 1)
    print(f"{path}: {len(points):,} edge points, k = {k}, tie at the k-th node {np.mean(dist[:, k - 1] == dist[:, k]):.1%}: "
          + ", ".join(f"margin {m} {t:.3f} s" for m, t in best.items()))


def time_batches(path):
    """Seconds of nearest_nodes and of batch_nearest on the case's edge points in
    Hilbert order, in batches of ~12,000 (NodeTree, keys once), best of 3."""
    from rpim_par.core import grid_kernel, support
    from rpim_par.core.node_tree import NodeTree
    from rpim_par.core.ordering import hilbert_keys
    case = load_case(path)
    nodes = make_problem(case).nodes
    k = case.rpim.n_support
    points = edge_points(case, nodes)
    points = points[np.argsort(hilbert_keys(points, points.min(axis=0), points.max(axis=0)), kind="stable")]
    tree = NodeTree(nodes)
    keys = tie_order(tree.data)
    batches = np.array_split(points, max(1, len(points) // 12_000))
    found = [0]
    kernel = grid_kernel.grid_nearest

    def counting(*args):  # the points the grid answered
        n = kernel(*args)
        found[0] += n
        return n

    searches = {"nearest_nodes": lambda b: nearest_nodes(tree, b, k, keys=keys),
                "batch_nearest": lambda b: support.batch_nearest(tree, b, k, keys=keys)}
    support.batch_nearest(tree, batches[0], k, keys=keys)  # load or compile the kernel
    best, answers = {}, {}
    for _ in range(3):
        for name, search in searches.items():
            t0 = time.perf_counter()
            answers[name] = [search(b) for b in batches]
            best[name] = min(best.get(name, np.inf), time.perf_counter() - t0)
    assert all(a[0].tobytes() == b[0].tobytes() and np.array_equal(a[1], b[1])
               for a, b in zip(answers["nearest_nodes"], answers["batch_nearest"]))
    grid_kernel.grid_nearest = counting
    try:
        for b in batches:
            support.batch_nearest(tree, b, k, keys=keys)
    finally:
        grid_kernel.grid_nearest = kernel
    print(f"{path}: {len(points):,} edge points, k = {k}, {len(batches)} batches: "
          + ", ".join(f"{n} {t:.3f} s" for n, t in best.items()) + f"; the grid answered {found[0] / len(points):.2%}")


# the timing modes: option -> what runs on each case given
MODES = {"--batches": [time_batches], "--margins": [time_margins], "--trees": [time_trees],
         "--time": [time_rule, time_selection]}


def main():
    if sys.argv[1:2] and sys.argv[1] in MODES:
        for path in sys.argv[2:]:
            for measure in MODES[sys.argv[1]]:
                measure(path)
        return
    for path in sys.argv[1:] or DEFAULT_CASES:
        case = load_case(os.path.join(ROOT, path) if not os.path.isabs(path) else path)
        if case.rpim.support != "nearest":
            print(f"{path}: not a nearest-node support; skipped")
            continue
        nodes = make_problem(case).nodes
        k = case.rpim.n_support
        if case.quadrature.scheme == "smoothed":
            points = edge_points(case, nodes)
            dist, _ = cKDTree(nodes).query(points, k=k + 1)
            raw = changed_by_leaf_size(nodes, points, k, lambda tree, x, k: tree.query(x, k=k)[1])
            rule = changed_by_leaf_size(nodes, points, k, lambda tree, x, k: nearest_nodes(tree, x, k)[1])
            print(f"{path}: {len(nodes):,} nodes, {len(points):,} edge points, k = {k}: tie at the k-th node "
                  f"{np.mean(dist[:, k - 1] == dist[:, k]):.1%} of points; support set changed by leaf size 8 "
                  f"instead of 16: cKDTree's k nearest {raw:.1%}, the tie rule {rule:.1%}")
        offsets = centroid_offsets(nodes, k)
        print(f"{path}: support centroid offset / d_k, mean over nearest-pair midpoints: " +
              "; ".join(f"{rule} {np.array2string(v, precision=4)}" for rule, v in offsets.items()))


if __name__ == "__main__":
    main()
