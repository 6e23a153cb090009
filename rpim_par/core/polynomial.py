"""Monomial bases p(xi) used to augment the radial basis (RPIMp), in 2D
dimensionless local coordinates xi = (x - x_Q) / d_c."""

import numpy as np

TERMS = {"none": 0, "linear": 3, "quadratic": 6}


def n_terms(degree):
    """Number of monomials m of the basis `degree` ('none', 'linear', 'quadratic')."""
    return TERMS[degree]


def monomials(xi, degree):
    """p(xi): (..., m) for points xi of shape (..., 2)."""
    x, y = xi[..., 0], xi[..., 1]
    one = np.ones_like(x)
    if degree == "none":
        return np.zeros(xi.shape[:-1] + (0,))
    cols = [one, x, y]
    if degree == "quadratic":
        cols += [x * x, x * y, y * y]
    return np.stack(cols, axis=-1)


def monomials_at_origin(degree):
    """p(0) (m,) and dp/dxi(0) (m, 2): the right-hand side for the point of interest."""
    m = n_terms(degree)
    value = np.zeros(m)
    grad = np.zeros((m, 2))
    if m:
        value[0] = 1.0
        grad[1, 0] = 1.0
        grad[2, 1] = 1.0
    return value, grad
