"""Iteration bounds of the mixed u-p solve (issue #12): the smallest case of the
nu = 0.4999 scaling family (cases/scaling_incompressible/), run on 2 ranks with the
default preconditioner (parallel/options.py: FGMRES, upper block-triangular Schur
factorisation, one GAMG V-cycle on the displacements, the scaled pressure mass on the
Schur complement) at several Poisson ratios.  The outer iterations must stay bounded
as nu -> 0.5 (benchmarks/mixed_preconditioners.py measures the family up to 10^6 nodes)."""

import json
import os

import pytest

from helpers import CASES, load_toml, run_cli, variant, write_case

pytestmark = pytest.mark.mpi

FAMILY = "scaling_incompressible/indentation_0012k_nu4999.toml"


def _run(tmp_path, nu):
    case = variant(load_toml(FAMILY), **{"material.nu": nu})
    path = write_case(tmp_path, case, f"nu{nu}.toml")
    metrics = tmp_path / f"nu{nu}.json"
    proc = run_cli(path, 2, ["--output", str(tmp_path / f"out{nu}"), "--quiet", "--metrics", str(metrics)])
    assert proc.returncode == 0, proc.stderr
    assert "deprecated" not in (proc.stdout + proc.stderr).lower()  # every default option by its current name
    return json.loads(metrics.read_text())


def test_outer_iterations_stay_bounded_as_nu_tends_to_one_half(tmp_path):
    assert os.path.exists(os.path.join(CASES, FAMILY))
    runs = {nu: _run(tmp_path, nu) for nu in (0.3, 0.4999, 0.49999)}
    its = {nu: m["iterations"] for nu, m in runs.items()}
    print("outer iterations by nu:", its, "forces:", {nu: -m["reactions"]["contact"][1] for nu, m in runs.items()})
    assert all(m["converged_reason"] == "CONVERGED_RTOL" and m["n_nodes"] == 12505 for m in runs.values())
    assert all(m["ksp_type"] == "fgmres" and m["pc_type"] == "fieldsplit" for m in runs.values())
    # measured 12, 38, 38 (the same with cKDTree's own ties at the 8th node; 10, 37, 37
    # with [formulation] condensed_bulk = 2; the nested
    # inner GMRES used before: 8 outer, ~50 inner each; a diagonal Schur factorisation:
    # 67; two Chebyshev sweeps per level: 47)
    assert its[0.3] <= 15
    assert its[0.4999] <= 45
    assert its[0.49999] <= its[0.4999] + 3
    # the locking-free force approaches the incompressible limit (measured 0.78363, 0.904005,
    # 0.90410 N; 0.78342, 0.903938, 0.90403 N with cKDTree's own ties, core/support.py)
    f = {nu: -m["reactions"]["contact"][1] for nu, m in runs.items()}
    assert abs(f[0.4999] - 0.904005) < 5e-6
    assert 0 < f[0.49999] - f[0.4999] < 2e-4
