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
    """u(x) = a + G x with a (dim,) and G (dim, dim); the stress D eps(G) is constant,
    so body forces vanish: the field of the linear patch test.  Voigt strain: 2D
    [G_xx, G_yy, G_xy + G_yx]; 3D [xx, yy, zz, yz, xz, xy] (core.kinematics)."""

    coefficients: np.ndarray  # (dim, dim + 1): rows [c0, c_x, c_y(, c_z)] of each component
    D: np.ndarray  # (3, 3) or (6, 6) elasticity matrix

    def displacement(self, points):
        c = np.asarray(self.coefficients)
        return c[:, 0][None, :] + points @ c[:, 1:].T

    def stress(self, points):
        G = np.asarray(self.coefficients)[:, 1:]
        if len(G) == 2:
            strain = np.array([G[0, 0], G[1, 1], G[0, 1] + G[1, 0]])
        else:
            strain = np.array([G[0, 0], G[1, 1], G[2, 2], G[1, 2] + G[2, 1], G[0, 2] + G[2, 0], G[0, 1] + G[1, 0]])
        return np.tile(self.D @ strain, (len(points), 1))


@dataclass(frozen=True)
class BentBar:
    """Pure bending of a prismatic 3D bar along x in the x-y plane: sigma_xx = -E k y,
    every other stress zero (k the curvature, 1/length), so the lateral faces are
    traction-free and any cross-section carries the bending moment only; the exact
    displacement (Timoshenko & Goodier, pure bending of prismatic bars)

        u_x = -k x y,   u_y = k/2 (x^2 + nu (y^2 - z^2)),   u_z = nu k y z,

    with (x, y, z) measured from `origin` (the bar's end, on its axis).  Quadratic:
    a linear-basis RPIM does not reproduce it, so it measures a convergence rate."""

    curvature: float
    E: float
    nu: float
    origin: tuple = (0.0, 0.0, 0.0)

    def displacement(self, points):
        """(npoints, 3)."""
        x, y, z = (np.asarray(points) - np.asarray(self.origin)).T
        k, nu = self.curvature, self.nu
        return np.column_stack([-k * x * y, 0.5 * k * (x * x + nu * (y * y - z * z)), nu * k * y * z])

    def stress(self, points):
        """Voigt stress [xx, yy, zz, yz, xz, xy] (npoints, 6)."""
        y = np.asarray(points)[:, 1] - self.origin[1]
        s = np.zeros((len(y), 6))
        s[:, 0] = -self.E * self.curvature * y
        return s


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
