"""Volumetric-deviatoric split and the projected ("B-bar") volumetric strain.

Nearly incompressible solids lock in a displacement-only Galerkin method: the
constraint div u ~ 0, imposed at every integration point, is far more than the
displacement space can satisfy.  The projected formulation keeps the deviatoric
energy at every integration point and imposes the volumetric one only once per
background cell, on the cell average of the volumetric strain:

    a(u, v) = sum_q w_q eps(v)^T D_dev eps(u) + sum_V kappa / W_V (b_V v)(b_V u)
    b_V = sum_{q in V} w_q m^T B_q,   W_V = sum_{q in V} w_q,

with D = D_dev + kappa m m^T, m the Voigt identity and kappa = E / (3 (1 - 2 nu)) the
bulk modulus (a bounded part of kappa stays at the points, see split()).  The cell
pressure is p_V = -kappa b_V u / W_V.  With strain smoothing,
b_V is computed as the boundary integral of (2 pi r) u . n over the cell, which is
exactly int 2 pi r div u dA (in axisymmetry too), so an isochoric field has zero
projected volumetric strain.  The number of volumetric cells ([formulation] cells,
default the background cells) sets the number of constraints: about 0.1-0.3 per
DOF works (measured: Lame cylinder, 41 x 21 nodes, 20 x 10 volumetric cells: max
cell-pressure error 1.7%, 40 x 20 cells: 9.7%, same displacement error;
plane-strain cantilever at nu = 0.4999, 697 nodes: 40 x 10 cells give a tip error of
0.29%, 20 x 5 cells (too few constraints, too soft) 2.45%).
"""

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

# Bulk modulus kept at every integration point, in shear moduli (split() says why 4).
POINT_BULK = 4.0
# The mixed solve's share of the cell bulk modulus condensed into its displacement
# block, in shear moduli, at most half the cell bulk modulus ([formulation]
# condensed_bulk; parallel.mixed.bulk_split says why 0).
CONDENSED_BULK = 0.0


@dataclass(frozen=True)
class VolumetricSplit:
    """D = D_dev + kappa m m^T, kappa = kappa_points + kappa_cells.  D_dev (k, k), m (k,),
    moduli in stress units.  The stiffness uses D_points = D_dev + kappa_points m m^T at
    every integration point and kappa_cells on the cell-averaged volumetric strain."""

    D_dev: np.ndarray
    m: np.ndarray
    kappa: float
    kappa_cells: float

    @property
    def D_points(self):
        return self.D_dev + (self.kappa - self.kappa_cells) * np.outer(self.m, self.m)


def split(law, point_bulk=POINT_BULK):
    """The split of a linear elastic law (core.materials.LinearElastic) whose
    kinematics has a volumetric strain in all three directions (plane strain,
    axisymmetry; not plane stress).

    kappa_points = min(kappa / 2, point_bulk * mu) stays at every integration point: it
    penalises volumetric oscillations inside a volumetric cell, which the cell
    average alone leaves free, and stays bounded as nu -> 0.5, so it cannot lock.
    Measured on the Lame cylinder (21 x 11 .. 81 x 41 nodes): the displacement error at
    nu = 0.49999 over the one at nu = 0.3 is 1.97-2.22 with point_bulk = 0, 1.64-1.93
    with 2, 1.54-1.69 with 4."""
    kin, E, nu = law.kin, law.E, law.nu
    if kin.model == "plane_stress":
        raise ValueError("the projected formulation needs plane strain or axisymmetry, not 'plane_stress'")
    m = kin.identity
    kappa = E / (3.0 * (1.0 - 2.0 * nu))
    mu = E / (2.0 * (1.0 + nu))
    k_cells = kappa - min(0.5 * kappa, point_bulk * mu)
    return VolumetricSplit(law.D - kappa * np.outer(m, m), m, kappa, k_cells)


def recovered_stress(vol, law, strain, pressure):
    """Stored stress (npoints, len(kin.stored_stress)) of the projected formulation:
    the deviatoric part from the strain (npoints, k) plus the projected pressure
    (npoints,); in plane strain also sigma_zz = -p + 2 mu (e_zz - tr(e) / 3) with e_zz = 0."""
    sigma = strain @ vol.D_dev.T - pressure[:, None] * vol.m[None, :]
    kin = law.kin
    if "zz" in kin.stored_stress and "zz" not in kin.strains:
        szz = -pressure - 2.0 * law.shear_modulus / 3.0 * (strain[:, 0] + strain[:, 1])
        sigma = np.column_stack([sigma[:, :2], szz, sigma[:, 2]])
    return sigma


def group_rows(b, weights, m, groups, ngroups):
    """sum_{q in V} w_q m^T B_q for each group V: sparse (ngroups, ncols), from a chunk's
    strain operator b (k npoints, ncols), weights (npoints,) and group ids (npoints,)."""
    npts = len(weights)
    k = len(m)
    mw = sp.kron(sp.diags(weights), sp.csr_matrix(m[None, :]), format="csr")  # (npts, k npts)
    incidence = sp.csr_matrix((np.ones(npts), (groups, np.arange(npts))), shape=(ngroups, npts))
    assert b.shape[0] == k * npts
    return (incidence @ (mw @ b)).tocsr()


def sum_by_group(point_rows, groups, ngroups):
    """Rows (npoints, ncols) summed into their groups: (ngroups, ncols)."""
    npts = point_rows.shape[0]
    incidence = sp.csr_matrix((np.ones(npts), (groups, np.arange(npts))), shape=(ngroups, npts))
    return (incidence @ point_rows).tocsr()


def group_weights(weights, groups, ngroups):
    """W_V (ngroups,)."""
    return np.bincount(groups, weights=weights, minlength=ngroups)


def background_cell_of(points, box, cells):
    """Index (npoints,) of the background cell (nx x ny (x nz) grid, x fastest, then y)
    containing each point."""
    index = np.zeros(len(points), dtype=np.int64)
    for axis in range(len(cells) - 1, -1, -1):
        lo, hi, n = box.lower[axis], box.upper[axis], cells[axis]
        i = np.clip(((points[:, axis] - lo) / (hi - lo) * n).astype(np.int64), 0, n - 1)
        index = index * n + i
    return index


def background_cell_centres(box, cells):
    """(prod(cells), dim) centres of the background cells, in background_cell_of order."""
    h = box.lengths / np.asarray(cells)
    grids = np.meshgrid(*[np.arange(n) for n in cells[::-1]], indexing="ij")[::-1]  # x fastest
    return np.column_stack([box.lower[a] + (g.ravel() + 0.5) * h[a] for a, g in enumerate(grids)])


def nearest_cells_average(points, centres, values, k=4):
    """Values at points (npoints, dim): the inverse-distance average of the values of
    the k nearest cells (centres (ncells, dim), values (ncells,) or (ncells, m): then
    (npoints, m); the nodal pressure of the projected formulation, the nodal F where
    a node's own gradient inverts), every cell at the k-th distance included, so
    that the average does not depend on how a k-d tree breaks ties, nor on which
    other cells are given (halo.nearby_cells)."""
    from .spatial import cKDTree

    if len(points) == 0:
        return np.zeros((0, *np.shape(values)[1:]))
    k = min(k, len(centres))
    tree = cKDTree(centres)
    width = min(k + 2 ** points.shape[1], len(centres))
    while True:  # widen the query until no row's last column still ties its k-th
        dist, idx = tree.query(points, k=width)
        dist, idx = dist.reshape(len(points), width), idx.reshape(len(points), width)
        kth = dist[:, k - 1:k]
        if width == len(centres) or not np.any(dist[:, -1:] == kth):
            break
        width = min(2 * width, len(centres))
    w = 1.0 / np.maximum(dist, 1e-12 * max(1.0, float(kth.max(initial=0.0))))
    w = np.where(dist <= kth, w, 0.0)
    near = values[idx]  # (npoints, width, ...)
    w = w.reshape(w.shape + (1,) * (near.ndim - 2))
    return np.sum(w * near, axis=1) / np.sum(w, axis=1)
