"""Communicator helpers and collective error handling.

`Stage` wraps one step of a run: it times it (wall clock, max over ranks), pushes a
PETSc log stage of the same name (so -log_view breaks a run down the same way), and
makes failures collective: if any rank raises, every rank raises the same error
when it leaves the stage, so no rank is left waiting in a later collective call.
"""

import resource
import traceback

from mpi4py import MPI

from .. import errors
from .petsc import init

COMM = MPI.COMM_WORLD


class InternalError(errors.RpimError):
    """An unexpected exception (a bug): carries the traceback of the failing rank."""

    exit_code = 1


def rank():
    return COMM.rank


def size():
    return COMM.size


def allgather(obj):
    return COMM.allgather(obj)


def max_over_ranks(value):
    return COMM.allreduce(value, op=MPI.MAX)


def sum_over_ranks(value):
    return COMM.allreduce(value, op=MPI.SUM)


def _describe(exc):
    if isinstance(exc, errors.RpimError):
        return (type(exc).__name__, str(exc), exc.exit_code)
    return ("InternalError", "".join(traceback.format_exception(exc)), 1)


def agree(exc=None):
    """Collective: raise on every rank the error of the lowest failing rank, if any."""
    reports = COMM.allgather(None if exc is None else _describe(exc))
    for report in reports:
        if report is not None:
            name, message, code = report
            cls = getattr(errors, name, None) or InternalError
            err = cls(message)
            err.exit_code = code
            raise err


def collectively(fn, *args):
    """fn(*args) on every rank (collective): if it raises on any rank, every rank
    raises that error here, so that the collective calls that follow are reached by
    all ranks or none."""
    result, failure = None, None
    try:
        result = fn(*args)
    except Exception as exc:  # noqa: BLE001 (reported on every rank by agree)
        failure = exc
    agree(failure)
    return result


_EVENTS = {}


def event(name):
    """PETSc log event `name` (a context manager), registered once: -log_view
    shows it inside the stage where it runs."""
    if name not in _EVENTS:
        _EVENTS[name] = init().Log.Event(name)
    return _EVENTS[name]


PEAK_AFTER_STAGE = {}  # {stage name: this rank's peak resident memory (MB) when it ended}
RESIDENT_AFTER_STAGE = {}  # {stage name: this rank's resident memory (MB) when it ended}


def peak_rss_mb():
    """This rank's peak resident set size so far (MB; Linux reports kB)."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def resident_mb():
    """This rank's resident set size now (MB; VmRSS of /proc/self/status), or None
    where the system has no such file."""
    try:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith("VmRSS:"):
                    return int(line.split()[1]) / 1024.0
    except OSError:
        pass
    return None


def shared_mb():
    """This rank's resident pages that it shares with other processes (MB: Shared_Clean
    + Shared_Dirty of /proc/self/smaps_rollup: library code, MPI's shared memory), which
    the resident sizes of R processes count R times; None where the file is missing."""
    try:
        with open("/proc/self/smaps_rollup") as f:
            kb = sum(int(line.split()[1]) for line in f if line.startswith(("Shared_Clean:", "Shared_Dirty:")))
        return kb / 1024.0
    except (OSError, ValueError, IndexError):
        return None


class Stage:
    """Context manager: `with Stage("assembly", timings):` (collective).  Also notes
    this rank's peak and resident memory at its end in PEAK_AFTER_STAGE and
    RESIDENT_AFTER_STAGE.  (The freed heap is not handed back at each stage's end:
    measured at 10^6 nodes on 2 ranks, it lowered the resident memory between stages
    but not the peak, inside GAMG's set-up, and the pages faulted in again cost the
    assembly and the set-up 4 s each: README "Memory per rank".)"""

    def __init__(self, name, timings):
        self.name, self.timings = name, timings
        PETSc = init()
        self._log = PETSc.Log.Stage(name)

    def __enter__(self):
        self._log.push()
        self._t0 = MPI.Wtime()
        return self

    def __exit__(self, exc_type, exc, tb):
        self._log.pop()
        elapsed = MPI.Wtime() - self._t0
        PEAK_AFTER_STAGE[self.name] = peak_rss_mb()
        RESIDENT_AFTER_STAGE[self.name] = resident_mb()
        agree(exc)
        self.timings[self.name] = self.timings.get(self.name, 0.0) + max_over_ranks(elapsed)
        return False
