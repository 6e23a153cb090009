"""Console output of a run (rank 0): progress lines and the final summary."""

import sys
import time

_T0 = time.perf_counter()


UNITS = {"gauss": "Gauss points", "smoothed": "smoothing cells", "consistent_gauss": "consistent Gauss points"}


def progress(msg):
    print(f"[{time.perf_counter() - _T0:8.2f} s] {msg}", flush=True)


def summary(results):
    lines = [f"case {results['case']}: {results['n_nodes']} nodes, {results['n_dofs']} DOFs, "
             f"{results['n_ranks']} rank(s), {results['n_quadrature_points']} "
             f"{UNITS.get(results['integration'], 'integration units')}"]
    lines.append(f"solver: {results['ksp_type']} + {results['pc_type']}, {results['iterations']} iterations, "
                 f"{results['converged_reason']}")
    lines.append("time per stage (s, max over ranks):")
    total = 0.0
    for name, t in results["timings"].items():
        lines.append(f"  {name:<20s} {t:9.3f}")
        total += t
    lines.append(f"  {'total':<20s} {total:9.3f}")
    lines.append("reaction forces (N):")
    for name, r in results["reactions"].items():
        lines.append(f"  {name:<20s} " + "   ".join(f"R{a} = {v: .6e}" for a, v in zip("xyz", r)))
    if "reactions_full" in results:
        lines.append(f"reaction forces of the full body ({results['symmetry_factor']:g} x the model's, N):")
        for name, r in results["reactions_full"].items():
            lines.append(f"  {name:<20s} " + "   ".join(f"R{a} = {v: .6e}" for a, v in zip("xyz", r)))
    if "error_displacement" in results:
        lines.append(f"relative nodal error vs exact: displacement {results['error_displacement']:.3e}, "
                     f"stress {results['error_stress']:.3e}")
    for p, u in zip(results.get("probes", ()), results.get("probe_displacement", ())):
        where = ", ".join(f"{c:g}" for c in p)
        lines.append(f"displacement at ({where}): " + "  ".join(f"u{a} = {v: .6e}" for a, v in zip("xyz", u)))
    if results.get("inverted_nodes"):
        lines.append(f"warning: {results['inverted_nodes']} node(s) have det F <= 0 in the deformation gradient "
                     "evaluated at the node: their stress is taken from the 4 nearest integration units' F "
                     "instead (the nodal gradient is not resolved there: refine the nodes near them)")
    for path in results.get("files", ()):
        lines.append(f"wrote {path}")
    print("\n".join(lines), flush=True)


def error(msg):
    print(f"error: {msg}", file=sys.stderr, flush=True)
