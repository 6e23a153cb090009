"""Linear isotropic elasticity matrices D, engineering shear strains.

Voigt order: plane models [xx, yy, xy]; axisymmetric [rr, zz, tt, rz] (x = r, y = z)."""

import numpy as np


def n_strains(model):
    """Number of strain components of the model (3 or 4)."""
    return 4 if model == "axisymmetric" else 3


def elasticity_matrix(model, E, nu):
    """D (3, 3) for 'plane_stress'/'plane_strain', (4, 4) for 'axisymmetric', stress units."""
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


def stress_components(model):
    """Names of the stored stress components, in storage order."""
    if model == "plane_strain":
        return ("xx", "yy", "zz", "xy")
    if model == "axisymmetric":
        return ("rr", "zz", "tt", "rz")
    return ("xx", "yy", "xy")


def full_stress(model, nu, sigma):
    """Stored stress (npoints, k) from the model's Voigt stress: adds
    sigma_zz = nu (sigma_xx + sigma_yy) in plane strain."""
    if model == "axisymmetric":
        return sigma.copy()
    if model == "plane_strain":
        szz = nu * (sigma[:, 0] + sigma[:, 1])
        return np.column_stack([sigma[:, 0], sigma[:, 1], szz, sigma[:, 2]])
    return sigma.copy()


def von_mises(model, stress):
    """Von Mises stress (npoints,) from stored stress (npoints, k)."""
    if model in ("plane_strain", "axisymmetric"):  # both store [a, b, out-of-plane, shear]
        sxx, syy, szz, sxy = stress.T
    else:
        sxx, syy, sxy = stress.T
        szz = np.zeros_like(sxx)
    return np.sqrt(0.5 * ((sxx - syy) ** 2 + (syy - szz) ** 2 + (szz - sxx) ** 2) + 3.0 * sxy**2)
