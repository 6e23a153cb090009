"""The KSP: CG + GAMG with the rigid-body near-nullspace by default.

Options come from three places, strongest first: the command line (prefixed
-rpim_ksp_type, or unprefixed -ksp_type, which is copied to the prefix), the
case file's [solver] table, then the defaults of SolverSpec.
"""

from .. import errors
from .comm import COMM
from .options import GAMG_DEFAULTS, MIXED_DEFAULTS, PREFIX
from .petsc import init

ALIASED = ("ksp_", "pc_", "mg_", "mat_")
_from_case = set()  # option names this module wrote (a later case may replace them)


def configure_options(spec, mixed=False):
    """Write the case file's solver settings into the PETSc options database,
    without overriding anything given on the command line.  For the mixed system
    (parallel/mixed.py) the fieldsplit defaults replace ksp_type and pc_type."""
    PETSc = init()
    opts = PETSc.Options()
    for name, value in opts.getAll().items():  # -ksp_monitor acts like -rpim_ksp_monitor
        if name.startswith(ALIASED) and not opts.hasName(PREFIX + name):
            opts[PREFIX + name] = value
    given = opts.getAll()
    case_opts = {
        "ksp_type": spec.ksp_type,
        "pc_type": spec.pc_type,
        "ksp_rtol": spec.rtol,
        "ksp_atol": spec.atol,
        "ksp_max_it": spec.max_it,
    }
    if mixed:
        case_opts.update(MIXED_DEFAULTS)
    elif spec.pc_type == "gamg":
        case_opts.update(GAMG_DEFAULTS)
    case_opts.update(spec.petsc_options)
    wanted = {PREFIX + name: value for name, value in case_opts.items()}
    for key in _from_case - set(wanted):
        opts.delValue(key)
        _from_case.discard(key)
    for key, value in wanted.items():
        if key in given and key not in _from_case:
            continue  # given on the command line: it wins
        opts[key] = str(value).lower() if isinstance(value, bool) else str(value)
        _from_case.add(key)


def reason_name(reason):
    """Name of a KSPConvergedReason value."""
    PETSc = init()
    for name in dir(PETSc.KSP.ConvergedReason):
        if not name.startswith("_") and getattr(PETSc.KSP.ConvergedReason, name) == reason:
            return name
    return str(reason)


def make_ksp(A, near_nullspace, splits=None, schur=None):
    """KSP on A (prefix rpim_); `splits` = [(name, IS), ...] defines fieldsplit fields and
    `schur` the matrix used to precondition their Schur complement ('user')."""
    PETSc = init()
    if near_nullspace is not None:
        A.setNearNullSpace(near_nullspace)
    ksp = PETSc.KSP().create(comm=COMM)
    ksp.setOptionsPrefix(PREFIX)
    ksp.setOperators(A)
    if splits:
        pc = ksp.getPC()
        pc.setType(PETSc.PC.Type.FIELDSPLIT)
        pc.setFieldSplitIS(*splits)
    ksp.setFromOptions()
    # after setFromOptions (which would reset it), unless the command line chose another
    if schur is not None and not PETSc.Options().hasName(PREFIX + "pc_fieldsplit_schur_precondition"):
        ksp.getPC().setFieldSplitSchurPreType(PETSc.PC.FieldSplitSchurPreType.USER, schur)
    return ksp


def solve(ksp, b, x):
    """Solve; raise SolverError (on every rank) when the KSP diverges."""
    ksp.solve(b, x)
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
        raise errors.SolverError(
            f"PETSc could not set up the solver {ksp.getType()} + {ksp.getPC().getType()} "
            f"(PETSc error code {e.ierr}); check the -rpim_ksp_*/-rpim_pc_* options"
        ) from None
