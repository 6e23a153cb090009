"""Per-rank memory of a run far larger than this machine's (issue #14: 10^8 nodes on
1,000 ranks), from measured per-node costs, in 2D and 3D.

    .venv/bin/python postprocess/memory_estimate.py [--nodes 1e8] [--ranks 1000]

What it reads and measures:
- the distributed cost per node: (sum over ranks of the peak resident memory - the
  ranks' resident memory after the nodes stage, i.e. start-up and the nodes) / nodes, of
  the largest run in a scaling study's runs.json, on the most ranks (2D:
  postprocess/results/scaling/memory_1000k_compact_heap, 8 ranks; 3D: postprocess/results/scaling/
  solid_3d_compact_heap, 2 ranks);
- the start-up: each process's fixed memory where the study measured it
  (baseline.json, postprocess/scaling.py --baseline; then the distributed cost is the
  summed peak less the ranks' fixed parts, per node), else the resident memory after
  the nodes stage, less the nodes (numba's kernels, loaded later, then count in the
  distributed cost);
- the ghost layer: the measured support nodes beyond the owned ones (2D) or the ghost
  nodes (3D, where the study predates the support-node count) per owned node, scaled
  to the estimated share by (measured nodes per rank / estimated)^(1/dim) (a
  surface-to-volume ratio), at the bytes per support node of --metrics' holdings;
- what every rank still holds whole in the nodes stage (docs/architecture.md, "What
  each rank holds"): nothing for quadtree and octree nodes, made in parts (the
  generator's peak then counts for the rank's share, times SHARE_IMBALANCE); the
  other generators' coordinates, before it keeps its share (the partition stage
  holds no whole array: a sample sort and the ghost layer of ghost_layer.py);
- the node generator's peak per node, traced now (benchmarks/node_memory.py's
  measurement: tracemalloc around make_problem) on the largest case of each study,
  times the nodes a rank makes.
"""

import argparse
import json
import os
import sys
import tracemalloc

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)

from rpim_par.io.case import load_case  # noqa: E402
from rpim_par.problem import make_problem  # noqa: E402

STUDIES = {2: "postprocess/results/scaling/memory_1000k_compact_heap/runs.json",
           3: "postprocess/results/scaling/solid_3d_compact_heap/runs.json"}
MB = 2.0**20
# The largest share of a node generator made in parts against the mean
# (core/cell_grid.REGIONS_PER_RANK's measurement: 160,111 / 124,971 at 999,767
# quadtree nodes on 8 ranks).
SHARE_IMBALANCE = 1.28


def largest_run(path, dim):
    """The run of the most nodes (the most ranks among them: its cost per node includes
    what the parallel run holds beyond its share) in a runs.json."""
    runs = [r for r in json.load(open(os.path.join(ROOT, path))) if r.get("status", "ok") == "ok"]
    return min(runs, key=lambda r: (-r["n_nodes"], -r["n_ranks"]))


def process_baseline(runs_path):
    """Each process's fixed memory (bytes) from the baseline.json beside a runs.json, or
    None where the study did not measure it."""
    path = os.path.join(ROOT, os.path.dirname(runs_path), "baseline.json")
    if not os.path.exists(path):
        return None
    with open(path) as f:
        record = json.load(f)
    return record["baseline_mb"] * MB if record.get("status") == "ok" else None


def generator_bytes_per_node(case_file):
    """Peak traced bytes of make_problem (the node generator and the sets) per node."""
    case = load_case(os.path.join(ROOT, case_file))
    tracemalloc.start()
    problem = make_problem(case)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    return peak / len(problem.nodes)


def estimate(dim, nodes, ranks):
    """{name: bytes per rank} and the figures they come from."""
    run = largest_run(STUDIES[dim], dim)
    n, r = run["n_nodes"], run["n_ranks"]
    fixed = process_baseline(STUDIES[dim])
    if fixed is None:  # the resident memory after the nodes stage, less the nodes (numba not yet loaded)
        after_nodes = sum(run["resident_after_stage_mb"]["nodes"]) * MB
        startup = after_nodes / r - 8 * dim * n
        distributed = (sum(run["peak_rss_mb"]) * MB - after_nodes) / n
    else:  # each process's fixed part, every compiled kernel loaded (postprocess/scaling.py --baseline)
        startup = fixed
        distributed = (sum(run["peak_rss_mb"]) * MB - r * fixed) / n
    held = run["holdings"]
    owned = sum(h["owned_nodes"] for h in held)
    if all(h.get("support_nodes") is not None for h in held):
        extra = (sum(h["support_nodes"] for h in held) - owned) / owned if r > 1 else None
    else:
        extra = sum(h["ghost_nodes"] for h in held) / owned
    if extra is None:  # one rank: the 8-rank run of the same study gives the ghost layer
        many = max((x for x in json.load(open(os.path.join(ROOT, STUDIES[dim]))) if x["n_nodes"] == n),
                   key=lambda x: x["n_ranks"])
        owned_many = sum(h["owned_nodes"] for h in many["holdings"])
        extra = (sum(h["support_nodes"] for h in many["holdings"]) - owned_many) / owned_many
        per_rank_measured = n / many["n_ranks"]
    else:
        per_rank_measured = n / r
    share = nodes / ranks
    ghosts = share * extra * (per_rank_measured / share) ** (1.0 / dim)
    support_node_bytes = 8 * dim + 8 + 8 + 8  # coordinates, tree index, solver and case numbers
    generator = generator_bytes_per_node(run["case_file"])
    in_parts = load_case(os.path.join(ROOT, run["case_file"])).nodes.generator in ("quadtree", "octree")
    made = SHARE_IMBALANCE * share if in_parts else nodes  # nodes a rank generates
    whole = 0 if in_parts else 8 * dim  # the coordinates of a whole node set (no whole array after the nodes stage)
    rows = {"own share (distributed, at the peak)": distributed * share,
            "ghost layer (support nodes beyond the owned)": ghosts * support_node_bytes,
            "start-up (Python, numpy, scipy, MPI, PETSc, the compiled kernels)": startup,
            "whole node set, in the nodes stage (before each rank cuts its share)": whole * nodes,
            "node generator's peak, in the nodes stage": generator * made}
    source = (f"{run['case']} ({n:,} nodes, {r} rank(s)): {distributed / 1e3:.1f} kB per node distributed, "
              f"start-up {startup / MB:.0f} MB, ghost layer {extra:.1%} at {per_rank_measured:,.0f} nodes per rank "
              f"-> {ghosts:,.0f} nodes; generator {generator:.0f} B per node "
              f"{'of its share, made in parts' if in_parts else 'of all nodes, on every rank'}")
    return rows, source


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--nodes", type=float, default=1e8)
    parser.add_argument("--ranks", type=int, default=1000)
    args = parser.parse_args()
    for dim in (2, 3):
        rows, source = estimate(dim, args.nodes, args.ranks)
        print(f"\n{dim}D, {args.nodes:.3g} nodes on {args.ranks:,} ranks ({args.nodes / args.ranks:,.0f} per rank); "
              f"from {source}")
        print("| per rank | MB |\n| --- | ---: |")
        for name, value in rows.items():
            print(f"| {name} | {value / MB:,.0f} |")
        later = sum(v for k, v in rows.items() if not k.startswith(("whole", "node generator")))
        print(f"| after the partition stage (own + ghosts + start-up) | {later / MB:,.0f} |")


if __name__ == "__main__":
    main()
