"""Test helpers: write case files from dicts, run the CLI under mpiexec, read results."""

import copy
import os
import subprocess
import sys
import tomllib

import h5py
import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CASES = os.path.join(ROOT, "cases")
MPIEXEC = os.path.join(os.path.dirname(sys.executable), "mpiexec")


def load_toml(name):
    with open(os.path.join(CASES, name), "rb") as f:
        return tomllib.load(f)


def _value(v):
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return repr(v)
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{_key(k)} = {_value(x)}" for k, x in v.items()) + "}"
    raise TypeError(v)


def _key(k):
    return k if k.replace("_", "").isalnum() else _value(k)


def dumps(data, prefix=""):
    """A minimal TOML writer for case dicts (tables, arrays of tables, scalars, lists)."""
    lines, tables, arrays = [], [], []
    for k, v in data.items():
        if isinstance(v, dict) and prefix + k not in ("solver.petsc_options",):
            tables.append((k, v))
        elif isinstance(v, list) and v and all(isinstance(x, dict) for x in v):
            arrays.append((k, v))
        else:
            lines.append(f"{_key(k)} = {_value(v)}")
    out = "\n".join(lines) + ("\n" if lines else "")
    for k, v in tables:
        name = prefix + _key(k)
        out += f"\n[{name}]\n" + dumps(v, name + ".")
    for k, v in arrays:
        for item in v:
            out += f"\n[[{prefix + _key(k)}]]\n" + dumps(item, prefix + k + ".")
    return out


def write_case(tmp_path, data, name="case.toml"):
    path = os.path.join(tmp_path, name)
    with open(path, "w") as f:
        f.write(dumps(data))
    return path


def variant(data, **changes):
    """Deep copy of a case dict with dotted-key changes, e.g. variant(d, **{"nodes.n": [5, 5]});
    a value of None deletes the key."""
    d = copy.deepcopy(data)
    for dotted, value in changes.items():
        keys = dotted.split(".")
        t = d
        for k in keys[:-1]:
            t = t.setdefault(k, {})
        if value is None:
            t.pop(keys[-1], None)
        else:
            t[keys[-1]] = value
    return d


def run_cli(case_path, nranks=1, args=(), timeout=240):
    """Run `python -m rpim_par` under mpiexec; returns CompletedProcess (text)."""
    cmd = [MPIEXEC, "-n", str(nranks), sys.executable, "-m", "rpim_par", case_path, *args]
    env = dict(os.environ, OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1")
    return subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, cwd=ROOT, env=env)


def cli_runs(case_path, tmp_path_factory, prefix, ranks=(1, 2)):
    """{nranks: (output dir, CompletedProcess)} of one case run through the CLI on each
    rank count (each run must succeed)."""
    out = {}
    for n in ranks:
        d = tmp_path_factory.mktemp(f"{prefix}{n}")
        proc = run_cli(case_path, n, ["--output", str(d)])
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
    solver.configure_options(case.solver, mixed=case.formulation.solve == "mixed")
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
