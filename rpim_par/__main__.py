"""Command line: python -m rpim_par CASE.toml [--output DIR] [--quiet] [PETSc options]

Exit codes (the same on every rank): 0 success, 1 internal error (a bug: traceback
shown), 2 invalid case file, 3 numerical failure of the discretisation (e.g. a
singular moment matrix), 4 linear solver failure.
"""

import sys

USAGE = """usage: python -m rpim_par CASE.toml [--output DIR] [--quiet] [PETSc options]
       mpiexec -n 2 python -m rpim_par CASE.toml [...]

Runs one RPIM elasticity case (see README.md for the case file format).

  CASE.toml      the case file
  --output DIR   write results to DIR instead of the case's [output] directory
  --quiet        print only errors
  -h, --help     show this help

Any other option goes to PETSc; the solver objects use the prefix 'rpim_'
(e.g. -rpim_ksp_type gmres -rpim_pc_type jacobi); unprefixed -ksp_*/-pc_*
options are applied to the solver as well, e.g. -ksp_monitor, -ksp_view,
and -log_view prints PETSc's profile by stage.

exit codes: 0 ok, 1 internal error, 2 invalid case, 3 numerical failure,
4 solver failure
"""


def parse(argv):
    """(case_path, output_dir, quiet, petsc_args) from argv, or raises SystemExit."""
    case = output = None
    quiet = False
    petsc = []
    i = 0
    while i < len(argv):
        a = argv[i]
        if a in ("-h", "--help"):
            print(USAGE)
            raise SystemExit(0)
        if a == "--output":
            if i + 1 >= len(argv):
                print("error: --output needs a directory", file=sys.stderr)
                raise SystemExit(2)
            output = argv[i + 1]
            i += 2
            continue
        if a.startswith("--output="):
            output = a.split("=", 1)[1]
        elif a == "--quiet":
            quiet = True
        elif case is None and not a.startswith("-") and (i == 0 or a.endswith(".toml")):
            case = a
        else:
            petsc.append(a)
        i += 1
    if case is None:
        print("error: no case file given\n" + USAGE, file=sys.stderr)
        raise SystemExit(2)
    return case, output, quiet, petsc


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    case_path, output, quiet, petsc_args = parse(argv)

    from .errors import RpimError
    from .io import report
    from .parallel import comm
    from .parallel.petsc import init

    init(petsc_args)
    is_root = comm.rank() == 0
    try:
        from . import driver
        from .io.case import load_case
        from .parallel import solver

        failure = None
        try:
            case = load_case(case_path)
        except Exception as e:  # noqa: BLE001  (made collective just below)
            failure = e
        comm.agree(failure)
        solver.configure_options(case.solver, mixed=case.formulation.solve == "mixed")
        log = None if quiet else report.progress
        results = driver.run(case, output_dir=output, log=log)
        if is_root and not quiet:
            report.summary(results)
    except RpimError as e:
        if is_root:
            report.error(str(e))
        return e.exit_code
    return 0


if __name__ == "__main__":
    sys.exit(main())
