"""How core.shape calls the compiled shape kernel, without numba: the type codes of the
radial bases, the polynomial degree codes, the per-point status codes and
basis_parameters.  Shared by the just-in-time kernel (core.shape_kernel) and its
ahead-of-time build (core.aot_kernels), which must not import numba to be used."""

from .rbf import Gaussian, Multiquadric, ThinPlateSpline

# basis type codes passed to the kernel
MULTIQUADRIC, GAUSSIAN, THIN_PLATE_SPLINE = 0, 1, 2
# polynomial degree codes
DEGREE_CODES = {"none": 0, "linear": 1, "quadratic": 2}
# per-point status, in the order the numpy path detects the failures
OK, COINCIDENT, SINGULAR, UNTRUSTED = 0, 1, 2, 3


def basis_parameters(basis):
    """(type code, p1, p2) of an rbf dataclass: multiquadric (alpha_c^2, q), Gaussian
    (alpha_c, 0), thin-plate spline (eta / 2, 0)."""
    if isinstance(basis, Multiquadric):
        return MULTIQUADRIC, float(basis.alpha_c) ** 2, float(basis.q)
    if isinstance(basis, Gaussian):
        return GAUSSIAN, float(basis.alpha_c), 0.0
    if isinstance(basis, ThinPlateSpline):
        return THIN_PLATE_SPLINE, 0.5 * float(basis.eta), 0.0
    raise TypeError(f"no compiled kernel for the radial basis {basis!r}")
