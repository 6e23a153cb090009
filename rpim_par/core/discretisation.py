"""The RPIM approximation of a case: nodes, their solver numbering, the model's
kinematics, the radial basis, the polynomial terms and the support rule, bundled so
that kernels take one argument instead of six."""

from dataclasses import dataclass
from typing import Callable

import numpy as np

from .kinematics import Kinematics
from .shape import shape_functions


@dataclass(frozen=True)
class Discretisation:
    """nodes (N, dim) in the case's order; order (N,) the solver index of each node
    (the partition order); kin the model's Kinematics; basis (core.rbf) and degree
    ('none', 'linear', 'quadratic') of the shape functions; find(points) -> the
    supports (core.support.Supports) of evaluation points (npoints, dim); tree the
    k-d tree (scipy cKDTree) over the nodes that `find` searches.  A rank's
    discretisation holds only the nodes its supports can reach (restricted): ids
    (len(nodes),) their case indices, total_nodes the problem's node count; None:
    every node, in case order.  Support indices index `nodes`, `order` and `ids`."""

    nodes: np.ndarray
    order: np.ndarray
    kin: Kinematics
    basis: object
    degree: str
    find: Callable
    tree: object = None
    ids: np.ndarray = None
    total_nodes: int = None

    @property
    def dim(self):
        return self.kin.dim

    @property
    def ndof(self):
        """Number of global DOFs, dim per node of the problem."""
        return self.kin.dim * (len(self.nodes) if self.total_nodes is None else self.total_nodes)

    def solver_index(self, index):
        """The solver indices of support indices `index` (any shape; -1 padding kept)."""
        return _padded_take(self.order, index)

    def case_index(self, index):
        """The case indices of support indices `index` (any shape; -1 padding kept)."""
        return index if self.ids is None else _padded_take(self.ids, index)

    def shape_functions(self, points, supports):
        """core.shape.ShapeFunctions at points (npoints, dim) for their supports."""
        return shape_functions(points, self.nodes, supports, self.basis, self.degree)

    def local_dofs(self, index):
        """(npoints, dim n) global DOFs of each point's support nodes, -1 for padding."""
        return self.kin.dofs(self.solver_index(index)).reshape(index.shape[0], -1)


def _padded_take(values, index):
    """values[index] where index >= 0, -1 where it is padding (-1)."""
    if index.size and index.min() >= 0:  # no padding (e.g. nearest supports): one take
        return values[index]
    return np.where(index >= 0, values[np.where(index >= 0, index, 0)], -1)
