"""Keep the strain operators of a nonlinear loop, or recompute them every iteration?

A Newton loop assembles the tangent and the residual at a new displacement in every
iteration; the shape functions and strain operators B do not change (total
Lagrangian: they live on the reference configuration).  This script measures, on
one rank and for a case file, side by side in one run:

  * the time to produce the chunks (support search, shape functions, B) once,
  * the time of one tangent + residual assembly from cached chunks
    (core.assembly.tangent_and_residual),
  * the same assembly recomputing the chunks (what streaming costs per iteration),
  * the memory the cached chunks hold (bytes, per node and per nonzero of K).

    .venv/bin/python benchmarks/operator_cache.py cases/cantilever_100k.toml --repeat 3

The default case is the 697-node cantilever; the answer printed is the ratio
cost(recompute) / cost(cached) and the bytes of the cache, from which the choice
in docs/architecture.md ("Nonlinear loops") is made.
"""

import argparse
import time

import numpy as np

from mpi4py import MPI  # noqa: F401  (before petsc4py, see the README)


def main():
    from rpim_par import driver
    from rpim_par.core import assembly
    from rpim_par.io.case import load_case
    from rpim_par.problem import make_problem
    from rpim_par.rank_integration import rank_integration

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("case", nargs="?", default="cases/cantilever.toml")
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    case = load_case(args.case)
    problem = make_problem(case)
    if problem.vol is not None:
        raise SystemExit("a displacement-formulation case, please (per-point tangents with the volumetric "
                         "split are not implemented)")
    disc, part = driver.discretisation(case, problem, 1)
    integration, _, n_units = rank_integration(case, problem.nodes, disc.tree, part.curve, 0, False)
    rows = (0, disc.ndof)
    u = np.random.default_rng(0).standard_normal(disc.ndof) * 1e-3

    t0 = time.perf_counter()
    cached = assembly.cache_chunks(disc, integration)
    t_produce = time.perf_counter() - t0
    nbytes = assembly.chunk_bytes(cached)

    t_cached, t_recompute = [], []
    for _ in range(args.repeat):  # interleaved, so that machine noise hits both alike
        t0 = time.perf_counter()
        owned, f, _ = assembly.tangent_and_residual(disc, cached, problem.law, u, rows)
        t_cached.append(time.perf_counter() - t0)
        nnz = owned.owned_csr().nnz
        t0 = time.perf_counter()
        integration.prepare(disc)
        assembly.tangent_and_residual(disc, list(integration.chunks(disc)), problem.law, u, rows)
        t_recompute.append(time.perf_counter() - t0)
    n = len(problem.nodes)
    print(f"case {case.name}: {n} nodes, {n_units} {integration.label}, K nonzeros {nnz}")
    print(f"produce chunks once (supports, shape functions, B): {t_produce:8.3f} s")
    print(f"tangent + residual from cached chunks (best of {args.repeat}): {min(t_cached):8.3f} s")
    print(f"tangent + residual recomputing chunks (best of {args.repeat}): {min(t_recompute):8.3f} s")
    print(f"ratio recompute / cached: {min(t_recompute) / min(t_cached):.2f}")
    print(f"cache: {nbytes / 2**20:.1f} MiB = {nbytes / n:.0f} bytes per node = "
          f"{nbytes / nnz:.1f} bytes per nonzero of K (K itself: ~12 bytes per nonzero)")


if __name__ == "__main__":
    main()
