"""How often a nearest-node support has a tie at its k-th node (issue #14's design
for rank-local trees, docs/architecture.md "Next: rank-local nodes"): on the
smoothing-cell edge points of a case (one rank), the share of points whose k-th and
(k+1)-th nearest nodes are equally far (to the last bit), and the share whose
support set changes when the k-d tree is built with another leaf size (what a tree
over a rank's own nodes would also do).

    .venv/bin/python benchmarks/support_ties.py [CASE.toml ...]   (default: two shipped cases)
"""

import os
import sys

import numpy as np
from scipy.spatial import cKDTree

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)

from rpim_par.core.partition import make_partition  # noqa: E402
from rpim_par.core.smoothing import segment_points  # noqa: E402
from rpim_par.io.case import load_case  # noqa: E402
from rpim_par.problem import make_problem  # noqa: E402
from rpim_par.rank_integration import rank_integration  # noqa: E402

DEFAULT_CASES = ["cases/indentation_projected.toml", "cases/scaling/indentation_0050k.toml"]


def edge_points(case, nodes):
    """The smoothing-cell edge points of the case (one rank), (npoints, dim)."""
    tree = cKDTree(nodes)
    integration, _, _ = rank_integration(case, nodes, tree, make_partition(nodes, 1), 0, False)
    cells = integration.cells
    pts, _ = segment_points(cells, np.arange(len(cells.seg_start)), case.quadrature.edge_order)
    return pts.reshape(-1, nodes.shape[1])


def main():
    for path in sys.argv[1:] or DEFAULT_CASES:
        case = load_case(os.path.join(ROOT, path) if not os.path.isabs(path) else path)
        if case.rpim.support != "nearest" or case.quadrature.scheme != "smoothed":
            print(f"{path}: not a nearest-node support on smoothing cells; skipped")
            continue
        nodes = make_problem(case).nodes
        points = edge_points(case, nodes)
        k = case.rpim.n_support
        dist, _ = cKDTree(nodes).query(points, k=k + 1)
        tied = dist[:, k - 1] == dist[:, k]
        sets = []
        for leafsize in (16, 8):
            _, index = cKDTree(nodes, leafsize=leafsize).query(points, k=k)
            sets.append(np.sort(index, axis=1))
        changed = np.any(sets[0] != sets[1], axis=1)
        print(f"{path}: {len(nodes):,} nodes, {len(points):,} edge points, k = {k}: "
              f"tie at the k-th node {tied.mean():.1%} of points; support set changed by leaf size 8 "
              f"instead of 16 {changed.mean():.1%} ({changed.sum():,} points)")


if __name__ == "__main__":
    main()
