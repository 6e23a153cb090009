"""postprocess/indentation_report.py on a real (small) indentation run."""

import os
import subprocess
import sys

import pytest

from helpers import CASES, ROOT, run_cli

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
