"""Exceptions that reach the user as one sentence and an exit code (no traceback)."""


class RpimError(Exception):
    """Base class of every error the user can act on."""

    exit_code = 1


class CaseError(RpimError):
    """The case file (or a file it names) is invalid, or the run it describes would not
    fit in this machine's memory (rpim_par/core/memory.py)."""

    exit_code = 2


class NumericalError(RpimError):
    """The discretisation is numerically unusable (e.g. a singular moment matrix)."""

    exit_code = 3


class SolverError(RpimError):
    """The linear solver did not converge, or PETSc refused one of its types or options."""

    exit_code = 4
