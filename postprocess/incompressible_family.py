"""Write cases/scaling_incompressible/: the scaling family of cases/scaling/ (same
nodes, supports and smoothing cells) with the real material, nu = 0.4999, and the
locking-free formulation (projected volumetric strain on cells of 2 local nodal
spacings, the mixed u-p solve; issue #12).

    .venv/bin/python postprocess/incompressible_family.py
"""

import glob
import os
import sys
import tomllib

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)
from rpim_par.io.case_writer import dumps, variant  # noqa: E402

HEADER = """# Scaling family of the real material (issue #12): {source} (see its header: the
# indentation geometry, quadtree-graded nodes, nearest 8-node supports, 1-point
# smoothing-cell edges) with nu = 0.4999 and the locking-free formulation
# (volumetric strain projected on cells of 2 local nodal spacings, as in
# cases/indentation_projected.toml; the mixed u-p solve with the default
# preconditioner of parallel/options.py).  Written by postprocess/incompressible_family.py.
"""


def main():
    out_dir = os.path.join(ROOT, "cases", "scaling_incompressible")
    os.makedirs(out_dir, exist_ok=True)
    for source in sorted(glob.glob(os.path.join(ROOT, "cases", "scaling", "indentation_*.toml"))):
        with open(source, "rb") as f:
            data = tomllib.load(f)
        name = data["name"] + "_nu4999"
        case = variant(data, **{"name": name, "material.nu": 0.4999,
                                "formulation": {"type": "projected", "refine_to": 2.0, "solve": "mixed"},
                                "solver.ksp_type": None, "solver.pc_type": None,
                                "output.directory": f"output/scaling_incompressible/{name}"})
        path = os.path.join(out_dir, name + ".toml")
        with open(path, "w") as f:
            f.write(HEADER.format(source=os.path.relpath(source, ROOT)) + dumps(case))
        print("wrote", os.path.relpath(path, ROOT))


if __name__ == "__main__":
    main()
