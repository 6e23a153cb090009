"""Shape functions + local matrices + row summation of one rank's share, in one
process: the stiffness stages whose evaluation points per second issue #13 sets a
target for (250,000 / s / rank), without PETSc, MPI or the machine's other ranks.

Rank 0's share of a partition over --ranks ranks (made as the driver makes it:
rpim_par.driver.discretisation, rpim_par.rank_integration) is integrated --repeat
times: core.assembly.stiffness_rows over the integration's chunks (made as the driver
makes them: cell_blocks=True), then the owned rows' CSR (core.rowsum.OwnedRows.
owned_csr, what the matrix is created from).
Printed: seconds of each repeat and the best, evaluation points per second, and a
checksum of the CSR (to see that two code versions give the same rows).  To compare
two checkouts, run this file from each in turn (interleaved): the machine is noisy.

    .venv/bin/python benchmarks/rank_stiffness.py cases/scaling/indentation_1000k.toml --ranks 2 --repeat 3
    .venv/bin/python benchmarks/rank_stiffness.py CASE --budget 22   (chunk budget 2^22: CHUNK_BUDGET's study)
"""

import argparse
import hashlib
import os
import sys
import time

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)


def rank_share(case_path, nranks):
    """(problem, rank 0's discretisation over its support nodes, its integration, its DOF rows)."""
    from rpim_par import driver
    from rpim_par.io.case import load_case
    from rpim_par.problem import make_problem
    from rpim_par.rank_integration import rank_integration

    case = load_case(case_path)
    problem = make_problem(case)
    disc, part = driver.discretisation(case, problem, nranks)
    owned = part.owned_nodes(0)
    integration, _, _ = rank_integration(case, problem.nodes, disc.tree, part.curve, 0, problem.vol is not None)
    disc = driver.rank_discretisation(case, disc, integration, driver.evaluated_nodes(case, problem.nodes[owned], 1),
                                      owned)
    rows = (problem.dim * part.ranges[0], problem.dim * part.ranges[1])
    return problem, disc, integration, rows


def integrate(problem, disc, integration, rows, budget=None):
    """(owned CSR, seconds {shape functions, local matrices, row summation}, evaluation
    points); budget: the chunks' (None: core.integration.CHUNK_BUDGET)."""
    from rpim_par.core import assembly

    tangent = problem.law.evaluate(np.zeros((0, problem.kin.n_strain)))[1]
    integration.prepare(disc)
    chunks = integration.chunks(disc, cell_blocks=True, budget=budget)
    owned, stats, _ = assembly.stiffness_rows(disc, chunks, tangent, rows)
    t0 = time.perf_counter()
    csr = owned.owned_csr()
    return csr, (stats["shape_functions"], stats["assembly"], time.perf_counter() - t0), stats["evaluations"]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("case")
    ap.add_argument("--ranks", type=int, default=2, help="partition size (rank 0's share is measured)")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--budget", type=int, default=None, metavar="B",
                    help="chunks of budget 2^B (default: core.integration.CHUNK_BUDGET)")
    args = ap.parse_args()
    problem, disc, integration, rows = rank_share(args.case, args.ranks)
    budget = None if args.budget is None else 1 << args.budget
    best = None
    for r in range(args.repeat):
        csr, seconds, points = integrate(problem, disc, integration, rows, budget)
        total = sum(seconds)
        best = total if best is None else min(best, total)
        print(f"repeat {r}: shape functions {seconds[0]:.2f} s, local matrices {seconds[1]:.2f} s, "
              f"row summation {seconds[2]:.2f} s, together {total:.2f} s: {points / total:,.0f} points/s", flush=True)
        digest = hashlib.sha1(csr.data.tobytes() + csr.indices.astype(np.int64).tobytes()).hexdigest()[:12]
        del csr
    print(f"{args.case}, rank 0 of {args.ranks}: {points:,} evaluation points, best {best:.2f} s, "
          f"{points / best:,.0f} evaluation points/s; rows checksum {digest}")


if __name__ == "__main__":
    main()
