"""Nearly incompressible neo-Hookean solid, total Lagrangian (pure numpy, batched).

Strain energy per unit reference volume (the decoupled form of Simo & Taylor, and
e.g. Bonet & Wood, "Nonlinear continuum mechanics for finite element analysis",
2nd ed., 2008, section 6.5):

    W(F) = mu / 2 (Ibar_1 - 3) + kappa / 2 (J - 1)^2,   Ibar_1 = J^(-2/3) tr(F^T F),

with J = det F, mu the shear modulus and kappa the bulk modulus, from E and nu as in
the linear law: mu = E / (2 (1 + nu)), kappa = E / (3 (1 - 2 nu)).  Its first
Piola-Kirchhoff stress and consistent tangent A = dP/dF at F = I are exactly the
linear elasticity tensor of (E, nu), so the law reduces to core.materials.LinearElastic
in the small-strain limit (tests/test_hyperelastic.py).

F is always 3 x 3: plane strain has F[2, 2] = 1, axisymmetry the hoop stretch
F[2, 2] = 1 + u_r / R (core.kinematics.Kinematics.gradients).  Plane stress would
need F[2, 2] solved from sigma_zz = 0 and is not offered.

The locking-free form splits the bulk energy as the linear projected formulation does
(core.volumetric): kappa_points (J - 1)^2 / 2 at every integration point and
kappa_cells (theta - 1)^2 / 2 on the cell-averaged J, theta = sum w J / sum w
(a mean-dilatation method: Nagtegaal, Parks & Rice 1974; Simo, Taylor & Pister 1985).
"""

from dataclasses import dataclass

import numpy as np


def inverse_transpose(F):
    """(F^-T (npoints, 3, 3), J (npoints,))."""
    J = np.linalg.det(F)
    return np.linalg.inv(F).transpose(0, 2, 1), J


def jacobian_derivatives(F):
    """J, dJ/dF = J F^-T (npoints, 3, 3) and d2J/dF2 (npoints, 3, 3, 3, 3) =
    J (Q_iJ Q_kL - Q_kJ Q_iL) with Q = F^-T."""
    Q, J = inverse_transpose(F)
    JQ = J[:, None, None] * Q
    d2 = J[:, None, None, None, None] * (np.einsum("piJ,pkL->piJkL", Q, Q) - np.einsum("pkJ,piL->piJkL", Q, Q))
    return J, JQ, d2


@dataclass(frozen=True)
class NeoHookean:
    """The decoupled neo-Hookean law of E (stress units) and nu, for a model's
    kinematics (plane strain or axisymmetry).  kappa_points: the bulk modulus kept at
    the points (the rest, kappa - kappa_points, acts on cell averages of J); default:
    all of it."""

    kin: object
    E: float
    nu: float
    kappa_points: float = None

    def __post_init__(self):
        if self.kin.model == "plane_stress":
            raise ValueError("the neo-Hookean law needs plane strain or axisymmetry, not 'plane_stress'")

    @property
    def shear_modulus(self):
        return self.E / (2.0 * (1.0 + self.nu))

    @property
    def bulk_modulus(self):
        return self.E / (3.0 * (1.0 - 2.0 * self.nu))

    def energy(self, F):
        """W (npoints,) per unit reference volume (with the point part of the bulk energy)."""
        J = np.linalg.det(F)
        I1 = np.einsum("pij,pij->p", F, F)
        k = self.bulk_modulus if self.kappa_points is None else self.kappa_points
        return 0.5 * self.shear_modulus * (J ** (-2.0 / 3.0) * I1 - 3.0) + 0.5 * k * (J - 1.0) ** 2

    def evaluate(self, F, state=None):
        """(P (npoints, 3, 3), A = dP/dF (npoints, 3, 3, 3, 3) with A[p, i, J, k, L] =
        dP_iJ / dF_kL, state unchanged).  Where J <= 0 (an inverted point, e.g. a line
        search trial too far) P and A are NaN, which a Newton solver reads as a failed
        step (no warning is printed)."""
        with np.errstate(invalid="ignore", divide="ignore"):
            P, A = self._evaluate(F)
        bad = ~(np.linalg.det(F) > 0)
        if np.any(bad):
            P[bad] = np.nan
            A[bad] = np.nan
        return P, A, state

    def _evaluate(self, F):
        mu = self.shear_modulus
        k = self.bulk_modulus if self.kappa_points is None else self.kappa_points
        J, JQ, d2J = jacobian_derivatives(F)
        Q = JQ / J[:, None, None]
        I1 = np.einsum("pij,pij->p", F, F)
        c = mu * J ** (-2.0 / 3.0)
        P_iso = c[:, None, None] * (F - (I1 / 3.0)[:, None, None] * Q)
        eye = np.eye(3)
        A = c[:, None, None, None, None] * (
            np.einsum("ik,JL->iJkL", eye, eye)[None]
            - (2.0 / 3.0) * np.einsum("pkL,piJ->piJkL", F, Q)
            + (I1 / 3.0)[:, None, None, None, None] * np.einsum("pkJ,piL->piJkL", Q, Q))
        A -= (2.0 / 3.0) * np.einsum("piJ,pkL->piJkL", P_iso, Q)
        p = k * (J - 1.0)  # U'(J) of the point part
        A += k * np.einsum("piJ,pkL->piJkL", JQ, JQ) + p[:, None, None, None, None] * d2J
        return P_iso + p[:, None, None] * JQ, A

    def cauchy(self, F, P):
        """Cauchy stress sigma = P F^T / J (npoints, 3, 3)."""
        J = np.linalg.det(F)
        return np.einsum("piJ,pkJ->pik", P, F) / J[:, None, None]


def reduce(kin, P, A):
    """P and A on the model's gradient components (core.kinematics: kin.gradients):
    (npoints, m) and (npoints, m, m)."""
    ii = np.array([c[0] for c in kin.gradients])
    jj = np.array([c[1] for c in kin.gradients])
    return P[:, ii, jj], A[:, ii, jj][:, :, ii, jj]


def voigt_stress(kin, sigma):
    """Stored stress components (npoints, len(kin.stored_stress)) of Cauchy stresses
    (npoints, 3, 3): 'xx'/'rr' -> [0, 0], 'yy'/'zz' -> [1, 1] in plane, 'zz' of plane
    strain and 'tt' -> [2, 2], shear -> [0, 1]."""
    out = []
    for name in kin.stored_stress:
        if name in ("xx", "rr"):
            out.append(sigma[:, 0, 0])
        elif name == "yy" or (name == "zz" and kin.hoop is not None):
            out.append(sigma[:, 1, 1])
        elif name in ("zz", "tt"):
            out.append(sigma[:, 2, 2])
        else:
            out.append(sigma[:, 0, 1])
    return np.column_stack(out)
