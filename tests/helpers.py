"""Test helpers: write case files from dicts, run the CLI under mpiexec, read results."""

import os
import subprocess
import sys
import tomllib

import h5py
import numpy as np

from rpim_par.io.case_writer import dumps, variant  # noqa: F401  (re-exported for the tests)

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CASES = os.path.join(ROOT, "cases")
MPIEXEC = os.path.join(os.path.dirname(sys.executable), "mpiexec")


def load_toml(name):
    with open(os.path.join(CASES, name), "rb") as f:
        return tomllib.load(f)


def write_case(tmp_path, data, name="case.toml"):
    path = os.path.join(tmp_path, name)
    with open(path, "w") as f:
        f.write(dumps(data))
    return path


def run_cli(case_path, nranks=1, args=(), timeout=240):
    """Run `python -m rpim_par` under mpiexec; returns CompletedProcess (text)."""
    cmd = [MPIEXEC, "-n", str(nranks), sys.executable, "-m", "rpim_par", case_path, *args]
    env = dict(os.environ, OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1")
    return subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, cwd=ROOT, env=env)


def script_rows(script, nranks, args=(), timeout=300):
    """Run the Python `script` on nranks ranks (mpiexec); the rows (lists of words)
    that it prints, one per line; a failure (exit code, stderr) fails the test."""
    proc = subprocess.run([MPIEXEC, "-n", str(nranks), sys.executable, "-c", script, *args],
                          capture_output=True, text=True, timeout=timeout, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr
    return [line.split() for line in proc.stdout.strip().splitlines()]


def cli_runs(case_path, tmp_path_factory, prefix, ranks=(1, 2), extra=()):
    """{nranks: (output dir, CompletedProcess)} of one case run through the CLI on each
    rank count (each run must succeed); extra: more command line arguments."""
    out = {}
    for n in ranks:
        d = tmp_path_factory.mktemp(f"{prefix}{n}")
        proc = run_cli(case_path, n, ["--output", str(d), *extra])
        assert proc.returncode == 0, proc.stderr
        out[n] = (d, proc)
    return out


def read_results(h5path):
    """(displacement (N, 2), attrs dict) of a result file."""
    with h5py.File(h5path, "r") as f:
        return np.array(f["fields/displacement"]), dict(f["results"].attrs)


def run_in_process(case_path, output_dir):
    """Run a case in this (single-rank) process; returns the results dict."""
    from rpim_par import driver
    from rpim_par.io.case import load_case
    from rpim_par.parallel import solver
    from rpim_par.parallel.petsc import init

    init()
    case = load_case(case_path)
    solver.configure_options(case.solver, mixed=case.formulation.solve == "mixed", dim=case.geometry.dim)
    return driver.run(case, output_dir=str(output_dir))


def refinement_study(tmp_path, base, grids, length, prefix="r"):
    """Run `base` (a case dict) on each node grid (nx, ny), background cells one per node
    spacing; returns (h, displacement errors, fitted rate) with h = length / (nx - 1)."""
    import numpy as np

    h, err = [], []
    for k, (nx, ny) in enumerate(grids):
        data = variant(base, **{"nodes.n": [nx, ny], "quadrature.cells": [nx - 1, ny - 1], "output.vtk": False})
        res = run_in_process(write_case(tmp_path, data, f"{prefix}{k}.toml"), tmp_path / f"{prefix}o{k}")
        h.append(length / (nx - 1))
        err.append(res["error_displacement"])
    rate = np.polyfit(np.log(h), np.log(err), 1)[0]
    return h, err, rate
