"""postprocess/indentation_report.py on a real (small) indentation run."""

import os
import subprocess
import sys

import pytest

from helpers import CASES, ROOT, read_results, run_cli

pytestmark = pytest.mark.mpi


def test_report_writes_pngs_and_table(tmp_path):
    proc = run_cli(f"{CASES}/indentation.toml", 2, ["--output", str(tmp_path), "--quiet"])
    assert proc.returncode == 0, proc.stderr
    csv = tmp_path / "conv.csv"
    csv.write_text("nodes,k,nu,force_N,iterations,wall_s\n693,1,0.4999,0.9747,1,1.3\n")
    out = tmp_path / "report"
    rep = subprocess.run([sys.executable, os.path.join(ROOT, "postprocess", "indentation_report.py"),
                          str(tmp_path / "indentation.h5"), "--convergence", str(csv), "--out", str(out)],
                         capture_output=True, text=True, timeout=120)
    assert rep.returncode == 0, rep.stderr
    for name in ("outline.png", "field.png", "convergence.png"):
        data = (out / name).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 10_000
    text = (out / "report.md").read_text()
    assert "| paper, measured | 2.7100 |" in text and "Sneddon" in text and "| 693 | 0.4999 |" in text
    # the force the report gives is the run's reaction (HDF5), and the ratios are right
    _, attrs = read_results(tmp_path / "indentation.h5")
    force = -float(attrs["reaction_contact"][1])
    row = next(line for line in text.splitlines() if "punch force" in line)
    assert f"| {force:.4f} |" in row, row
    assert abs(force - 0.974744) < 1e-6  # the paper's scheme, 693 nodes (test_indentation.py)
    sneddon = 2 * 5.0 * 6.96e-3 * 10.0 / (1 - 0.4999**2)
    assert f"| Sneddon, half-space, nu = 0.4999 | {sneddon:.4f} | {force / sneddon:.3f} |" in text
    assert f"| paper, measured | 2.7100 | {force / 2.71:.3f} |" in text
    assert f"needs E = {6.96 * 2.71 / force:.1f} kPa" in text  # 19.3 kPa for this linear run
