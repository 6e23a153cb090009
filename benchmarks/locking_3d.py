"""The README's 3D locking sweep (section "3D solids"): the bent bar of tests/test_solid.py
with 25 x 7 x 7 jittered nodes, nearest 20, projected + mixed, nu = 0.3 / 0.4999 /
0.49999; prints the displacement error and the FGMRES iterations.  Run by hand:

    .venv/bin/python benchmarks/locking_3d.py
"""

import pathlib
import sys
import tempfile

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1] / "tests"))

from helpers import run_in_process, write_case  # noqa: E402
from test_solid import BAR  # noqa: E402

from rpim_par.io.case_writer import variant  # noqa: E402


def main():
    tmp = pathlib.Path(tempfile.mkdtemp())
    for nu in (0.3, 0.4999, 0.49999):
        data = variant(BAR, **{"material.nu": nu, "nodes.n": [25, 7, 7], "quadrature.cells": [24, 6, 6],
                               "rpim": {"support": "nearest", "n_support": 20},
                               "formulation": {"type": "projected", "solve": "mixed"}})
        res = run_in_process(write_case(tmp, data, f"bar_{nu}.toml"), tmp / "out")
        print(f"nu = {nu}: displacement error {res['error_displacement']:.2e}, "
              f"{res['iterations']} FGMRES iterations", flush=True)


if __name__ == "__main__":
    main()
