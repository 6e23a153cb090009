"""A chunk's strain operator held as one dense block per point (a smoothing cell):
the form core.operator_kernel.smoothed_blocks builds and the chunk product
(core.product_kernel.cell_block_product) takes, without the CSR matrix between them
(core.strain_operators' smoothed operator returns it where its caller asks:
integration chunks(..., cell_blocks=True))."""

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp


@dataclass(frozen=True)
class CellBlocks:
    """node_ptr (npoints + 1,) int64: point p's nodes are nodes[node_ptr[p]:node_ptr[p
    + 1]] (solver numbers, ascending); blocks (k dim node_ptr[-1],) float64: point
    p's rows, (k, dim m_p) row-major from k dim node_ptr[p], column dim x + a the
    axis a of its x-th node (DOF dim node + a); k rows per point, dim DOFs per node,
    ndof the problem's DOFs.  As a matrix: the CSR (k npoints, ndof + 1) of tocsr."""

    node_ptr: np.ndarray
    nodes: np.ndarray
    blocks: np.ndarray
    k: int
    dim: int
    ndof: int

    @property
    def npoints(self):
        return len(self.node_ptr) - 1

    @property
    def shape(self):
        """The shape of the strain operator as a matrix (the dummy column ndof included)."""
        return self.k * self.npoints, self.ndof + 1

    @property
    def nbytes(self):
        return self.node_ptr.nbytes + self.nodes.nbytes + self.blocks.nbytes

    def tocsr(self):
        """The CSR (k npoints, ndof + 1) of the blocks' nonzero entries, columns sorted
        within each row."""
        k, dim = self.k, self.dim
        m = np.diff(self.node_ptr)  # nodes per point
        width = dim * m
        sizes = k * width
        point = np.repeat(np.arange(self.npoints), sizes)
        offset = np.arange(len(self.blocks)) - np.repeat(k * dim * self.node_ptr[:-1], sizes)
        row_in_point, column = offset // width[point], offset % width[point]
        node = self.nodes[self.node_ptr[point] + column // dim]
        keep = self.blocks != 0.0
        rows = (k * point + row_in_point)[keep]
        cols = (dim * node + column % dim)[keep]
        return sp.csr_matrix((self.blocks[keep], (rows, cols)), shape=self.shape)
