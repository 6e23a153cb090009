"""Exact solutions used for boundary data and verification."""

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class TimoshenkoCantilever:
    """Cantilever of length L and depth D, clamped (in the exact sense) at x = 0,
    loaded at x = L by a parabolic shear traction of total P pointing in -y
    (Timoshenko & Goodier).  y is measured from the mid-line.  E and nu are the
    plane-stress constants; plane strain uses E/(1-nu^2) and nu/(1-nu)."""

    L: float
    D: float
    E: float
    nu: float
    P: float
    plane_strain: bool = False
    origin: tuple = (0.0, 0.0)  # (x of the clamped end, y of the mid-line)

    @property
    def _constants(self):
        if self.plane_strain:
            return self.E / (1.0 - self.nu**2), self.nu / (1.0 - self.nu)
        return self.E, self.nu

    @property
    def inertia(self):
        return self.D**3 / 12.0

    def displacement(self, points):
        """(npoints, 2)."""
        E, nu = self._constants
        x, y = points[:, 0] - self.origin[0], points[:, 1] - self.origin[1]
        L, D, P, I = self.L, self.D, self.P, self.inertia
        ux = P * y / (6 * E * I) * ((6 * L - 3 * x) * x + (2 + nu) * (y * y - D * D / 4))
        uy = -P / (6 * E * I) * (3 * nu * y * y * (L - x) + (4 + 5 * nu) * D * D * x / 4 + (3 * L - x) * x * x)
        return np.column_stack([ux, uy])

    def stress(self, points):
        """In-plane Voigt stress [xx, yy, xy] (npoints, 3)."""
        x, y = points[:, 0] - self.origin[0], points[:, 1] - self.origin[1]
        L, D, P, I = self.L, self.D, self.P, self.inertia
        sxx = P * (L - x) * y / I
        sxy = -P / (2 * I) * (D * D / 4 - y * y)
        return np.column_stack([sxx, np.zeros_like(x), sxy])

    def tip_deflection(self):
        """u_y(L, 0)."""
        tip = np.array([[self.origin[0] + self.L, self.origin[1]]])
        return float(self.displacement(tip)[0, 1])


@dataclass(frozen=True)
class LinearField:
    """u(x) = a + G x with a (2,) and G (2, 2); the stress D [G_xx, G_yy, G_xy + G_yx]
    is constant, so body forces vanish: the field of the linear patch test."""

    coefficients: np.ndarray  # (2, 3): rows [c0, c_x, c_y] of u_x and u_y
    D: np.ndarray  # (3, 3) elasticity matrix

    def displacement(self, points):
        c = np.asarray(self.coefficients)
        return c[:, 0][None, :] + points @ c[:, 1:].T

    def stress(self, points):
        c = np.asarray(self.coefficients)
        strain = np.array([c[0, 1], c[1, 2], c[0, 2] + c[1, 1]])
        return np.tile(self.D @ strain, (len(points), 1))


@dataclass(frozen=True)
class LameCylinder:
    """Thick-walled cylinder a <= r <= b under internal pressure p, in plane strain
    (u_z = 0), as an axisymmetric (r, z) field: u_r = a^2 p / (E (b^2 - a^2))
    [(1 + nu)(1 - 2 nu) r + (1 + nu) b^2 / r]."""

    a: float
    b: float
    p: float
    E: float
    nu: float

    def displacement(self, points):
        r = points[:, 0]
        a, b, p, E, nu = self.a, self.b, self.p, self.E, self.nu
        ur = a * a * p / (E * (b * b - a * a)) * ((1 + nu) * (1 - 2 * nu) * r + (1 + nu) * b * b / r)
        return np.column_stack([ur, np.zeros_like(r)])

    def stress(self, points):
        """[rr, zz, tt, rz] (npoints, 4)."""
        r = points[:, 0]
        c = self.p * self.a**2 / (self.b**2 - self.a**2)
        srr = c * (1 - self.b**2 / r**2)
        stt = c * (1 + self.b**2 / r**2)
        szz = self.nu * (srr + stt)
        return np.column_stack([srr, szz, stt, np.zeros_like(r)])
