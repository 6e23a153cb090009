"""Chunk products and row summation: scipy (core.rowsum) against the compiled
kernels (core.product_kernel), side by side in one run.

The chunks are those one rank of a case integrates, made as the driver makes them
(rpim_par.driver.discretisation, rpim_par.rank_integration; the partition of
--ranks ranks, rank 0's share, in this one process).  For each implementation,
interleaved and best of --repeat:

  * products: B^T (W (x) D) B of every chunk (compressed_product);
  * row summation: OwnedRows.add of every product, then owned_csr (the CSR of the
    rank's rows, duplicates summed; the ghost rows are only set aside);

and the two CSR matrices are compared.  Printed and written to
benchmarks/results/product_kernel.csv: seconds and evaluation points per second
(the points at which shape functions were evaluated, as in the driver's
n_evaluation_points) per stage.

    .venv/bin/python benchmarks/product_kernel.py cases/scaling/indentation_0050k.toml \
        cases/scaling/indentation_0200k.toml --repeat 5
"""

import argparse
import csv
import os
import time

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
RESULTS = os.path.join(ROOT, "benchmarks", "results", "product_kernel.csv")


def rank_chunks(case_path, nranks):
    """(case, problem, disc, dof rows of rank 0, the chunks of rank 0, seconds to make them)."""
    from rpim_par import driver
    from rpim_par.core import assembly
    from rpim_par.io.case import load_case
    from rpim_par.problem import make_problem
    from rpim_par.rank_integration import rank_integration

    case = load_case(case_path)
    problem = make_problem(case)
    disc, part = driver.discretisation(case, problem, nranks)
    integration, _, _ = rank_integration(case, problem.nodes, disc.tree, part.curve, 0, problem.vol is not None)
    t0 = time.perf_counter()
    chunks = assembly.cache_chunks(disc, integration)
    seconds = time.perf_counter() - t0
    rows = (problem.dim * part.ranges[0], problem.dim * part.ranges[1])
    return case, problem, disc, rows, chunks, seconds


def products(chunks, D, ndof, workspace, product):
    """(the COO products of all chunks, seconds)."""
    t0 = time.perf_counter()
    out = [product(ch.b, ch.weights, D, ndof, workspace) for ch in chunks]
    return out, time.perf_counter() - t0


def summation(coo, rows, ndof, kernels):
    """(owned CSR, seconds) of OwnedRows.add of every product, then owned_csr."""
    from rpim_par.core.rowsum import OwnedRows

    owned = OwnedRows(rows[0], rows[1], ndof)
    owned.kernels = kernels
    t0 = time.perf_counter()
    for r, c, v in coo:
        owned.add(r, c, v)
    m = owned.owned_csr()
    return m, time.perf_counter() - t0


def measure(case_path, nranks, repeat):
    """Measure one case (see the module docstring); prints its table, returns its rows."""
    from rpim_par.core import rowsum

    case, problem, disc, rows, chunks, t_chunks = rank_chunks(case_path, nranks)
    ndof = disc.ndof
    D = problem.law.evaluate(np.zeros((0, problem.kin.n_strain)))[1]
    points = sum(ch.evaluations for ch in chunks)
    t_shape = sum(ch.seconds for ch in chunks)
    nnz_b = sum(ch.b.nnz for ch in chunks)
    workspace = np.empty(ndof + 1, dtype=np.int64)

    variants = {"scipy": (rowsum.scipy_product, False), "kernel": (rowsum.kernel_product, True)}
    products(chunks[:1], D, ndof, workspace, rowsum.kernel_product)  # load the compiled kernels
    summation(products(chunks[:1], D, ndof, workspace, rowsum.kernel_product)[0], rows, ndof, True)
    best = {(name, stage): np.inf for name in variants for stage in ("products", "row summation")}
    matrices = {}
    for _ in range(repeat):  # interleaved, so that machine noise hits both alike
        for name, (product, kernels) in variants.items():
            coo, seconds = products(chunks, D, ndof, workspace, product)
            best[name, "products"] = min(best[name, "products"], seconds)
            m, seconds = summation(coo, rows, ndof, kernels)
            best[name, "row summation"] = min(best[name, "row summation"], seconds)
            matrices[name] = m
            del coo
    a, b = matrices["scipy"], matrices["kernel"]
    same_pattern = a.nnz == b.nnz and np.array_equal(a.indptr, b.indptr) and np.array_equal(a.indices, b.indices)
    difference = abs(a - b).max() / abs(a).max()

    print(f"case {case.name}: {len(problem.nodes)} nodes, rank 0 of {nranks}: {len(chunks)} chunks, "
          f"{points} evaluation points, strain operators {nnz_b} nonzeros, owned rows {rows[1] - rows[0]}, "
          f"K rows nonzeros {a.nnz}")
    print(f"making the chunks: {t_chunks:.2f} s (shape functions {t_shape:.2f} s, {points / t_shape:,.0f} "
          f"points/s; the rest, strain operators and support search, {t_chunks - t_shape:.2f} s)")
    print(f"kernel vs scipy: same pattern {same_pattern}, max |difference| / max |K| {difference:.1e}")
    print(f"{'stage':<16}{'implementation':<16}{'seconds':>10}{'points/s':>14}{'speed-up':>10}")
    table = []
    for stage in ("products", "row summation", "both"):
        for name in variants:
            if stage == "both":
                seconds = best[name, "products"] + best[name, "row summation"]
                reference = best["scipy", "products"] + best["scipy", "row summation"]
            else:
                seconds, reference = best[name, stage], best["scipy", stage]
            table.append({"case": case.name, "ranks": nranks, "chunks": len(chunks), "points": points,
                          "stage": stage, "implementation": name, "seconds": f"{seconds:.4f}",
                          "points_per_second": f"{points / seconds:.0f}", "speedup": f"{reference / seconds:.2f}",
                          "repeat": repeat})
            print(f"{stage:<16}{name:<16}{seconds:10.3f}{points / seconds:14,.0f}{reference / seconds:10.2f}")
    return table


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("cases", nargs="*", default=["cases/scaling/indentation_0050k.toml"])
    ap.add_argument("--ranks", type=int, default=2, help="partition size (rank 0's share is measured)")
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--csv", default=RESULTS)
    args = ap.parse_args()

    table = []
    for case_path in args.cases:
        table += measure(case_path, args.ranks, args.repeat)
    os.makedirs(os.path.dirname(args.csv), exist_ok=True)
    with open(args.csv, "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(table[0]))
        writer.writeheader()
        writer.writerows(table)
    print(f"written {os.path.relpath(args.csv, ROOT)}")


if __name__ == "__main__":
    main()
