"""The problem domain (an axis-aligned box: a rectangle in 2D, a brick in 3D) and
declarative node-set predicates.

Sides: left/right are x = x0 / x1; bottom/top are the last (vertical) axis, y in 2D
and z in 3D; front/back are y = y0 / y1 in 3D."""

from dataclasses import dataclass

import numpy as np

SIDES = ("left", "right", "bottom", "top")
SIDES_3D = ("left", "right", "front", "back", "bottom", "top")
AXES = "xyz"


def sides(dim):
    """The side names of a box in `dim` dimensions."""
    return SIDES if dim == 2 else SIDES_3D


@dataclass(frozen=True)
class Box:
    """[lower[0], upper[0]] x ... (length units), dim = len(lower) = 2 or 3."""

    lower: tuple
    upper: tuple

    @property
    def dim(self):
        return len(self.lower)

    # the bounds by name (2D code reads best with them); z0, z1 in 3D only
    x0 = property(lambda self: self.lower[0])
    x1 = property(lambda self: self.upper[0])
    y0 = property(lambda self: self.lower[1])
    y1 = property(lambda self: self.upper[1])
    z0 = property(lambda self: self.lower[2])
    z1 = property(lambda self: self.upper[2])

    @property
    def lengths(self):
        """(dim,) edge lengths."""
        return np.subtract(self.upper, self.lower, dtype=float)

    @property
    def size(self):
        return float(self.lengths.max())

    @property
    def area(self):
        """Area in 2D, volume in 3D (the box's measure)."""
        return float(np.prod(self.lengths))

    volume = area

    @property
    def sides(self):
        return sides(self.dim)

    def side_coordinate(self, side):
        """(axis, value) of a side (see the module docstring)."""
        vertical = self.dim - 1
        axis, high = {"left": (0, False), "right": (0, True), "bottom": (vertical, False),
                      "top": (vertical, True), "front": (1, False), "back": (1, True)}[side]
        if side in ("front", "back") and self.dim != 3:
            raise KeyError(side)
        return axis, (self.upper if high else self.lower)[axis]

    def side_normal(self, side):
        """Outward unit normal (dim,) of a side."""
        axis, _ = self.side_coordinate(side)
        n = np.zeros(self.dim)
        n[axis] = 1.0 if side in ("right", "top", "back") else -1.0
        return n

    def contains(self, points, tol):
        p = np.asarray(points)
        return np.all((p >= np.asarray(self.lower) - tol) & (p <= np.asarray(self.upper) + tol), axis=1)


def Rectangle(x0, x1, y0, y1):  # noqa: N802 (the 2D box, kept as the constructor 2D code reads best with)
    """The 2D Box [x0, x1] x [y0, y1]."""
    return Box((float(x0), float(y0)), (float(x1), float(y1)))


@dataclass(frozen=True)
class NodeSetRule:
    """Nodes satisfying every given condition (conditions left as None are ignored).

    side: one box side, or 'boundary' for all of them; x, y, z: coordinate equal to a
    value (within tolerance); x_min/x_max/...: bounds (inclusive, within tolerance);
    r_max (3D): distance from the z axis (x = y = 0), sqrt(x^2 + y^2), at most r_max.
    """

    side: str = None
    x: float = None
    y: float = None
    x_min: float = None
    x_max: float = None
    y_min: float = None
    y_max: float = None
    tolerance: float = None
    z: float = None
    z_min: float = None
    z_max: float = None
    r_max: float = None


def select_nodes(nodes, rule, box):
    """Ids (sorted int64) of the nodes (N, dim) that satisfy `rule`."""
    tol = rule.tolerance if rule.tolerance is not None else 1e-9 * box.size
    keep = np.ones(len(nodes), dtype=bool)
    if rule.side == "boundary":
        on = np.zeros(len(nodes), dtype=bool)
        for side in box.sides:
            axis, value = box.side_coordinate(side)
            on |= np.abs(nodes[:, axis] - value) <= tol
        keep &= on
    elif rule.side is not None:
        axis, value = box.side_coordinate(rule.side)
        keep &= np.abs(nodes[:, axis] - value) <= tol
    for axis, name in enumerate(AXES[:nodes.shape[1]]):
        value, lo, hi = (getattr(rule, name + suffix) for suffix in ("", "_min", "_max"))
        if value is not None:
            keep &= np.abs(nodes[:, axis] - value) <= tol
        if lo is not None:
            keep &= nodes[:, axis] >= lo - tol
        if hi is not None:
            keep &= nodes[:, axis] <= hi + tol
    if rule.r_max is not None:
        keep &= np.hypot(nodes[:, 0], nodes[:, 1]) <= rule.r_max + tol
    return np.flatnonzero(keep).astype(np.int64)
