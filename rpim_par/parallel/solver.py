"""The KSP: CG + GAMG with the rigid-body near-nullspace by default.

Options come from three places, strongest first: the command line (prefixed
-rpim_ksp_type, or unprefixed -ksp_type, which is copied to the prefix), the
case file's [solver] table, then the defaults of SolverSpec.  A type or option value
PETSc refuses is a SolverError naming the option (its case file key, or the command
line option) and PETSc's own one-line reason.
"""

import re

from .. import errors
from .comm import COMM
from .options import MIXED_DEFAULTS, PREFIX, UNPREFIXED_DEFAULTS, gamg_defaults
from .petsc import init

ALIASED = ("ksp_", "pc_", "mg_", "mat_")
SPEC_OPTIONS = {"ksp_type": "ksp_type", "pc_type": "pc_type", "ksp_rtol": "rtol", "ksp_atol": "atol",
                "ksp_max_it": "max_it"}  # PETSc option -> SolverSpec field
_from_case = {}  # option names this module wrote (a later case may replace them) -> where from


def configure_options(spec, mixed=False, source="the case file", dim=2):
    """Write the case file's solver settings into the PETSc options database,
    without overriding anything given on the command line.  For the mixed system
    (parallel/mixed.py) the fieldsplit defaults replace ksp_type and pc_type; the
    GAMG defaults depend on the dimension `dim` (parallel/options.py).
    `source` (the case file's name) is quoted when PETSc refuses one of them; a
    KSP or PC type PETSc does not have is refused here already (check_types)."""
    PETSc = init()
    opts = PETSc.Options()
    for name, value in opts.getAll().items():  # -ksp_monitor acts like -rpim_ksp_monitor
        if name.startswith(ALIASED) and not opts.hasName(PREFIX + name) and name not in _from_case:  # not ours
            opts[PREFIX + name] = value
    given = opts.getAll()
    case_opts = {name: (getattr(spec, field), f"[solver] {field}") for name, field in SPEC_OPTIONS.items()}
    on_command_line = {k: v for k, v in given.items() if k not in _from_case}
    pc_type = on_command_line.get(PREFIX + "pc_type", spec.pc_type)  # the command line wins
    defaults = MIXED_DEFAULTS if mixed else gamg_defaults(dim) if pc_type == "gamg" else {}
    case_opts.update({k: (v, f"the default {k} (parallel/options.py)") for k, v in defaults.items()})
    case_opts.update({k: (v, f"[solver] petsc_options {k}") for k, v in spec.petsc_options.items()})
    wanted = {PREFIX + name: value for name, value in case_opts.items()}
    effective = {**{k: str(v[0]) for k, v in wanted.items()}, **on_command_line}
    if effective.get(PREFIX + "ksp_type") == "preonly":  # a direct solve: PETSc reads no tolerances
        for name in ("ksp_rtol", "ksp_atol", "ksp_max_it"):
            wanted.pop(PREFIX + name, None)
    if any(k.endswith("pc_type") and v == "gamg" for k, v in effective.items()):  # else they go unused
        wanted.update({name: (value, f"the default {name} (parallel/options.py)")
                       for name, value in UNPREFIXED_DEFAULTS.items()})
    for key in set(_from_case) - set(wanted):
        opts.delValue(key)
        del _from_case[key]
    for key, (value, label) in wanted.items():
        if key in given and key not in _from_case:
            continue  # given on the command line: it wins
        opts[key] = str(value).lower() if isinstance(value, bool) else str(value)
        _from_case[key] = f"{source}: {label}"
    check_types()


def check_types():
    """Raise SolverError if an option -rpim_...ksp_type or -rpim_...pc_type names a type
    PETSc does not have (tried on a throwaway object, before anything is assembled)."""
    PETSc = init()
    for key, value in PETSc.Options().getAll().items():
        if key.startswith(PREFIX) and key.endswith(("ksp_type", "pc_type")):
            obj = (PETSc.KSP if key.endswith("ksp_type") else PETSc.PC)().create(comm=PETSc.COMM_SELF)
            try:
                obj.setType(value)
            except PETSc.Error as e:
                raise _refused(e, "create the solver", (key, value)) from None
            finally:
                obj.destroy()


def _petsc_line(e):
    """PETSc's own message of the PETSc.Error e in one line (the last of its traceback,
    e.g. 'Unable to find requested KSP type cgg')."""
    lines = str(e).strip().splitlines()
    line = re.sub(r"^\[\d+\]\s*", "", lines[-1]).strip() if lines else ""
    return line or f"error code {e.ierr}"


def _quoted_option(message):
    """(name, value) of the -rpim_ option whose value `message` quotes as a word (the
    longest such value), or None."""
    words = set(re.split(r"[\s,;:'\"()]+", message))
    hits = [(k, v) for k, v in init().Options().getAll().items() if k.startswith(PREFIX) and v and v in words]
    return max(hits, key=lambda kv: len(kv[1]), default=None)


def _refused(e, what, option=None):
    """SolverError for the PETSc.Error e raised while trying to `what`: names the option
    (name, value) PETSc refused, by its case file key or as a command line option; if not
    given, the option whose value PETSc's message quotes, when there is one."""
    line = _petsc_line(e)
    hit = option or _quoted_option(line)
    if hit is None:
        return errors.SolverError(f"PETSc could not {what} ({line}); check the case's [solver] table "
                                  "and the -rpim_ksp_*/-rpim_pc_* options")
    key, value = hit
    label = _from_case.get(key)
    subject = f'{label} = "{value}"' if label else f"the command line option -{key} {value}"
    return errors.SolverError(f"{subject} is not accepted by PETSc ({line})")


def reason_name(reason, reasons=None):
    """Name of a converged-reason value of `reasons` (default PETSc.KSP.ConvergedReason;
    e.g. PETSc.SNES.ConvergedReason)."""
    reasons = reasons or init().KSP.ConvergedReason
    for name in dir(reasons):
        if not name.startswith("_") and getattr(reasons, name) == reason:
            return name
    return str(reason)


def from_command_line(key):
    """Whether the option `key` (with the prefix) was given on the command line (not
    written from the case file by configure_options)."""
    return init().Options().hasName(key) and key not in _from_case


def make_ksp(A, near_nullspace, splits=None, schur=None, ksp=None):
    """KSP on A (prefix rpim_); `splits` = [(name, IS), ...] defines fieldsplit fields and
    `schur` the matrix used to precondition their Schur complement ('user').  ksp: an
    existing KSP to configure (e.g. the one inside a SNES), else a new one."""
    PETSc = init()
    if near_nullspace is not None:
        A.setNearNullSpace(near_nullspace)
    if ksp is None:
        ksp = PETSc.KSP().create(comm=COMM)
        ksp.setOptionsPrefix(PREFIX)
        ksp.setOperators(A)
    if splits:
        pc = ksp.getPC()
        pc.setType(PETSc.PC.Type.FIELDSPLIT)
        pc.setFieldSplitIS(*splits)
    try:
        ksp.setFromOptions()
    except PETSc.Error as e:
        raise _refused(e, "read the solver options") from None
    # after setFromOptions (which would reset it), unless the command line chose another
    if schur is not None and not PETSc.Options().hasName(PREFIX + "pc_fieldsplit_schur_precondition"):
        ksp.getPC().setFieldSplitSchurPreType(PETSc.PC.FieldSplitSchurPreType.USER, schur)
    return ksp


def solve(ksp, b, x):
    """Solve; raise SolverError (on every rank) when the KSP diverges."""
    PETSc = init()
    try:
        ksp.solve(b, x)
    except PETSc.Error as e:
        raise _refused(e, "solve") from None
    reason = ksp.getConvergedReason()
    info = {
        "iterations": ksp.getIterationNumber(),
        "residual_norm": ksp.getResidualNorm(),
        "converged_reason": reason_name(reason),
        "ksp_type": ksp.getType(),
        "pc_type": ksp.getPC().getType(),
    }
    if reason < 0:
        raise errors.SolverError(
            f"the linear solver ({info['ksp_type']} + {info['pc_type']}) did not converge: "
            f"{info['converged_reason']} after {info['iterations']} iterations "
            f"(residual norm {info['residual_norm']:.3e}); try other -rpim_ksp_type/-rpim_pc_type options"
        )
    return info


def setup(ksp):
    """KSPSetUp, turning a PETSc error (e.g. an unavailable solver package) into a SolverError."""
    PETSc = init()
    try:
        ksp.setUp()
    except PETSc.Error as e:
        raise _refused(e, f"set up the solver {ksp.getType()} + {ksp.getPC().getType()}") from None
