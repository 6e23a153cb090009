"""Which path a compiled (numba) kernel module takes, the one rule for all of them:
RPIM_PAR_KERNEL = 'numba' (the kernels, an error if they do not import), 'numpy' (the
reference numpy/scipy code), or unset: the kernels where the caller says they pay
(numba's import and cache load cost 0.5-0.8 s per rank) and they import.  A kernel
module built ahead of time (core.aot_kernels: no numba, nothing to load) stands in
for the module and always pays (ahead_of_time)."""

import importlib
import os
from functools import cache

from . import aot_kernels

VARIABLE = "RPIM_PAR_KERNEL"


def requested():
    """The value of RPIM_PAR_KERNEL: '' (unset), 'numba' or 'numpy'."""
    choice = os.environ.get(VARIABLE, "").strip().lower()
    if choice not in ("", "numba", "numpy"):
        raise ValueError(f"{VARIABLE} must be 'numba' or 'numpy' (got {choice!r})")
    return choice


def ahead_of_time(name):
    """Whether core.<name> comes built ahead of time (core.aot_kernels)."""
    return aot_kernels.load() is not None and any(entry[0] == name for entry in aot_kernels.ENTRIES)


@cache
def load(name):
    """The module rpim_par.core.<name> (its ahead-of-time build where there is one), or
    the ImportError that it (or numba) raised."""
    built = aot_kernels.kernels(name)
    if built is not None:
        return built
    try:
        return importlib.import_module(f"{__package__}.{name}")
    except ImportError as exc:
        return exc


def compiled(loader, pays):
    """The kernel module that loader() returns (a module or an ImportError) when it is
    to be used, else None: forced by RPIM_PAR_KERNEL, or by default when `pays`."""
    choice = requested()
    if choice == "numpy" or (choice == "" and not pays):
        return None
    module = loader()
    if isinstance(module, ImportError):
        if choice == "numba":
            raise ImportError(f"{VARIABLE}=numba, but the compiled kernels do not import: {module}") from module
        return None
    return module
