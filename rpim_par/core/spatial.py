"""scipy's k-d tree (cKDTree) and Delaunay triangulation, without the import of the
whole of scipy.spatial.

`from scipy.spatial import cKDTree` runs scipy.spatial's package __init__, which
imports all of it: distances, rotations, Voronoi, qhull, and with them
scipy.special, scipy.linalg and scipy.constants.  Measured on this machine: 0.12-0.33
s per process on top of numpy and scipy.sparse, against 1-4 ms for the compiled
k-d tree module alone (`benchmarks/startup.py`); on 2 ranks every rank pays it
before its first node.  So the two compiled modules used here are loaded from
their files directly, under their own names (scipy.spatial._ckdtree,
scipy.spatial._qhull): a later `import scipy.spatial` finds them in sys.modules and
the classes are the very same objects.  Where a module cannot be loaded so (another
scipy layout), the public import is taken: the same classes, only slower to import.
"""

import importlib.machinery
import importlib.util
import os
import sys

import scipy


def _compiled(name, attribute):
    """scipy.spatial.<name>.<attribute>, the module loaded from its file unless it is
    already imported; scipy.spatial.<attribute> where that fails."""
    full = f"scipy.spatial.{name}"
    module = sys.modules.get(full)
    if module is None:
        module = _load_file(full, os.path.join(scipy.__path__[0], "spatial", name))
    if module is None or not hasattr(module, attribute):
        return getattr(importlib.import_module("scipy.spatial"), attribute)
    return getattr(module, attribute)


def _load_file(full, stem):
    """The extension module `full` from the file stem + an extension suffix, or None."""
    for suffix in importlib.machinery.EXTENSION_SUFFIXES:
        path = stem + suffix
        if not os.path.exists(path):
            continue
        try:
            spec = importlib.util.spec_from_file_location(full, path)
            module = importlib.util.module_from_spec(spec)
            sys.modules[full] = module
            spec.loader.exec_module(module)
            return module
        except Exception:  # noqa: BLE001  (the public import is the fallback)
            sys.modules.pop(full, None)
            return None
    return None


cKDTree = _compiled("_ckdtree", "cKDTree")


def delaunay_simplices(points):
    """The simplices (nsimplex, dim + 1) of the Delaunay triangulation of points
    (npoints, dim), by scipy's qhull (loaded on first use: ~45 ms)."""
    return _compiled("_qhull", "Delaunay")(points).simplices
