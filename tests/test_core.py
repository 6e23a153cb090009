"""Pure-numpy building blocks: quadrature, orderings and partitions, node generators,
materials and the exact cantilever solution."""

import numpy as np
import pytest

from rpim_par.core import nodes as gen
from rpim_par.core.exact import TimoshenkoCantilever
from rpim_par.core.geometry import NodeSetRule, Rectangle, select_nodes
from rpim_par.core.materials import elasticity_matrix
from rpim_par.core.ordering import hilbert_keys
from rpim_par.core.partition import make_partition
from rpim_par.core.quadrature import cell_quadrature, side_quadrature

RECT = Rectangle(0.0, 48.0, -6.0, 6.0)


def test_cell_quadrature_integrates_polynomials_exactly():
    q = cell_quadrature(RECT, (5, 3), 3)
    assert np.isclose(q.weights.sum(), RECT.area)
    x, y = q.points.T
    # int x^5 y^4 over the rectangle, degree 5 per direction is exact with 3 points
    exact = (48.0**6 / 6) * (2 * 6.0**5 / 5)
    assert np.isclose(np.sum(q.weights * x**5 * y**4), exact, rtol=1e-12)


def test_side_quadrature_lengths_and_normals():
    for side, length, normal in (("left", 12, (-1, 0)), ("top", 48, (0, 1))):
        q = side_quadrature(RECT, side, 4, 2)
        assert np.isclose(q.weights.sum(), length)
        assert np.allclose(q.normals, normal)


def test_hilbert_keys_visit_a_grid_cell_by_neighbouring_cell():
    n = 16
    g = np.array([(i, j) for i in range(n) for j in range(n)], dtype=float)
    keys = hilbert_keys(g, np.zeros(2), np.full(2, n - 1.0))
    # quantisation maps grid index i to i * (2^16 - 1) / 15: take the order only
    walk = g[np.argsort(keys)]
    assert len(np.unique(keys)) == n * n
    steps = np.abs(np.diff(walk, axis=0)).sum(axis=1)
    assert np.all(steps == 1)


def _old_hilbert_keys_2d(points, lower, upper, bits=16):
    """The 2D quadrant-rotation loop hilbert_keys used before it became
    dimension-generic: the reference its 2D keys must equal (same partitions)."""
    span = np.where(upper > lower, upper - lower, 1.0)
    side = 1 << bits
    q = np.clip(((points - lower) / span * (side - 1)).astype(np.int64), 0, side - 1)
    x, y = q[:, 0].copy(), q[:, 1].copy()
    key = np.zeros(len(points), dtype=np.int64)
    s = side >> 1
    while s > 0:
        rx = (x & s) > 0
        ry = (y & s) > 0
        key += s * s * ((3 * rx) ^ ry)
        flip = ~ry
        swap_x = np.where(flip & rx, s - 1 - x, x)
        swap_y = np.where(flip & rx, s - 1 - y, y)
        x = np.where(flip, swap_y, swap_x)
        y = np.where(flip, swap_x, swap_y)
        x &= s - 1
        y &= s - 1
        s >>= 1
    return key


def test_hilbert_keys_2d_equal_the_old_loop():
    rng = np.random.default_rng(5)
    pts = np.vstack([rng.uniform(-3.0, 7.0, (20000, 2)), [[-3.0, -3.0], [7.0, 7.0], [-3.0, 7.0]]])
    lower, upper = np.array([-3.0, -3.0]), np.array([7.0, 7.0])
    np.testing.assert_array_equal(hilbert_keys(pts, lower, upper), _old_hilbert_keys_2d(pts, lower, upper))
    # every cell of a fine corner block and of a degenerate (flat) box
    g = np.array([(i, j) for i in range(64) for j in range(64)], dtype=float)
    upper = np.array([65535.0, 65535.0])
    np.testing.assert_array_equal(hilbert_keys(g, np.zeros(2), upper), _old_hilbert_keys_2d(g, np.zeros(2), upper))
    flat = np.column_stack([g[:, 0], np.zeros(len(g))])
    np.testing.assert_array_equal(hilbert_keys(flat, np.zeros(2), np.array([63.0, 0.0])),
                                  _old_hilbert_keys_2d(flat, np.zeros(2), np.array([63.0, 0.0])))


def test_hilbert_keys_3d_visit_a_grid_cell_by_neighbouring_cell():
    from rpim_par.core.ordering import bits_per_axis

    assert bits_per_axis(3) == 21
    n = 8
    g = np.array([(i, j, k) for i in range(n) for j in range(n) for k in range(n)], dtype=float)
    keys = hilbert_keys(g, np.zeros(3), np.full(3, n - 1.0))
    assert keys.min() >= 0 and len(np.unique(keys)) == n**3
    walk = g[np.argsort(keys)]
    steps = np.abs(np.diff(walk, axis=0)).sum(axis=1)
    assert np.all(steps == 1)
    # the full 21-bit range: keys stay non-negative and distinct, and the curve,
    # which starts at the origin, ends at a corner next to it with key 2^63 - 1
    corners = np.array([[0, 0, 0], [1, 1, 1], [1, 0, 0], [0, 1, 1]], dtype=float)
    k = hilbert_keys(corners, np.zeros(3), np.ones(3))
    assert k.min() == 0 and len(np.unique(k)) == 4 and k.max() == 2**63 - 1


def test_partition_is_balanced_and_consistent():
    pts = gen.jittered(RECT, (41, 17), 0.3, 1)
    part = make_partition(pts, 3)
    assert np.array_equal(np.sort(part.order), np.arange(len(pts)))
    assert np.array_equal(part.order[part.node_of], np.arange(len(pts)))
    sizes = np.diff(part.ranges)
    assert sizes.max() - sizes.min() <= 1
    # every node belongs to the part that owns it by key
    owner = part.curve.owner_of_points(pts)
    for r in range(3):
        assert np.all(owner[part.owned_nodes(r)] == r)


def test_generators_and_node_sets():
    pts = gen.jittered(RECT, (41, 17), 0.3, 1)
    left = select_nodes(pts, NodeSetRule(side="left"), RECT)
    assert len(left) == 17
    assert np.allclose(pts[left, 0], 0.0)
    box = select_nodes(pts, NodeSetRule(y=6.0, x_max=5.0), RECT)
    assert np.all((pts[box, 1] == 6.0) & (pts[box, 0] <= 5.0)) and len(box) > 0
    g = gen.graded(RECT, (11, 6), (4.0, 1.0), ("right",))
    x = np.unique(g[:, 0])
    h = np.diff(x)
    assert np.isclose(h[0] / h[-1], 4.0) and np.isclose(x[0], 0) and np.isclose(x[-1], 48)
    assert len(gen.coincident_pairs(np.vstack([pts, pts[:2]]), 1e-9)) == 2


def test_plane_strain_matrix_is_plane_stress_with_modified_constants():
    E, nu = 3e7, 0.3
    Ds = elasticity_matrix("plane_stress", E / (1 - nu**2), nu / (1 - nu))
    assert np.allclose(elasticity_matrix("plane_strain", E, nu), Ds)


@pytest.mark.parametrize("plane_strain", [False, True])
def test_timoshenko_solution_satisfies_equilibrium_and_hookes_law(plane_strain):
    beam = TimoshenkoCantilever(48.0, 12.0, 3e7, 0.3, 1000.0, plane_strain)
    assert np.isclose(TimoshenkoCantilever(48.0, 12.0, 3e7, 0.3, 1000.0).tip_deflection(), -8.900e-3, rtol=1e-3)
    rng = np.random.default_rng(0)
    p = np.column_stack([rng.uniform(1, 47, 20), rng.uniform(-5, 5, 20)])
    h = 1e-4
    du = [(beam.displacement(p + h * e) - beam.displacement(p - h * e)) / (2 * h) for e in np.eye(2)]
    strain = np.column_stack([du[0][:, 0], du[1][:, 1], du[1][:, 0] + du[0][:, 1]])
    D = elasticity_matrix("plane_strain" if plane_strain else "plane_stress", 3e7, 0.3)
    assert np.allclose(strain @ D.T, beam.stress(p), rtol=1e-6, atol=1e-6 * 1000)
    ds = [(beam.stress(p + h * e) - beam.stress(p - h * e)) / (2 * h) for e in np.eye(2)]
    div = np.column_stack([ds[0][:, 0] + ds[1][:, 2], ds[0][:, 2] + ds[1][:, 1]])
    assert np.max(np.abs(div)) < 1e-6
    # the traction at x = L sums to -P
    q = side_quadrature(Rectangle(0, 48, -6, 6), "right", 4, 4)
    assert np.isclose(np.sum(q.weights * beam.stress(q.points)[:, 2]), -1000.0)


def test_distinct_matches_numpy_unique():
    """rowsum.distinct (used to compress each chunk's columns) = np.unique."""
    from rpim_par.core.rowsum import distinct

    rng = np.random.default_rng(3)
    values = rng.integers(0, 500, 4000)
    workspace = np.full(501, 7, dtype=np.int64)
    got, where = distinct(values, workspace)
    want, inverse = np.unique(values, return_inverse=True)
    np.testing.assert_array_equal(got, want)
    np.testing.assert_array_equal(where, inverse)


def test_owned_rows_sum_equals_the_global_sum():
    """OwnedRows keeps rows [lo, hi), sets the others aside, and sums duplicates."""
    import scipy.sparse as sp

    from rpim_par.core.rowsum import OwnedRows

    rng = np.random.default_rng(4)
    rows, cols = rng.integers(0, 10, 300), rng.integers(0, 10, 300)
    vals = rng.standard_normal(300)
    full = sp.coo_matrix((vals, (rows, cols)), shape=(10, 10)).toarray()
    acc = OwnedRows(3, 7, 10)
    acc.add(rows[:150], cols[:150], vals[:150])
    acc.add(rows[150:], cols[150:], vals[150:])
    g = acc.ghosts()
    assert np.all((g[0] < 3) | (g[0] >= 7))
    outside = full.copy()
    outside[3:7] = 0.0
    np.testing.assert_allclose(sp.coo_matrix((g[2], (g[0], g[1])), shape=(10, 10)).toarray(), outside, atol=1e-14)
    assert len(acc.ghosts()[0]) == 0  # handed over once
    np.testing.assert_allclose(acc.owned_csr().toarray(), full[3:7], atol=1e-14)


def test_nearest_cells_average_takes_every_cell_at_the_kth_distance():
    """A point at the middle of a cell edge on a grid of cell centres has two cells at
    distance 0.5 and four tied at the next distance: the average takes all six, so it
    does not depend on the order of the cells, nor on far cells given or not (what the
    halo exchange relies on: parallel.halo.nearby_cells)."""
    from rpim_par.core.volumetric import nearest_cells_average

    g = np.arange(6) + 0.5
    centres = np.column_stack([a.ravel() for a in np.meshgrid(g, g, indexing="ij")])
    pressure = np.random.default_rng(0).uniform(size=len(centres))
    point = np.array([[3.0, 2.5]])  # between the cells at (2.5, 2.5) and (3.5, 2.5)
    d = np.linalg.norm(centres - point, axis=1)
    near = d <= np.sort(d)[3]
    assert near.sum() == 6  # the 4th distance is shared by 4 cells
    w = 1.0 / d[near]
    want = np.sum(w * pressure[near]) / np.sum(w)
    shuffle = np.random.default_rng(1).permutation(len(centres))
    nearby = np.flatnonzero(d < 2.0)
    for c, p in ((centres, pressure), (centres[shuffle], pressure[shuffle]), (centres[nearby], pressure[nearby])):
        assert nearest_cells_average(point, c, p)[0] == pytest.approx(want, rel=1e-14)


@pytest.mark.parametrize("dim", [2, 3])
def test_hilbert_keys_do_not_depend_on_the_blocks(monkeypatch, dim):
    from rpim_par.core import ordering

    rng = np.random.default_rng(dim)
    pts = rng.uniform(-1.0, 2.0, (5000, dim))
    lower, upper = np.full(dim, -1.0), np.full(dim, 2.0)
    whole = hilbert_keys(pts, lower, upper)  # 5,000 points: one block
    monkeypatch.setattr(ordering, "KEY_BLOCK", 7)  # 715 blocks, the last one of 2 points
    np.testing.assert_array_equal(hilbert_keys(pts, lower, upper), whole)
