"""Compiled kernels built ahead of time: core.shape_kernel's shape_kernel and
core.support_kernel's select_nearest, compiled by numba.pycc into one extension
module when the project is set up (`make setup` runs `python -m
rpim_par.core.aot_kernels`), for this machine's CPU (LLVM's target 'host', as
numba's just-in-time code).

Why: a process that takes the just-in-time kernels imports numba and starts LLVM
(measured: 0.85 s for numba's import and the first call of the cached shape kernel
in a fresh interpreter, `benchmarks/startup.py`), and keeps numba's and LLVM's
libraries and heap resident (~140 MB per process, README "Memory per rank").  The
ahead-of-time module imports in under a millisecond without numba, and runs the
machine code LLVM makes of the same source with the same options: the same results,
bit for bit, at the same speed (tests/test_aot_kernels.py).  So the shape functions
and the support selection take the compiled kernel at any problem size (the
thresholds core.shape.KERNEL_AFTER_POINTS and core.support.KERNEL_AFTER_POINTS only
weigh numba's start-up).

Which build is current: the module's name carries a hash of the kernels' sources and
of this file (`_aot_<hash>`), so an edited kernel is never served by an older build:
load() then finds no module, and the callers take the just-in-time kernels (or numpy)
as before.  The module is built for the CPU it is built on (not to be copied to
another machine).  RPIM_PAR_AOT=0 leaves it unused.
"""

import functools
import glob
import hashlib
import importlib
import numbers
import os
import re
import sys
import time
import types
import warnings

import numpy as np

AOT_VARIABLE = "RPIM_PAR_AOT"
FOLDER = os.path.dirname(os.path.abspath(__file__))
# the files whose contents the build depends on
SOURCES = ("shape_kernel.py", "shape_kernel_abi.py", "support_kernel.py", "product_kernel.py", "summation_kernel.py",
           "operator_kernel.py", "grid_kernel.py", "lazy_jit.py", "aot_kernels.py")
# (kernel module, function, return type, argument types exported): the types its
# callers pass (core.shape._with_kernel, core.support.nearest_nodes).  The compiled
# functions do not check their arguments (an array of another dtype is read as
# garbage, or crashes the process), so kernels() checks them (_checked).
ENTRIES = (
    ("shape_kernel", "shape_kernel", "void",
     "f8[:, ::1], f8[:, ::1], i8[:, ::1], i8[::1], i8[::1], f8[::1], i8, f8, f8, i8, f8, f8, f8, f8, "
     "f8[:, ::1], f8[:, :, ::1], i1[::1]"),
    ("support_kernel", "select_nearest", "Tuple((f8[:, :], i8[:, :]))", "f8[:, :], i8[:, :], u8[:], i8"),
) + tuple((module, function, None, arguments.replace("ix", ix))
          for module, function, arguments in (
    # the modules whose functions are core.lazy_jit Kernels (result types inferred by the
    # build); the types the callers pass: "ix", the index arrays' type, is built as
    # i4 (32-bit indices, what the callers pass) and, where it occurs, also as i8
    # (problems past 2^31 entries); anything else is compiled just in time
    ("product_kernel", "_local_groups", "ix[::1], i8, i8, i8[::1], i8[::1], i8[::1]"),
    ("product_kernel", "_point_sizes", "ix[::1], i8[::1], i8, i8, i8[::1], i8[::1]"),
    ("product_kernel", "_point_blocks", "f8[::1], ix[::1], ix[::1], i8[::1], i8, f8[::1], f8[:, :, ::1], i8, i8, "
                                        "i8[::1], i8[::1], i8[::1], f8[::1], i8[::1], f8[::1], f8[::1]"),
    ("product_kernel", "_cell_groups", "i8[::1], i8, i8, i8[::1], i8[::1], i8[::1]"),
    ("product_kernel", "_cell_point_sizes", "i8[::1], i8[::1], i8, i8[::1]"),
    ("product_kernel", "_cell_point_blocks", "i8[::1], i8[::1], f8[::1], i8[::1], i8, f8[::1], f8[:, :, ::1], i8, i8, "
                                             "i8[::1], f8[::1], i8[::1], f8[::1], f8[::1]"),
    ("product_kernel", "_points_of_groups", "i8[::1], i8[::1], i8[::1], i8[::1], i8[::1]"),
    ("product_kernel", "_product_rows", "i8[::1], i8[::1], f8[::1], f8[::1], i8, i8[::1], i8[::1], i8[::1], i8, i8, "
                                        "b1, i8[::1], i8[::1], f8[::1]"),
    ("product_kernel", "_transposed_blocks", "i8[::1], i8[::1], i8[::1], i8[::1], i8[::1], i8[::1]"),
    ("product_kernel", "_count_entries", "i8[::1], i8[::1], i8[::1], f8[::1], i8, i8, b1, b1, i8[::1]"),
    ("product_kernel", "_global_rows", "i8[::1], i8[::1], i8[::1], f8[::1], i8, i8, b1, b1, i8[::1], i8[::1], "
                                       "i8[::1], i8[::1], i8[::1], ix[::1], f8[::1]"),
    ("summation_kernel", "split_owned", "i8[::1], i8[::1], f8[::1], i8, i8, ix[::1], ix[::1], f8[::1], i8[::1]"),
    ("summation_kernel", "count_rows", "ix[::1], i8[::1], i8"),
    ("summation_kernel", "_scatter_rows", "ix[::1], ix[::1], f8[::1], i8, i8[::1], ix[::1], f8[::1]"),
    ("summation_kernel", "_scatter_row_blocks", "i8[::1], i8[::1], ix[::1], f8[::1], i8, i8[::1], ix[::1], f8[::1]"),
    ("summation_kernel", "_sum_rows", "i8[::1], ix[::1], f8[::1], i8[::1]"),
    ("summation_kernel", "count_outside", "ix[::1], ix[::1], i8, i8, ix[::1]"),
    ("summation_kernel", "split_at_columns", "ix[::1], ix[::1], f8[::1], i8, i8, ix[::1], ix[::1], ix[::1], f8[::1]"),
    ("operator_kernel", "smoothed_csr", "i8[::1], i8[::1], f8[:, ::1], f8[:, :, ::1], f8[:, ::1], i8[:, :, ::1], i8, "
                                        "i8[:, ::1], i8, i8, i8[:, ::1], f8[:, ::1], i8, ix[::1], ix[::1], f8[::1], "
                                        "i8[::1]"),
    ("operator_kernel", "smoothed_blocks", "i8[::1], i8[::1], f8[:, ::1], f8[:, :, ::1], f8[:, ::1], i8[:, :, ::1], "
                                           "i8, i8[:, ::1], i8, i8, i8[:, ::1], f8[:, ::1], i8, i8[::1], i8[::1], "
                                           "f8[::1], i8[::1]"),
    ("grid_kernel", "grid_nearest", "f8[:, ::1], i8[::1], f8[:, ::1], u8[::1], i8, f8[::1], f8, i8[::1], i8, f8[::1], "
                                    "f8[:, ::1], i8[:, ::1], b1[::1]"),
) for ix in (("i4", "i8") if "ix" in arguments else ("i8",)))
# the modules served by a stand-in (kernels()); the others import without numba
# (core.lazy_jit) and take their variants by variants()
STAND_INS = ("shape_kernel", "support_kernel")
_DTYPES = {"f8": np.float64, "i8": np.int64, "i4": np.int32, "i1": np.int8, "u8": np.uint64, "b1": np.bool_}
_SCALARS = {"f8": numbers.Real, "i8": numbers.Integral, "b1": (bool, np.bool_)}
# the numba-free names a kernel module's callers also use, by module
HELPERS = {"shape_kernel": "shape_kernel_abi"}


def module_name():
    """`_aot_` and 16 hex digits of the SHA-256 of SOURCES' contents."""
    digest = hashlib.sha256()
    for name in SOURCES:
        with open(os.path.join(FOLDER, name), "rb") as f:
            digest.update(f.read())
    return "_aot_" + digest.hexdigest()[:16]


@functools.cache
def load():
    """The ahead-of-time module built from the current sources, or None (not built,
    built from other sources, RPIM_PAR_AOT=0, or not importable here)."""
    if os.environ.get(AOT_VARIABLE, "").strip() == "0":
        return None
    try:
        return importlib.import_module(f"{__package__}.{module_name()}")
    except ImportError:
        return None


def _exported():
    """[(module, function, exported name, result, arguments)] of ENTRIES, the variants
    of a function numbered in order."""
    out, seen = [], {}
    for mod, fn, result, arguments in ENTRIES:
        i = seen[mod, fn] = seen.get((mod, fn), -1) + 1
        out.append((mod, fn, f"{mod}__{fn}__{i}", result, arguments))
    return out


def variants(name, function):
    """[(argument specs, compiled function)] of core.<name>.<function> in the current
    build (none without one)."""
    module = load()
    if module is None:
        return []
    return [(argument_specs(arguments), getattr(module, exported))
            for mod, fn, exported, _, arguments in _exported() if (mod, fn) == (name, function)]


def kernels(name):
    """A stand-in for the module core.<name> (STAND_INS): its exported functions from
    the ahead-of-time module with the numba-free names its callers use, or None."""
    module = load() if name in STAND_INS else None
    functions = {fn: _checked(getattr(module, exported), f"{mod}.{fn}", arguments)
                 for mod, fn, exported, _, arguments in _exported() if mod == name} if module else {}
    if not functions:
        return None
    helpers = {}
    if name in HELPERS:
        abi = importlib.import_module(f"{__package__}.{HELPERS[name]}")
        helpers = {k: v for k, v in vars(abi).items() if not k.startswith("_")}
    return types.SimpleNamespace(__name__=f"{__package__}.{name} (ahead of time)", **helpers, **functions)


def argument_specs(arguments):
    """[(type code, ndim, C-contiguous)] of an argument list such as "f8[:, ::1], i8"
    (ndim 0: a scalar)."""
    specs = []
    for code, dims in re.findall(r"(\w\w)(\[[^\]]*\])?", arguments):
        axes = dims[1:-1].split(",") if dims else []
        specs.append((code, len(axes), bool(axes) and axes[-1].strip() == "::1"))
    return specs


def matches(value, spec):
    """Whether value is of the type (argument_specs) `spec`."""
    code, ndim, contiguous = spec
    if ndim == 0:
        return isinstance(value, _SCALARS[code])
    return (isinstance(value, np.ndarray) and value.dtype == _DTYPES[code] and value.ndim == ndim
            and (value.flags.c_contiguous or not contiguous))


def _checked(function, name, arguments):
    """function(*args) after checking args against the exported argument types: a
    TypeError instead of a wrong read."""
    specs = argument_specs(arguments)

    def call(*args):
        if len(args) != len(specs) or not all(map(matches, args, specs)):
            got = ", ".join(f"{a.dtype}[{a.ndim}d]" if isinstance(a, np.ndarray) else type(a).__name__ for a in args)
            raise TypeError(f"{name} (built ahead of time) takes ({arguments}), got ({got})")
        return function(*args)

    call.__name__ = name
    return call


def _entry_points():
    """{exported name: (python function, signature)}: each a plain function calling the
    just-in-time dispatcher, so that the kernel compiles with its own options
    (error_model, fastmath) inside the module."""
    from . import shape_kernel, support_kernel

    shape = shape_kernel.shape_kernel
    select = support_kernel.select_nearest

    def shape_entry(points, nodes, index, count, order, dc, code, p1, p2, degree, residual_tolerance,
                    unity_tolerance, coincident_tolerance, phi_limit, phi, grad, status):
        shape(points, nodes, index, count, order, dc, code, p1, p2, degree, residual_tolerance, unity_tolerance,
              coincident_tolerance, phi_limit, phi, grad, status)

    def select_entry(dist, index, keys, k):
        return select(dist, index, keys, k)

    from numba.core import sigutils

    from . import lazy_jit

    python = {("shape_kernel", "shape_kernel"): shape_entry, ("support_kernel", "select_nearest"): select_entry}
    entries = {}
    for mod, fn, exported, result, arguments in _exported():
        if mod in STAND_INS:
            entries[exported] = (python[mod, fn], f"{result}({arguments})")
            continue
        module = importlib.import_module(f"{__package__}.{mod}")
        lazy_jit.jit_module(module)
        dispatcher = getattr(module, fn)
        types_, _ = sigutils.normalize_signature(f"({arguments},)")
        dispatcher.compile(types_)  # the result type, as numba infers it
        entries[exported] = (dispatcher.py_func, dispatcher.overloads[types_].signature)
    return entries


def build():
    """Compile ENTRIES into FOLDER/<module_name()><extension suffix>, removing older
    builds; returns the path."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # numba.pycc's pending-deprecation notice
        from numba.pycc import CC

        cc = CC(module_name())
        cc.output_dir = FOLDER
        cc.target_cpu = "host"
        cc.verbose = False
        for exported, (function, signature) in _entry_points().items():
            cc.export(exported, signature)(function)
        for old in glob.glob(os.path.join(FOLDER, "_aot_*")):
            os.remove(old)
        cc.compile()
    built = glob.glob(os.path.join(FOLDER, module_name() + ".*"))
    if not built:
        raise RuntimeError(f"numba.pycc wrote no module {module_name()} into {FOLDER}")
    return built[0]


def main():
    os.environ[AOT_VARIABLE] = "0"  # the kernels compile from numba's dispatchers
    load.cache_clear()
    t0 = time.perf_counter()
    try:
        path = build()
    except Exception as exc:  # noqa: BLE001  (set-up goes on: the just-in-time kernels remain)
        print(f"[setup] the kernels were not built ahead of time ({type(exc).__name__}: {exc}); "
              "the just-in-time (numba) kernels will be used", file=sys.stderr)
        return 1
    print(f"[setup] kernels built ahead of time in {time.perf_counter() - t0:.0f} s: "
          f"{os.path.relpath(path, os.path.dirname(os.path.dirname(FOLDER)))}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
