"""Supports that do not depend on the k-d tree nor on the nodes' numbering
(core.support's tie rule): on a lattice, where many nodes are equally far from a
point to the last bit, every tree over the nodes (any leaf size, balanced or not), a
tree over the nodes in another order and a tree over only the nodes near the points
give the same supports, in the same order, as the rule's definition computed from
every node's distance."""

import numpy as np
import pytest
from scipy.spatial import cKDTree

from rpim_par.core.kernel_choice import VARIABLE as KERNEL_VARIABLE
from rpim_par.core.node_tree import NodeTree
from rpim_par.core import grid_kernel, support
from rpim_par.core.support import NEAR_TIE, TIE_MARGIN, batch_nearest, find_supports, nearest_nodes, tie_order

# a 2D lattice and query points on its cell edges, centres and corners: shells of 4
# and 8 equally far nodes
LATTICE_2D = np.stack(np.meshgrid(np.arange(20.0), np.arange(15.0), indexing="ij"), -1).reshape(-1, 2)
GRID = np.stack(np.meshgrid(np.arange(4.0, 14.0, 0.5), np.arange(4.0, 10.0, 0.5), indexing="ij"), -1)
POINTS_2D = GRID.reshape(-1, 2)
LATTICE_3D = np.stack(np.meshgrid(*[np.arange(8.0)] * 3, indexing="ij"), -1).reshape(-1, 3)
POINTS_3D = np.stack(np.meshgrid(*[np.arange(2.5, 5.0, 0.5)] * 3, indexing="ij"), -1).reshape(-1, 3)
TREES = [dict(leafsize=1), dict(leafsize=7), dict(leafsize=16), dict(leafsize=64),
         dict(leafsize=16, balanced_tree=False, compact_nodes=False)]


def by_definition(nodes, points, k):
    """The k nearest by (distance, tie_order of the node's coordinates) from every
    node's distance (the distances as the tree computes them)."""
    dist, index = cKDTree(nodes).query(points, k=len(nodes))
    order = np.lexsort((tie_order(nodes[index]), dist), axis=1)[:, :k]
    return np.take_along_axis(dist, order, 1), np.take_along_axis(index, order, 1)


@pytest.mark.parametrize("nodes, points, k", [(LATTICE_2D, POINTS_2D, 8), (LATTICE_2D, POINTS_2D, 12),
                                              (LATTICE_2D, POINTS_2D, 6), (LATTICE_3D, POINTS_3D, 16),
                                              (LATTICE_3D, POINTS_3D, 20)])
def test_every_tree_gives_the_supports_of_the_definition(nodes, points, k, monkeypatch):
    """... on both paths of the selection: numpy, and compiled (core.support_kernel,
    taken when the keys are given)."""
    want_dist, want_index = by_definition(nodes, points, k)
    raw = set()
    for options in TREES:
        tree = cKDTree(nodes, **options)
        for path in ("numpy", "numba"):
            monkeypatch.setenv(KERNEL_VARIABLE, path)
            for keys in (None, tie_order(tree.data)):
                dist, index = nearest_nodes(tree, points, k, keys=keys)
                assert np.array_equal(index, want_index), (options, path)
                assert np.array_equal(dist, want_dist), (options, path)
        raw.add(np.sort(tree.query(points, k=k)[1], axis=1).tobytes())
    # the check has teeth: the trees' own k nearest differ among them on these points
    assert len(raw) > 1


@pytest.mark.parametrize("nodes, points, k", [(LATTICE_2D, POINTS_2D, 8), (LATTICE_3D, POINTS_3D, 16)])
def test_the_node_tree_gives_the_supports_of_the_definition(nodes, points, k):
    """core.node_tree.NodeTree (k-nearest queries by pykdtree, which breaks ties in its
    own order) gives the rule's supports on the lattices; and on jittered nodes its
    distances are cKDTree's to the last bit (what makes the rule's order the same)."""
    tree = NodeTree(nodes)
    assert tree.fast is not None, "pykdtree is a dependency (pyproject.toml)"
    want_dist, want_index = by_definition(nodes, points, k)
    dist, index = nearest_nodes(tree, points, k, keys=tie_order(tree.data))
    assert np.array_equal(index, want_index) and np.array_equal(dist, want_dist)
    rng = np.random.default_rng(3)
    jittered = nodes + rng.uniform(-0.3, 0.3, nodes.shape)
    queries = jittered[rng.choice(len(nodes), 200)] + rng.uniform(-0.5, 0.5, (200, nodes.shape[1]))
    for kk in (1, k, k + 8):
        fast, reference = NodeTree(jittered).query(queries, k=kk), cKDTree(jittered).query(queries, k=kk)
        assert fast[0].tobytes() == reference[0].tobytes() and fast[1].dtype == reference[1].dtype


def test_k_reaching_into_a_shell_of_ties_wider_than_the_margin():
    """The 6th nearest of a cell centre sits in a shell of 8 equally far nodes: the
    first query (k + margin) ends inside the shell and must be widened."""
    centre = np.array([[9.5, 7.5]])
    dist, _ = cKDTree(LATTICE_2D).query(centre, k=12)
    assert dist[0, 5] == dist[0, 6 + TIE_MARGIN[2] - 1]  # the tie runs past k + margin
    want = by_definition(LATTICE_2D, centre, 6)[1]
    for options in TREES:
        assert np.array_equal(nearest_nodes(cKDTree(LATTICE_2D, **options), centre, 6)[1], want)


class MissingTree(cKDTree):
    """A tree whose k-nearest query with k = `short` leaves out node `missing` and
    returns the next one instead: what pykdtree did at a point of punch3d_0086k,
    where the left-out node and the returned one are 1 ulp apart."""

    def __init__(self, nodes, short, missing):
        super().__init__(nodes)
        self.short, self.missing = short, missing

    def query(self, x, k=1, **options):
        if k != self.short:
            return super().query(x, k=k, **options)
        dist, index = super().query(x, k=k + 1, **options)
        keep = index != self.missing
        return dist[keep].reshape(len(x), k), index[keep].reshape(len(x), k)


def test_a_node_left_out_a_few_ulps_before_the_last_one_returned_is_found():
    """Two nodes equally far from the point, tied for its nearest (k = 1), and a third
    one 1 ulp farther: the tree's k + margin query leaves out the tied node that the
    tie rule takes.  The last distance returned is then not equal to the k-th, but
    within NEAR_TIE of it, so the point is queried again and gets the rule's node."""
    one_ulp = np.nextafter(1.0, 2.0)
    nodes = np.array([[1.0, 0.0], [0.0, 1.0], [0.0, -one_ulp], [5.0, 5.0], [-5.0, 5.0], [6.0, -6.0]])
    point = np.zeros((1, 2))
    dist = cKDTree(nodes).query(point, k=3)[0][0]
    assert dist[0] == dist[1] < dist[2] <= dist[0] * (1.0 + NEAR_TIE)
    rule = by_definition(nodes, point, 1)[1][0, 0]
    assert rule in (0, 1)
    margin = 1  # the query of k + margin = 2 ends at the third node
    tree = MissingTree(nodes, short=1 + margin, missing=rule)
    assert rule not in tree.query(point, k=1 + margin)[1]  # the tree's miss, as set up
    for keys in (None, tie_order(nodes)):  # the numpy and the compiled selection
        assert nearest_nodes(tree, point, 1, margin=margin, keys=keys)[1][0, 0] == rule


@pytest.mark.parametrize("rule, n_support, alpha_s", [("nearest", 8, None), ("radius", 9, 2.0)])
def test_a_tree_over_the_nearby_nodes_in_another_order_gives_the_same_supports(rule, n_support, alpha_s):
    """What a rank-local tree needs: a tree over only the nodes within reach of the
    points, numbered in another order, gives the supports of the tree over all nodes;
    and so does the whole node set reordered (a reordered input file)."""
    full = find_supports(cKDTree(LATTICE_2D), POINTS_2D, rule, n_support, alpha_s)
    lo, hi = POINTS_2D.min(axis=0) - 4.0, POINTS_2D.max(axis=0) + 4.0
    near = np.flatnonzero(np.all((LATTICE_2D >= lo) & (LATTICE_2D <= hi), axis=1))
    rng = np.random.default_rng(3)
    for ids in (rng.permutation(near), rng.permutation(len(LATTICE_2D))):
        local = find_supports(cKDTree(LATTICE_2D[ids], leafsize=5), POINTS_2D, rule, n_support, alpha_s)
        index = np.where(local.index >= 0, ids[np.maximum(local.index, 0)], -1)
        assert np.array_equal(index, full.index)
        assert np.array_equal(local.count, full.count)
        assert np.array_equal(local.radius, full.radius)
        assert np.array_equal(local.dc, full.dc)


def test_the_tie_order_is_a_function_of_the_coordinates_alone():
    keys = tie_order(LATTICE_3D)
    assert len(np.unique(keys)) == len(LATTICE_3D)  # no two lattice nodes share a key
    assert np.mean(np.diff(keys.astype(np.float64)) > 0) < 0.6  # not the generator's sweep
    assert np.array_equal(tie_order(LATTICE_3D[::-1]), keys[::-1])
    assert tie_order(np.array([[-0.0, 1.0]]))[0] == tie_order(np.array([[0.0, 1.0]]))[0]


# batches as a chunk of cells has them: compact, more than support.BATCH_MIN_POINTS
BIG_LATTICE_2D = np.stack(np.meshgrid(np.arange(70.0), np.arange(50.0), indexing="ij"), -1).reshape(-1, 2)
BATCH_2D = np.stack(np.meshgrid(np.arange(20.0, 50.0, 0.5), np.arange(15.0, 35.0, 0.5), indexing="ij"),
                    -1).reshape(-1, 2)  # cell corners, edge midpoints and centres: shells of ties
BIG_LATTICE_3D = np.stack(np.meshgrid(*[np.arange(16.0)] * 3, indexing="ij"), -1).reshape(-1, 3)
BATCH_3D = np.stack(np.meshgrid(*[np.arange(5.0, 10.0, 0.5)] * 3, indexing="ij"), -1).reshape(-1, 3)
GRADED_2D = np.concatenate([BIG_LATTICE_2D[BIG_LATTICE_2D[:, 0] < 35.0],  # spacing 1, then 3
                            np.stack(np.meshgrid(np.arange(36.0, 70.0, 3.0), np.arange(0.0, 50.0, 3.0),
                                                 indexing="ij"), -1).reshape(-1, 2)])


def grid_calls(monkeypatch):
    """[(points asked, points the grid answered)] of each grid_nearest call from now on."""
    calls, kernel = [], grid_kernel.grid_nearest

    def counting(*args):
        n = kernel(*args)
        calls.append((len(args[2]), n))
        return n

    monkeypatch.setattr(grid_kernel, "grid_nearest", counting)
    return calls


@pytest.mark.parametrize("nodes, points, k", [(BIG_LATTICE_2D, BATCH_2D, 8), (BIG_LATTICE_2D, BATCH_2D, 12),
                                              (BIG_LATTICE_3D, BATCH_3D, 16), (BIG_LATTICE_3D, BATCH_3D, 27),
                                              (GRADED_2D, BATCH_2D + 12.0, 9)])
def test_the_bucket_grid_gives_the_supports_of_the_definition(nodes, points, k, monkeypatch):
    """batch_nearest's grid (core.grid_kernel) on lattice batches full of ties, and on a
    batch across a jump of the spacing (1 to 3): the rule's nodes, in its order, with the
    tree's distances bit for bit; and every point answered by the grid."""
    monkeypatch.setenv(KERNEL_VARIABLE, "numba")
    calls = grid_calls(monkeypatch)
    tree = NodeTree(nodes)
    keys = tie_order(tree.data)
    assert len(points) >= support.BATCH_MIN_POINTS
    dist, index = batch_nearest(tree, points, k, keys=keys)
    want_dist, want_index = by_definition(nodes, points, k)
    assert np.array_equal(index, want_index) and dist.tobytes() == want_dist.tobytes()
    tree_dist, tree_index = nearest_nodes(tree, points, k, keys=keys)
    assert np.array_equal(index, tree_index) and dist.tobytes() == tree_dist.tobytes()
    assert calls == [(len(points), len(points))]


def test_points_the_grid_cannot_answer_go_to_the_tree(monkeypatch):
    """With one ring the points next to the coarse nodes are not answered by the grid
    (their k-th node is farther than a ring); they are searched in the tree, so the
    batch still gets the rule's supports."""
    monkeypatch.setenv(KERNEL_VARIABLE, "numba")
    monkeypatch.setattr(support, "BATCH_RINGS", 1)
    calls = grid_calls(monkeypatch)
    points = BATCH_2D + 12.0
    tree = NodeTree(GRADED_2D)
    index = batch_nearest(tree, points, 9, keys=tie_order(tree.data))[1]
    assert np.array_equal(index, by_definition(GRADED_2D, points, 9)[1])
    (asked, answered), = calls
    assert 0 < answered < asked


@pytest.mark.parametrize("points", [BATCH_2D[:100], np.concatenate([BATCH_2D, [[-900.0, 900.0]]])])
def test_small_or_spread_out_batches_go_to_the_tree(points, monkeypatch):
    """Fewer than BATCH_MIN_POINTS points, or a batch whose grid would take more than
    BATCH_BUCKETS_PER_POINT buckets a point: the tree's search, the same supports."""
    monkeypatch.setenv(KERNEL_VARIABLE, "numba")
    calls = grid_calls(monkeypatch)
    tree = NodeTree(BIG_LATTICE_2D)
    index = batch_nearest(tree, points, 8, keys=tie_order(tree.data))[1]
    assert np.array_equal(index, by_definition(BIG_LATTICE_2D, points, 8)[1])
    assert calls == []
