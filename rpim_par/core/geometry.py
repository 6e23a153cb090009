"""The problem domain (an axis-aligned rectangle) and declarative node-set predicates."""

from dataclasses import dataclass

import numpy as np

SIDES = ("left", "right", "bottom", "top")


@dataclass(frozen=True)
class Rectangle:
    """[x0, x1] x [y0, y1] (length units)."""

    x0: float
    x1: float
    y0: float
    y1: float

    @property
    def size(self):
        return max(self.x1 - self.x0, self.y1 - self.y0)

    @property
    def area(self):
        return (self.x1 - self.x0) * (self.y1 - self.y0)

    def side_coordinate(self, side):
        """(axis, value) of a side: axis 0 for left/right, 1 for bottom/top."""
        return {
            "left": (0, self.x0),
            "right": (0, self.x1),
            "bottom": (1, self.y0),
            "top": (1, self.y1),
        }[side]

    def contains(self, points, tol):
        p = np.asarray(points)
        return (
            (p[:, 0] >= self.x0 - tol)
            & (p[:, 0] <= self.x1 + tol)
            & (p[:, 1] >= self.y0 - tol)
            & (p[:, 1] <= self.y1 + tol)
        )


@dataclass(frozen=True)
class NodeSetRule:
    """Nodes satisfying every given condition (conditions left as None are ignored).

    side: one rectangle side, or 'boundary' for all of them; x, y: coordinate equal to a value (within tolerance);
    x_min/x_max/y_min/y_max: bounds (inclusive, within tolerance).
    """

    side: str = None
    x: float = None
    y: float = None
    x_min: float = None
    x_max: float = None
    y_min: float = None
    y_max: float = None
    tolerance: float = None


def select_nodes(nodes, rule, rectangle):
    """Ids (sorted int64) of the nodes (N, 2) that satisfy `rule`."""
    tol = rule.tolerance if rule.tolerance is not None else 1e-9 * rectangle.size
    keep = np.ones(len(nodes), dtype=bool)
    if rule.side == "boundary":
        on = np.zeros(len(nodes), dtype=bool)
        for side in SIDES:
            axis, value = rectangle.side_coordinate(side)
            on |= np.abs(nodes[:, axis] - value) <= tol
        keep &= on
    elif rule.side is not None:
        axis, value = rectangle.side_coordinate(rule.side)
        keep &= np.abs(nodes[:, axis] - value) <= tol
    for axis, value in ((0, rule.x), (1, rule.y)):
        if value is not None:
            keep &= np.abs(nodes[:, axis] - value) <= tol
    for axis, lo, hi in ((0, rule.x_min, rule.x_max), (1, rule.y_min, rule.y_max)):
        if lo is not None:
            keep &= nodes[:, axis] >= lo - tol
        if hi is not None:
            keep &= nodes[:, axis] <= hi + tol
    return np.flatnonzero(keep).astype(np.int64)
