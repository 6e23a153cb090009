"""The result files of a run, written collectively: rank 0 writes them (io.output)
and reads the fields from the ranks that hold them, range by range
(nodal_fields); an error on rank 0 is raised on every rank, and no file is left
half-written (io.output writes each under a temporary name, then renames it)."""

from .io import output
from .nodal_fields import RankZeroView, end_requests, serve_requests
from .parallel import comm


def write(case, results, fields, cells=None, steps=(), output_dir=None):
    """Collective: the enabled outputs of `case` from `results` (rank 0's dict) and the
    NodalFields `fields` (coordinates, displacement, stress, von_mises), `cells`
    (centres, pressure: the projected formulation's cells, or None) and `steps` (a
    finite-strain run's fields per converged step, in the order of results["steps"]).
    Returns the paths written on rank 0, [] on the others."""
    held = [fields, cells, *steps]
    if comm.rank() != 0:
        serve_requests(held)
        comm.agree(None)
        return []
    views = [None if f is None else RankZeroView(f, key) for key, f in enumerate(held)]
    viewed = dict(results, fields=views[0], cells=views[1])
    if steps:
        viewed["steps"] = [dict(step, fields=view) for step, view in zip(results["steps"], views[2:])]
    written, failure = [], None
    try:
        written = output.write(case, viewed, output_dir)
    except Exception as exc:  # noqa: BLE001 (raised on every rank by agree)
        failure = exc
    finally:
        end_requests()
    comm.agree(failure)
    return written
