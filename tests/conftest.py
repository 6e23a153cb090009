import os

# Keep BLAS single-threaded: tests also run two MPI ranks on two cores.
os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

# Every required dependency (pyproject.toml) must be importable: a missing one fails the
# whole run at collection, instead of skipping the tests that use it.  mpi4py first:
# a cached PETSc wheel finds libmpi only then (DEVELOPERS.md).
import mpi4py.MPI  # noqa: E402,F401
import petsc4py.PETSc  # noqa: E402,F401
import h5py  # noqa: E402,F401
import matplotlib  # noqa: E402,F401
import numba  # noqa: E402,F401
import numpy  # noqa: E402,F401
import pykdtree.kdtree  # noqa: E402,F401
import pyvista  # noqa: E402,F401
import scipy  # noqa: E402,F401
