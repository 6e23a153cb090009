"""njit for the kernel modules that run without numba where they are built ahead of
time (core.product_kernel, core.summation_kernel, core.operator_kernel).

A function decorated here is a Kernel: called from Python, it runs the variant of the
ahead-of-time build (core.aot_kernels) whose argument types match, and otherwise its
numba just-in-time dispatcher, which is made (numba imported) on first need, for every
Kernel of its module at once: in compiled code they call one another, so the
module's names must then be numba's dispatchers.  The options are numba.njit's."""

import sys

from . import aot_kernels


def njit(*args, **options):
    """@njit or @njit(**options), as numba's."""
    if args and callable(args[0]) and not options:
        return Kernel(args[0], {})
    return lambda py_func: Kernel(py_func, options)


class Kernel:
    """A compiled function of a kernel module; py_func is its Python source."""

    def __init__(self, py_func, options):
        self.py_func, self.options = py_func, options
        self.__name__, self.__doc__, self.__wrapped__ = py_func.__name__, py_func.__doc__, py_func
        self._defaults = py_func.__defaults__ or ()
        self._nargs = py_func.__code__.co_argcount
        self._variants = None  # [(argument specs, compiled function)] of the ahead-of-time build
        self.jit = None  # numba's dispatcher, once made (jit_module)

    def __call__(self, *args):
        if self.jit is None:
            if self._variants is None:
                self._variants = aot_kernels.variants(self.py_func.__module__.rsplit(".", 1)[1], self.__name__)
            if len(args) < self._nargs:  # the compiled variants take every argument
                args += self._defaults[len(args) - self._nargs:]
            for specs, function in self._variants:
                if len(args) == len(specs) and all(map(aot_kernels.matches, args, specs)):
                    return function(*args)
            jit_module(sys.modules[self.py_func.__module__])
        return self.jit(*args)


def jit_module(module):
    """Make numba's dispatcher of every Kernel of `module` and put it in the module's
    namespace in the Kernel's place (the Kernels stay callable: they call it)."""
    from numba import njit as numba_njit

    for name, value in list(vars(module).items()):
        if isinstance(value, Kernel):
            if value.jit is None:
                value.jit = numba_njit(**value.options)(value.py_func)
            setattr(module, name, value.jit)
