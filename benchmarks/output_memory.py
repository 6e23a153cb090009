"""What the stress recovery and the output add to each rank's memory (issue #14:
no rank should need a whole field to write the results).

    mpiexec -n 8 .venv/bin/python benchmarks/output_memory.py cases/scaling/indentation_1000k.toml

Runs the case in-process on every rank as the command line does (fields not
gathered after the output) and, on each rank, resets the peak resident size
(Linux: `5` into /proc/self/clear_refs) when the stress recovery starts, then reads
it (VmHWM) when the result files are written: the peak of those two stages against
the resident size they started from.  Prints one row per rank: resident at the
start (MB), peak in the two stages (MB), their difference, and the largest array
that the two stages could have needed on rank 0 (one whole field, MB) for scale.
Works on checkouts before nodal_fields.py too (the fields gathered on rank 0,
io.output.write called on rank 0 alone), so that a worktree of an older commit can
run it side by side.
"""

import argparse
import inspect
import os
import sys
import tempfile

from mpi4py import MPI  # before petsc4py (a cached PETSc wheel finds libmpi this way)

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))

from rpim_par import driver  # noqa: E402
from rpim_par.io.case import load_case  # noqa: E402


def _status_mb(key):
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith(key + ":"):
                return int(line.split()[1]) / 1024.0
    raise RuntimeError(f"no {key} in /proc/self/status")


def _reset_peak():
    with open("/proc/self/clear_refs", "w") as f:
        f.write("5")


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("case")
    args = parser.parse_args()
    comm = MPI.COMM_WORLD
    case = load_case(args.case)
    marks = {}
    recover = driver.recover_stress

    def recover_marked(*a, **k):
        comm.Barrier()
        _reset_peak()
        marks["start"] = _status_mb("VmRSS")
        return recover(*a, **k)

    driver.recover_stress = recover_marked
    if hasattr(driver, "result_files"):  # the fields in parts, written collectively
        module, name = driver.result_files, "write"
    else:  # before: the fields gathered on rank 0, written there
        module, name = driver.output, "write"
    write = getattr(module, name)

    def write_marked(*a, **k):
        written = write(*a, **k)
        marks["peak"] = _status_mb("VmHWM")
        return written

    setattr(module, name, write_marked)
    options = {"gather_fields": False} if "gather_fields" in inspect.signature(driver.run).parameters else {}
    with tempfile.TemporaryDirectory() as out:
        results = driver.run(case, output_dir=out, **options)
    if "peak" not in marks:  # a rank that did not write (before: only rank 0)
        marks["peak"] = _status_mb("VmHWM")
    rows = comm.gather((comm.rank, marks["start"], marks["peak"]))
    if comm.rank == 0:
        field_mb = results["n_nodes"] * 8 * len(results["stress_components"]) / 2**20
        print(f"# {case.name}: {results['n_nodes']} nodes on {comm.size} rank(s); one whole stress field "
              f"{field_mb:.1f} MB")
        print("rank  resident_at_start_MB  peak_in_recovery_and_output_MB  added_MB")
        for rank, start, peak in rows:
            print(f"{rank:4d}  {start:20.1f}  {peak:30.1f}  {peak - start:8.1f}")


if __name__ == "__main__":
    main()
