"""Console output of a run (rank 0): progress lines and the final summary."""

import sys
import time

_T0 = time.perf_counter()


def progress(msg):
    print(f"[{time.perf_counter() - _T0:8.2f} s] {msg}", flush=True)


def summary(results):
    lines = [f"case {results['case']}: {results['n_nodes']} nodes, {results['n_dofs']} DOFs, "
             f"{results['n_ranks']} rank(s), {results['n_quadrature_points']} "
             f"{'Gauss points' if results['integration'] == 'gauss' else 'smoothing cells'}"]
    lines.append(f"solver: {results['ksp_type']} + {results['pc_type']}, {results['iterations']} iterations, "
                 f"{results['converged_reason']}")
    lines.append("time per stage (s, max over ranks):")
    total = 0.0
    for name, t in results["timings"].items():
        lines.append(f"  {name:<20s} {t:9.3f}")
        total += t
    lines.append(f"  {'total':<20s} {total:9.3f}")
    lines.append("reaction forces (N):")
    for name, (rx, ry) in results["reactions"].items():
        lines.append(f"  {name:<20s} Rx = {rx: .6e}   Ry = {ry: .6e}")
    if "error_displacement" in results:
        lines.append(f"relative nodal error vs exact: displacement {results['error_displacement']:.3e}, "
                     f"stress {results['error_stress']:.3e}")
    for p, u in zip(results.get("probes", ()), results.get("probe_displacement", ())):
        lines.append(f"displacement at ({p[0]:g}, {p[1]:g}): ux = {u[0]: .6e}  uy = {u[1]: .6e}")
    for path in results.get("files", ()):
        lines.append(f"wrote {path}")
    print("\n".join(lines), flush=True)


def error(msg):
    print(f"error: {msg}", file=sys.stderr, flush=True)
