"""core.spatial: scipy's cKDTree and Delaunay without scipy.spatial's package import
(0.12-0.33 s of every process's start-up, benchmarks/startup.py)."""

import json
import os
import subprocess
import sys

import numpy as np
import scipy.spatial

from rpim_par.core import spatial

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def test_a_run_imports_no_more_of_scipy_spatial_than_the_k_d_tree():
    probe = ("import json, sys; import rpim_par.driver, rpim_par.__main__; "
             "print(json.dumps(sorted(m for m in sys.modules if m.startswith('scipy.spatial'))))")
    out = subprocess.run([sys.executable, "-c", probe], cwd=ROOT, capture_output=True, text=True, check=True)
    assert json.loads(out.stdout.strip().splitlines()[-1]) == ["scipy.spatial._ckdtree"]


def test_the_classes_are_scipy_spatials_own():
    assert spatial.cKDTree is scipy.spatial.cKDTree
    points = np.random.default_rng(3).random((60, 2))
    assert np.array_equal(spatial.delaunay_simplices(points), scipy.spatial.Delaunay(points).simplices)


def test_a_module_that_cannot_be_loaded_from_its_file_falls_back_to_the_public_import():
    assert spatial._compiled("_no_such_module", "cKDTree") is scipy.spatial.cKDTree
