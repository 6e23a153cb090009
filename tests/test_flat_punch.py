"""Rigid frictionless flat punch on a large block at nu = 0.3 against Sneddon's
half-space solution F = 2 a E delta / (1 - nu^2) = 0.7648 N (a = 5, delta = 10).

Finite-size allowance, measured: with the near-punch nodes unchanged (quadtree
nodes around the punch edge), the force of an L x L block (r and z) falls like 1/L:
L = 50, 100, 200, 400 mm give 0.8168, 0.7846, 0.7692, 0.7618 N (differences halve
with each doubling), so F(infinite block) = 2 F(400) - F(200) = 0.754 N, 1.4% below
Sneddon at this resolution (h = 0.25 mm at the edge; halving it raises F(100) by
1.5%: the edge singularity is resolved from below)."""

import numpy as np

from helpers import load_toml, read_results, run_cli, variant, write_case

SNEDDON = 2 * 5.0 * 6.96e-3 * 10.0 / (1 - 0.3**2)


def _force(tmp_path, L):
    data = variant(load_toml("flat_punch.toml"), **{
        "geometry.x": [0.0, L], "geometry.y": [0.0, L], "sets.contact.y": L,
        "nodes.focus": [[5.0, L]], "output.vtk": False, "output.directory": str(tmp_path / f"L{L:g}"),
    })
    proc = run_cli(write_case(tmp_path, data, f"L{L:g}.toml"), 2, ["--quiet"])
    assert proc.returncode == 0, proc.stderr
    _, attrs = read_results(tmp_path / f"L{L:g}" / "flat_punch.h5")
    return -attrs["reaction_contact"][1]


def test_flat_punch_matches_sneddon_after_the_finite_size_allowance(tmp_path):
    f = np.array([_force(tmp_path, L) for L in (100.0, 200.0, 400.0)])
    print("flat punch forces", f, "Sneddon", SNEDDON)
    d = -np.diff(f)
    assert np.all(d > 0)  # a larger block is softer...
    assert 1.7 < d[0] / d[1] < 2.3  # ...like 1/L (measured ratio 2.08)
    extrapolated = 2 * f[2] - f[1]
    assert abs(extrapolated - SNEDDON) / SNEDDON < 0.03  # measured 1.4% (0.754 N)
