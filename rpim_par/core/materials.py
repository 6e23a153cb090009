"""Material laws.  A law gives, at a batch of points, the stress and the consistent
tangent for a given strain, and carries its state (none for elasticity):

    stress, tangent, state = law.evaluate(strain, state)

with strain and stress (npoints, n_strain) in the model's Voigt order
(core.kinematics, engineering shear strains) and tangent either one (n_strain,
n_strain) matrix valid at every point or (npoints, n_strain, n_strain).  The
assembly (core.assembly) takes either.  Linear isotropic elasticity is the first law;
core.volumetric splits it for the projected formulation.
"""

from dataclasses import dataclass, field

import numpy as np

from .kinematics import Kinematics


def elasticity_matrix(model, E, nu):
    """D (3, 3) for 'plane_stress'/'plane_strain', (4, 4) for 'axisymmetric', (6, 6) for
    'solid' (Voigt [xx, yy, zz, yz, xz, xy], engineering shear strains), stress units."""
    if model == "solid":
        lam, mu = E * nu / ((1.0 + nu) * (1.0 - 2.0 * nu)), E / (2.0 * (1.0 + nu))
        D = np.zeros((6, 6))
        D[:3, :3] = lam
        D[[0, 1, 2], [0, 1, 2]] += 2.0 * mu
        D[[3, 4, 5], [3, 4, 5]] = mu
        return D
    if model == "axisymmetric":
        c = E / ((1.0 + nu) * (1.0 - 2.0 * nu))
        a, b = 1.0 - nu, nu
        return c * np.array([[a, b, b, 0.0], [b, a, b, 0.0], [b, b, a, 0.0], [0.0, 0.0, 0.0, 0.5 - nu]])
    if model == "plane_stress":
        c = E / (1.0 - nu * nu)
        return c * np.array([[1.0, nu, 0.0], [nu, 1.0, 0.0], [0.0, 0.0, 0.5 * (1.0 - nu)]])
    if model == "plane_strain":
        c = E / ((1.0 + nu) * (1.0 - 2.0 * nu))
        return c * np.array([[1.0 - nu, nu, 0.0], [nu, 1.0 - nu, 0.0], [0.0, 0.0, 0.5 - nu]])
    raise ValueError(f"unknown model {model!r}")


@dataclass(frozen=True)
class LinearElastic:
    """sigma = D eps, isotropic: Young's modulus E (stress units), Poisson's ratio nu."""

    kin: Kinematics
    E: float
    nu: float
    D: np.ndarray = field(init=False, repr=False)

    def __post_init__(self):
        object.__setattr__(self, "D", elasticity_matrix(self.kin.model, self.E, self.nu))

    @property
    def shear_modulus(self):
        return self.E / (2.0 * (1.0 + self.nu))

    def evaluate(self, strain, state=None):
        """(stress (npoints, k), tangent D (k, k) at every point, state unchanged)."""
        return strain @ self.D.T, self.D, state

    def stored_stress(self, stress, strain=None):
        """The stored stress components (kin.stored_stress) from the Voigt stress:
        plane strain adds sigma_zz = nu (sigma_xx + sigma_yy)."""
        if "zz" in self.kin.stored_stress and "zz" not in self.kin.strains:
            szz = self.nu * (stress[:, 0] + stress[:, 1])
            return np.column_stack([stress[:, 0], stress[:, 1], szz, stress[:, 2]])
        return stress.copy()


def von_mises(names, stress):
    """Von Mises stress (npoints,) from stored stress (npoints, k) with component names
    `names` (normal components have equal letters, e.g. 'xx', 'tt'; absent normal
    components are zero, as sigma_zz in plane stress)."""
    normal = [i for i, c in enumerate(names) if c[0] == c[1]]
    shear = [i for i, c in enumerate(names) if c[0] != c[1]]
    s = np.zeros((len(stress), 3))
    s[:, :len(normal)] = stress[:, normal]
    d = (s[:, 0] - s[:, 1]) ** 2 + (s[:, 1] - s[:, 2]) ** 2 + (s[:, 2] - s[:, 0]) ** 2
    return np.sqrt(0.5 * d + 3.0 * np.sum(stress[:, shear] ** 2, axis=1))
