"""Command line: python -m rpim_par CASE.toml [--output DIR] [--quiet] [--metrics FILE] [--skip-memory-check] [PETSc options]

Exit codes (the same on every rank): 0 success, 1 internal error (a bug: traceback
shown), 2 invalid case file (or one too large for this machine's memory), 3 numerical
failure of the discretisation (e.g. a singular moment matrix), 4 linear solver
failure (not converged, or a solver type or option value PETSc refuses).
"""

import json
import os
import sys
import time

_T0 = time.perf_counter()

USAGE = """usage: python -m rpim_par CASE.toml [--output DIR] [--quiet] [--metrics FILE]
                 [--skip-memory-check] [PETSc options]
       mpiexec -n 2 python -m rpim_par CASE.toml [...]

Runs one RPIM elasticity case (see README.md for the case file format).

  CASE.toml      the case file
  --output DIR   write results to DIR instead of the case's [output] directory
  --quiet        print only errors
  --metrics FILE write the run's figures as JSON (sizes, time per stage, KSP
                 iterations, peak memory per rank, MatMult throughput, bytes
                 per solver iteration): what postprocess/scaling.py reads
  --skip-memory-check
                 run a case even if its estimated memory (core/memory.py, for
                 the default solver settings) exceeds this machine's
  -h, --help     show this help

Any other option goes to PETSc; the solver objects use the prefix 'rpim_'
(e.g. -rpim_ksp_type gmres -rpim_pc_type jacobi); unprefixed -ksp_*/-pc_*
options are applied to the solver as well, e.g. -ksp_monitor, -ksp_view,
and -log_view prints PETSc's profile by stage.

Memory: each rank hands every freed block of 1 MB or more back to the system
(core/allocator.compact_heap); RPIM_PAR_HEAP=glibc keeps glibc's own malloc
settings, and so does any MALLOC_*_ or GLIBC_TUNABLES variable of your own.

exit codes: 0 ok, 1 internal error, 2 invalid case, 3 numerical failure,
4 solver failure
"""


def _option_value(argv, i, name):
    """The value of `name` at argv[i] ('--name V' or '--name=V') and the next index."""
    a = argv[i]
    if a.startswith(name + "="):
        return a.split("=", 1)[1], i + 1
    if i + 1 >= len(argv):
        print(f"error: {name} needs a value", file=sys.stderr)
        raise SystemExit(2)
    return argv[i + 1], i + 2


def parse(argv):
    """(case_path, output_dir, quiet, metrics_file, memory_check, petsc_args) from argv,
    or raises SystemExit."""
    case = output = metrics = None
    quiet = False
    memory_check = True
    petsc = []
    i = 0
    while i < len(argv):
        a = argv[i]
        if a in ("-h", "--help"):
            print(USAGE)
            raise SystemExit(0)
        if a == "--output" or a.startswith("--output="):
            output, i = _option_value(argv, i, "--output")
            continue
        if a == "--metrics" or a.startswith("--metrics="):
            metrics, i = _option_value(argv, i, "--metrics")
            parent = os.path.dirname(os.path.abspath(metrics))
            if not os.path.isdir(parent):
                print(f"error: --metrics {metrics}: directory {parent} does not exist", file=sys.stderr)
                raise SystemExit(2)
            continue
        if a == "--quiet":
            quiet = True
        elif a == "--skip-memory-check":
            memory_check = False
        elif case is None and not a.startswith("-") and (i == 0 or a.endswith(".toml")):
            case = a
        else:
            petsc.append(a)
        i += 1
    if case is None:
        print("error: no case file given\n" + USAGE, file=sys.stderr)
        raise SystemExit(2)
    return case, output, quiet, metrics, memory_check, petsc


def write_metrics(path, results):
    """The run's figures as JSON (rank 0), written atomically."""
    from .core import allocator

    keys = ("case", "n_ranks", "n_nodes", "n_dofs", "n_quadrature_points", "n_evaluation_points",
            "nonzeros", "iterations", "converged_reason", "ksp_type", "pc_type", "rtol", "nu", "formulation", "timings",
            "peak_rss_mb", "peak_after_stage_mb", "resident_after_stage_mb", "shared_mb", "holdings", "matvec",
            "solve_model")
    out = {k: results[k] for k in keys if k in results}
    out["wall_seconds"] = time.perf_counter() - _T0
    out["heap"] = allocator.heap_setting()
    out["reactions"] = {k: [float(x) for x in v] for k, v in results["reactions"].items()}
    tmp = f"{path}.tmp{os.getpid()}"
    with open(tmp, "w") as f:
        json.dump(out, f, indent=1)
    os.replace(tmp, path)


def check_memory(case):
    """Raise CaseError when the case's estimated memory (core/memory.py) exceeds this
    machine's physical memory (the same figures on every rank: no communication)."""
    from .core import memory
    from .errors import CaseError

    estimate = memory.estimate(case)
    if estimate is None:
        return
    nodes, need = estimate
    have = memory.machine_bytes()
    if need > have:
        raise CaseError(f"{case.path}: [nodes] about {nodes:.1e} nodes need an estimated "
                        f"{need / memory.GIB:,.1f} GiB, more than this machine's {have / memory.GIB:.1f} GiB "
                        "(--skip-memory-check runs it anyway)")


def prepare(case_path, memory_check=True):
    """The validated case, its memory checked (unless not memory_check) and its [solver]
    table written to the PETSc options; collective: any failure is raised on every rank
    (comm.agree)."""
    from .io.case import load_case
    from .parallel import comm, solver

    case = failure = None
    try:
        case = load_case(case_path)
        if memory_check:
            check_memory(case)
        solver.configure_options(case.solver, mixed=case.formulation.solve == "mixed", source=case.path,
                                 dim=case.geometry.dim)
    except Exception as e:  # noqa: BLE001  (made collective just below)
        failure = e
    comm.agree(failure)
    return case


def main(argv=None):
    from .core.allocator import compact_heap

    compact_heap()  # before anything large is allocated (RPIM_PAR_HEAP=glibc: not)
    argv = sys.argv[1:] if argv is None else argv
    case_path, output, quiet, metrics_path, memory_check, petsc_args = parse(argv)

    from .errors import RpimError
    from .io import report
    from .parallel import comm
    from .parallel.petsc import init, quiet_unused_options

    init(petsc_args)
    is_root = comm.rank() == 0
    code = 1  # until proven otherwise (also for an exception that escapes)
    try:
        from . import driver

        case = prepare(case_path, memory_check)
        log = None if quiet else report.progress
        results = driver.run(case, output_dir=output, log=log, measure=metrics_path is not None, gather_fields=False)
        if is_root and not quiet:
            report.summary(results)
        if is_root and metrics_path is not None:
            write_metrics(metrics_path, results)
        code = 0
    except RpimError as e:
        if is_root:
            report.error(str(e))
        code = e.exit_code
    finally:
        if code != 0:  # the run stopped early: options nobody read are no news
            quiet_unused_options()
    return code


if __name__ == "__main__":
    sys.exit(main())
