"""The rigid punch's geometry and the augmented-Lagrangian force of core/contact.py
(pure numpy): depth and normal of the rounded edge, their continuity, the consistent
derivative, and the sharp edge as the limit rho = 0."""

import numpy as np
import pytest

from rpim_par.core.contact import ContactState, SideWallContact

RADIUS, FACE, TRAVEL = 5.0, 80.0, -10.0


def punch(points, rho, k=3.0):
    points = np.asarray(points, dtype=float)
    return SideWallContact(np.arange(len(points)), points, RADIUS, FACE, TRAVEL, k, rho)


def test_depth_and_normal_on_each_part_of_a_rounded_punch():
    """At t = 0.1 the face is at z = 79: the flat face, the arc centred at
    (radius - rho, face + rho) and the side wall, each with its closed-form depth."""
    rho = 0.5
    pts = np.array([[2.0, 79.3],            # under the flat face, 0.3 inside
                    [5.2, 85.0],            # beside the wall, 0.2 outside
                    [4.9, 85.0],            # inside the wall by 0.1
                    [4.5 + 0.3 * np.cos(-0.6), 79.5 + 0.3 * np.sin(-0.6)]])  # 0.3 from the arc's centre
    depth, normal, curvature = punch(pts, rho).closest(np.zeros_like(pts), 0.1)
    assert np.allclose(depth, [0.3, -0.2, 0.1, 0.2])
    assert np.allclose(normal[:3], [[0.0, -1.0], [1.0, 0.0], [1.0, 0.0]])
    assert np.allclose(normal[3], [np.cos(-0.6), np.sin(-0.6)])
    assert np.allclose(curvature, [0.0, 0.0, 0.0, 1.0 / 0.3])


def test_depth_and_normal_are_continuous_around_the_rounded_edge():
    """Along a path 0.05 outside the rounded punch (under the face, around the arc,
    beside the wall), the depth is -0.05 everywhere and the normal turns by O(step)
    between neighbours; the sharp edge's normal jumps on the same path."""
    rho, gap = 0.5, 0.05
    centre = np.array([RADIUS - rho, FACE + rho])
    a = np.linspace(-np.pi / 2, 0.0, 2001)
    arc = centre + (rho + gap) * np.stack([np.cos(a), np.sin(a)], axis=1)
    under = np.stack([np.linspace(3.0, centre[0], 500), np.full(500, FACE - gap)], axis=1)
    beside = np.stack([np.full(500, RADIUS + gap), np.linspace(centre[1], 82.0, 500)], axis=1)
    path = np.concatenate([under, arc, beside])
    depth, normal, _ = punch(path, rho).closest(np.zeros_like(path), 0.0)
    step = np.max(np.linalg.norm(np.diff(path, axis=0), axis=1))
    assert np.allclose(depth, -gap, atol=1e-12)
    assert np.max(np.linalg.norm(np.diff(normal, axis=0), axis=1)) < 2.0 * step / (rho + gap)
    _, sharp_normal, _ = punch(path, 0.0).closest(np.zeros_like(path), 0.0)
    assert np.max(np.linalg.norm(np.diff(sharp_normal, axis=0), axis=1)) > 0.5  # the sharp edge's normal jumps


@pytest.mark.parametrize("rho", [0.0, 0.5])
def test_force_derivative_matches_finite_differences(rho):
    """dforce/du of fixed_set_force against central differences, on every part of the
    punch (active nodes) and zero on an inactive one."""
    pts = np.array([[2.0, 79.3], [4.9, 85.0], [4.7, 79.2], [4.6, 79.1], [6.0, 85.0]])
    c = punch(pts, rho, k=7.0)
    state = ContactState(np.array([0.4, 1.1, 0.3, 0.0, 0.0]), np.array([True, True, True, True, False]))
    u = np.random.default_rng(1).normal(scale=0.01, size=pts.shape)
    force, derivative = c.fixed_set_force(u, 0.1, state)
    h = 1e-6
    for j in range(2):
        du = np.zeros_like(u)
        du[:, j] = h
        fd = (c.fixed_set_force(u + du, 0.1, state)[0] - c.fixed_set_force(u - du, 0.1, state)[0]) / (2 * h)
        assert np.allclose(derivative[:, :, j], fd, atol=1e-6), (j, derivative[:, :, j], fd)
    assert np.all(force[4] == 0.0) and np.all(derivative[4] == 0.0)


def test_sharp_edge_pushes_through_the_nearer_surface():
    """rho = 0: a node inside the sharp punch goes out through the nearer of the wall and
    the face; a node outside the corner has a negative depth (its distance to the edge)."""
    pts = np.array([[4.9, 80.5], [4.0, 80.05], [5.3, 79.6]])
    depth, normal, curvature = punch(pts, 0.0).closest(np.zeros_like(pts), 0.0)
    assert np.allclose(depth, [0.1, 0.05, -0.5])
    assert np.allclose(normal[:2], [[1.0, 0.0], [0.0, -1.0]])
    assert np.allclose(normal[2], [0.6, -0.8])
    assert np.allclose(curvature[:2], 0.0)


def test_uzawa_update_activates_entering_nodes_and_releases_pulling_ones():
    """A node that enters becomes active with lambda = 0; an active node keeps
    lambda + k d while it is positive and is released when the punch would pull it."""
    pts = np.array([[4.9, 85.0], [5.5, 85.0], [5.05, 85.0], [4.95, 85.0], [5.05, 85.0]])
    c = punch(pts, 0.5, k=10.0)
    state = ContactState(np.array([0.0, 0.0, 0.2, 0.0, 0.6]), np.array([False, False, True, True, True]))
    new = c.update(np.zeros_like(pts), 0.0, state)
    assert list(new.active) == [True, False, False, True, True]
    assert np.allclose(new.lam, [0.0, 0.0, 0.0, 0.5, 0.1])
