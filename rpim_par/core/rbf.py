"""Radial basis functions R(r) written as functions of s = r^2 in dimensionless
coordinates (distances divided by the characteristic length d_c).

Each basis is called as f(s) -> (f, f' = df/ds), or f.value(s) -> f, so that for xi = (x - x_i) / d_c
    R = f(|xi|^2),   dR/dxi = 2 f'(|xi|^2) xi.
Multiplying R by a constant does not change RPIM shape functions, so the
dimensionless form gives the same shape functions as the paper's Eq. (6),
R = (r^2 + (a_c d_c)^2)^q, while keeping the moment matrix well scaled.
"""

from dataclasses import dataclass

import numpy as np

# The one place for the shape-parameter defaults (the case reader uses them too):
# the paper's multiquadric a_c = 2, q = 1.03; a Gaussian exp(-0.3 (r/d_c)^2); TPS eta = 4.001.
DEFAULTS = {
    "multiquadric": {"alpha_c": 2.0, "q": 1.03},
    "gaussian": {"alpha_c": 0.3},
    "thin_plate_spline": {"eta": 4.001},
}


@dataclass(frozen=True)
class Multiquadric:
    """R = (r^2 + (alpha_c d_c)^2)^q (paper Eq. 6); alpha_c >= 0, q not a non-negative integer."""

    alpha_c: float = DEFAULTS["multiquadric"]["alpha_c"]
    q: float = DEFAULTS["multiquadric"]["q"]

    def value(self, s):
        return (s + self.alpha_c**2) ** self.q

    def __call__(self, s):
        base = s + self.alpha_c**2
        value = base**self.q
        return value, self.q * value / base


@dataclass(frozen=True)
class Gaussian:
    """R = exp(-alpha_c (r / d_c)^2)."""

    alpha_c: float = DEFAULTS["gaussian"]["alpha_c"]

    def value(self, s):
        return np.exp(-self.alpha_c * s)

    def __call__(self, s):
        value = np.exp(-self.alpha_c * s)
        return value, -self.alpha_c * value


@dataclass(frozen=True)
class ThinPlateSpline:
    """R = (r / d_c)^eta with eta > 2 (not an even integer), e.g. 4.001."""

    eta: float = DEFAULTS["thin_plate_spline"]["eta"]

    def value(self, s):
        return self.__call__(s)[0]

    def __call__(self, s):
        half = 0.5 * self.eta
        safe = np.where(s > 0.0, s, 1.0)
        value = np.where(s > 0.0, safe**half, 0.0)
        deriv = np.where(s > 0.0, half * safe ** (half - 1.0), 0.0)
        return value, deriv


def make_basis(name, alpha_c=None, q=None, eta=None):
    """The basis called `name` ('multiquadric', 'gaussian', 'thin_plate_spline'); a
    parameter left as None takes its DEFAULTS value, and parameters the basis does not
    have are ignored."""
    if name not in DEFAULTS:
        raise ValueError(f"unknown radial basis {name!r}")
    given = {"alpha_c": alpha_c, "q": q, "eta": eta}
    params = {k: (v if given[k] is None else given[k]) for k, v in DEFAULTS[name].items()}
    return {"multiquadric": Multiquadric, "gaussian": Gaussian, "thin_plate_spline": ThinPlateSpline}[name](**params)
