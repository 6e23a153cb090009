"""Initialise petsc4py once, with the PETSc options of the command line."""

import sys

from mpi4py import MPI  # noqa: F401  (must precede petsc4py: it loads libmpi)
import petsc4py

_initialised = False


def init(petsc_args=()):
    """Initialise PETSc with `petsc_args` (e.g. ['-ksp_monitor']); returns the PETSc module."""
    global _initialised
    if not _initialised:
        petsc4py.init([sys.argv[0]] + list(petsc_args))
        _initialised = True
    from petsc4py import PETSc

    return PETSc


def quiet_unused_options():
    """Keep PetscFinalize from listing the options no PETSc object read ("WARNING! There
    are options you set that were not used!", "Option left: ..."): after an error exit
    they are expected (the run stopped before reading them) and would bury the error
    line.  An -options_left given on the command line still wins."""
    opts = init().Options()
    if not opts.hasName("options_left"):
        opts["options_left"] = "0"
