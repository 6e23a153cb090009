"""Peak memory of a case's node generation (issue #14: every rank generates all
nodes, so this peak is paid on every rank), traced by tracemalloc (numpy's arrays
included), beside the bytes of the nodes themselves.

    .venv/bin/python benchmarks/node_memory.py cases/scaling/indentation_1000k.toml

Measured 2026-12-20 on indentation_1000k (999,767 nodes, 15 MB): the quadtree
generator's peak +159 MB; +281 MB before core/nodes._distinct_corners (an array of
all 4 corners of every leaf).  2026-12-21, punch3d_1000k (361,793 nodes, 8 MB): the
octree generator's peak +99 MB (3.7 -> 0.9 s); +283 MB before
core/octree.distinct_corners (every leaf's 8 corners and np.unique over their rows).
"""

import os
import sys
import time
import tracemalloc

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from rpim_par.io.case import load_case  # noqa: E402
from rpim_par.problem import make_problem  # noqa: E402


def main():
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    case = load_case(sys.argv[1])
    tracemalloc.start()
    t0 = time.perf_counter()
    problem = make_problem(case)
    seconds = time.perf_counter() - t0
    kept, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    mb = 2.0**20
    print(f"{case.name}: {len(problem.nodes):,} nodes ({problem.nodes.nbytes / mb:.0f} MB) in {seconds:.2f} s; "
          f"node generation peak +{peak / mb:.0f} MB, kept {kept / mb:.0f} MB")


if __name__ == "__main__":
    main()
