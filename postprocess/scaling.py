"""Scaling study of rpim_par: stage times, strong and weak scaling, matvec bandwidth, targets.

    .venv/bin/python postprocess/scaling.py                     # cases/scaling/*.toml, 1 and 2 ranks
    .venv/bin/python postprocess/scaling.py --cases cases/cantilever.toml --ranks 1 2 --repeat 3
    .venv/bin/python postprocess/scaling.py --plot-only         # redraw from DIR/runs.json

postprocess/stream.py first measures the memory bandwidth of R concurrent ranks (numpy copy
and triad on 256 MiB arrays, best of 10; the triad is "the measured bandwidth"). Every case
then runs on every rank count, `mpiexec -n R python -m rpim_par CASE --quiet --metrics FILE`,
keeping the fastest of --repeat K; a failed run is kept with its exit code and stderr tail
and left out of plots and targets. DIR (--out, default postprocess/results/scaling) gets
runs.json (the metrics of every run), runs.csv, bandwidth.json, five plots and targets.md
(each target: measured value, pass/fail, the run it came from; a family of 3D cases gets
the 3D targets of issue #10; a case run on 1 and on more ranks also issue #14's memory
targets, and the total once more with the pages the processes share (libraries, MPI's
shared memory: --metrics' shared_mb) counted once, not once per rank, and once more with
each process's fixed memory taken out of its peak: --baseline, a small case run on 1 and on
the most ranks with every compiled kernel loaded, into baseline.json). Every number is measured:
run the study on an otherwise idle machine, and one solver run at a time (as it does).

  stage_times.png       time of each stage (max over ranks) against the DOFs, log-log, at the
                        largest rank count; a stage steeper than the dotted O(N) line will
                        dominate at larger sizes.
  strong_scaling.png    one case on 1 and on R ranks: speed-up T1/TR (dotted: ideal) and
                        efficiency T1/(R TR) of "shape functions + assembly" (shape_functions +
                        local_matrices + assembly), "solver" (solver_setup + solve) and "end to
                        end" (wall), against the DOFs; dashed: the 85% and 70% targets.
  weak_scaling.png      case A on 1 rank (filled) beside case B with ~R times the nodes on R
                        ranks (open), nodes per rank within 25%; labels: T1(A)/TR(B), 100% =
                        ideal. The solver's loss includes the growth of the CG iterations.
  (--formulation projected: the plots of the locking-free runs only, and targets.md holds the
  targets of issue #12, the cost against the displacement-only runs of the same nodes in runs.json)
  matvec_bandwidth.png  GB/s of one stiffness MatMult against the DOFs per rank count; dashed:
                        the triad bandwidth of as many ranks. Near its line, the matvec runs at
                        the memory bandwidth, the bound of sparse matrix-vector products.
  memory.png            each case's peak resident memory per rank (largest and smallest rank)
                        against the ranks, dotted: the ideal (1-rank peak) / R, dash-dotted: the
                        same with each process's fixed part b (baseline.json); and the total
                        over the ranks relative to the 1-rank peak, dashed: issue #14's 1.25x;
                        dash-dotted: the same less the per-process baseline (baseline.json).
                        More ranks than cores (oversubscribed) measure memory, not time.
"""

import argparse
import csv
import glob
import json
import math
import os
import signal
import subprocess
import sys
import tempfile
import time

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import matplotlib.ticker  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
STAGES = ["nodes", "partition", "support_search", "shape_functions", "local_matrices", "assembly",
          "boundary_conditions", "solver_setup", "solve", "stress_recovery", "output"]
GROUPS = {"shape functions + assembly": ["shape_functions", "local_matrices", "assembly"],
          "solver": ["solver_setup", "solve"], "end to end": None}  # None: wall_seconds
COLORS = {"shape functions + assembly": "C0", "solver": "C1", "end to end": "k"}


def tail(text, lines=15):
    return "\n".join((text or "").strip().splitlines()[-lines:])


def run_command(cmd, timeout, env=None):
    """(exit code, stdout, stderr, seconds) of cmd run in ROOT (env: variables added to
    this process's); on timeout its process group is killed."""
    t0 = time.perf_counter()
    proc = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True, env=None if env is None else {**os.environ, **env})
    try:
        out, err = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        out, err = proc.communicate()
        err += f"\ntimed out after {timeout} s, killed"
    return proc.returncode, out, err, time.perf_counter() - t0


def measure_bandwidth(args):
    """postprocess/stream.py under mpiexec -n R for each R: {"ranks": {"R": result}}."""
    result = {"measured": "triad", "ranks": {}}
    for r in args.ranks:
        cmd = [args.mpiexec, "-n", str(r), args.python, os.path.join(ROOT, "postprocess", "stream.py"),
               "--doubles", str(args.stream_doubles)]
        code, out, err, _ = run_command(cmd, 600)
        if code == 0:
            d = result["ranks"][str(r)] = json.loads(out.strip().splitlines()[-1])
            small = d["arrays_at_least_4x_cache"] is False
            note = f"; arrays < 4x the {d['last_level_cache_bytes'] / 2**20:.0f} MiB cache" if small else ""
            print(f"bandwidth {r} rank(s): copy {d['copy_gbps']:.1f} GB/s, triad {d['triad_gbps']:.1f} GB/s"
                  f" (triad = the measured bandwidth{note})", flush=True)
        else:
            result["ranks"][str(r)] = {"error": tail(err)}
            print(f"bandwidth {r} rank(s): FAILED (exit {code})\n{tail(err, 5)}", flush=True)
    return result


def run_case(args, case, ranks, env=None):
    """One solver run: its metrics dict plus ranks, case_file, status (ok or failed);
    env: environment variables for it."""
    rel = os.path.relpath(case, ROOT)
    record = {"case_file": case if rel.startswith("..") else rel, "ranks": ranks}
    with tempfile.TemporaryDirectory() as tmp:
        metrics = os.path.join(tmp, "metrics.json")
        cmd = [args.mpiexec, "-n", str(ranks), args.python, "-m", "rpim_par", case,
               "--output", os.path.join(tmp, "output"), "--quiet", "--metrics", metrics]
        code, out, err, seconds = run_command(cmd, args.timeout, env)
        record["launch_seconds"] = seconds  # mpiexec start to exit, for the record only
        if code == 0 and os.path.exists(metrics):
            with open(metrics) as f:
                return {**json.load(f), **record, "status": "ok"}
    why = tail(err or out) if code else "exit code 0 but no metrics file (does the CLI take --metrics?)"
    return {**record, "status": "failed", "returncode": code, "stderr_tail": why}


def sort_runs(runs):
    return sorted(runs, key=lambda r: (r["status"] != "ok", r.get("n_nodes", 0), r["case_file"], r["ranks"]))


def ok(runs, ranks=None):
    return [r for r in runs if r["status"] == "ok" and (ranks is None or r["ranks"] == ranks)]


def group_time(run, group):
    """Seconds of a stage group (sum of its stages present), wall for "end to end"."""
    if GROUPS[group] is None:
        return run.get("wall_seconds")
    times = [run["timings"][k] for k in GROUPS[group] if k in run.get("timings", {})]
    return sum(times) if times else None


def triad(bandwidth, ranks):
    return bandwidth.get("ranks", {}).get(str(ranks), {}).get("triad_gbps")


def solve_bound_ratio(run, bandwidth):
    """Solve time over its bandwidth bound, iterations * bytes_per_iteration / triad bandwidth."""
    gbps, solve = triad(bandwidth, run["ranks"]), run.get("timings", {}).get("solve")
    per_it = run.get("solve_model", {}).get("bytes_per_iteration")
    if not gbps or solve is None or not per_it or not run.get("iterations"):
        return None
    return solve / (run["iterations"] * per_it / (gbps * 1e9))


def write_csv(path, runs, bandwidth):
    head = ["case", "case_file", "ranks", "status", "nu", "formulation", "nodes", "dofs", "quadrature_points", "evaluation_points",
            "nonzeros", "iterations"] + [f"{s}_s" for s in STAGES] + [
            "wall_s", "peak_rss_max_mb", "peak_rss_total_mb", "matvec_gbps", "solve_bound_ratio"]
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(head)
        for r in runs:
            rss, t = r.get("peak_rss_mb") or [], r.get("timings", {})
            w.writerow([r.get("case", ""), r["case_file"], r["ranks"], r["status"], r.get("nu", ""),
                        formulation(r), r.get("n_nodes", ""),
                        r.get("n_dofs", ""), r.get("n_quadrature_points", ""), r.get("n_evaluation_points", ""),
                        r.get("nonzeros", ""), r.get("iterations", "")] + [t.get(s, "") for s in STAGES] + [
                        r.get("wall_seconds", ""), max(rss) if rss else "", sum(rss) if rss else "",
                        r.get("matvec", {}).get("gbytes_per_second", ""),
                        "" if r["status"] != "ok" else (solve_bound_ratio(r, bandwidth) or "")])


def no_data(ax, text):
    ax.text(0.5, 0.5, text, ha="center", va="center", transform=ax.transAxes)


def finish(fig, axes, path, **legend):
    for ax in axes:
        ax.grid(True, which="both", alpha=0.3)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=8, **legend)
    fig.savefig(path, dpi=120, bbox_inches="tight")
    plt.close(fig)


def plot_stage_times(path, runs):
    fig, ax = plt.subplots(figsize=(8.5, 5))
    top = max((r["ranks"] for r in ok(runs)), default=None)
    sel = sorted(ok(runs, top), key=lambda r: r["n_dofs"])
    for i, stage in enumerate(STAGES):
        pts = [(r["n_dofs"], r["timings"][stage]) for r in sel if r.get("timings", {}).get(stage, 0) > 0]
        if pts and max(t for _, t in pts) >= 1e-3:  # leave out empty stages (e.g. a search done elsewhere)
            ax.loglog(*zip(*pts), "o-" if i < 10 else "^--", color=f"C{i % 10}", label=stage)
    pts = [(r["n_dofs"], r["wall_seconds"]) for r in sel if r.get("wall_seconds")]
    if pts:
        ax.loglog(*zip(*pts), "s-", color="k", lw=2, label="wall (end to end)")
        n = [pts[0][0], pts[-1][0]]
        ax.loglog(n, [pts[0][1] * x / n[0] for x in n], ":", color="gray", label="O(N) from the smallest wall")
    else:
        no_data(ax, "no successful runs")
    ax.set(xlabel="DOFs", ylabel="time (s, max over ranks)", title=f"Stage times on {top} rank(s)")
    finish(fig, [ax], path, loc="center left", bbox_to_anchor=(1.01, 0.5))


def strong_pairs(runs):
    """(R, run on 1 rank, run on R ranks) for each case run on 1 and on R > 1 ranks."""
    one = {r["case_file"]: r for r in ok(runs, 1)}
    return [(r["ranks"], one[r["case_file"]], r) for r in ok(runs) if r["ranks"] > 1 and r["case_file"] in one]


def plot_strong(path, runs):
    fig, (ax_s, ax_e) = plt.subplots(1, 2, figsize=(12, 4.8))
    pairs = strong_pairs(runs)
    for R in sorted({p[0] for p in pairs}):
        sel = sorted((p for p in pairs if p[0] == R), key=lambda p: p[1]["n_dofs"])
        for g in GROUPS:
            pts = [(a["n_dofs"], group_time(a, g) / group_time(b, g)) for _, a, b in sel
                   if group_time(a, g) and group_time(b, g)]
            if pts:
                x, s = zip(*pts)
                style = dict(color=COLORS[g], ls="-" if R == 2 else "--", marker="o", label=f"{g}, {R} ranks")
                ax_s.semilogx(x, s, **style)
                ax_e.semilogx(x, [100 * v / R for v in s], **style)
        ax_s.axhline(R, ls=":", color="gray", label=f"ideal, {R} ranks")
    ax_e.axhline(85, ls="--", lw=1, color=COLORS["shape functions + assembly"], label="target 85% (shape + assembly)")
    ax_e.axhline(70, ls="--", lw=1, color=COLORS["end to end"], label="target 70% (end to end)")
    if not pairs:
        no_data(ax_s, "no case run on 1 and on more ranks")
    ax_s.set(xlabel="DOFs", ylabel="speed-up T1 / TR", title="Strong scaling: speed-up")
    ax_e.set(xlabel="DOFs", ylabel="efficiency T1 / (R TR) (%)", title="Strong scaling: parallel efficiency")
    ax_e.set_ylim(bottom=0)
    finish(fig, [ax_s, ax_e], path)


def weak_pairs(runs):
    """(R, A on 1 rank, B on R ranks) with B's nodes per rank within 25% of A's (the closest B)."""
    pairs = []
    for a in ok(runs, 1):
        for R in sorted({r["ranks"] for r in ok(runs)} - {1}):
            cands = [(abs(math.log(b["n_nodes"] / R / a["n_nodes"])), b) for b in ok(runs, R)]
            cands = [c for c in cands if c[0] <= math.log(1.25)]
            if cands:
                pairs.append((R, a, min(cands, key=lambda c: c[0])[1]))
    return pairs


def plot_weak(path, runs):
    fig, axes = plt.subplots(1, len(GROUPS), figsize=(14, 4.5), layout="constrained")
    pairs = weak_pairs(runs)
    for ax, g in zip(axes, GROUPS):
        for R, a, b in pairs:
            ta, tb = group_time(a, g), group_time(b, g)
            if ta and tb:
                xa, xb = a["n_nodes"], b["n_nodes"] / R
                ax.loglog([xa, xb], [ta, tb], "-", color="gray", lw=0.8)
                ax.loglog(xa, ta, "o", color=COLORS[g])
                ax.loglog(xb, tb, "o", mfc="none", color=COLORS[g])
                ax.annotate(f"{ta / tb:.0%}" + ("" if R == 2 else f" ({R} ranks)"), (xb, tb),
                            textcoords="offset points", xytext=(6, 4), fontsize=8)
        ax.set(xlabel="nodes per rank", ylabel="time (s)", title=g)
    if pairs:
        axes[0].plot([], [], "o", color="gray", label="A on 1 rank")
        axes[0].plot([], [], "o", mfc="none", color="gray", label="B on R ranks; label T1(A) / TR(B)")
    else:
        no_data(axes[1], "no pair: a case on 1 rank and ~R times its nodes on R ranks")
    fig.suptitle("Weak scaling: the same nodes per rank on 1 and on R ranks")
    finish(fig, axes, path)


def plot_matvec(path, runs, bandwidth):
    fig, ax = plt.subplots(figsize=(8, 5))
    for i, R in enumerate(sorted({r["ranks"] for r in ok(runs)})):
        pts = sorted((r["n_dofs"], r["matvec"]["gbytes_per_second"]) for r in ok(runs, R) if r.get("matvec"))
        if pts:
            ax.semilogx(*zip(*pts), "o-", color=f"C{i}", label=f"MatMult, {R} rank(s)")
        if triad(bandwidth, R):
            ax.axhline(triad(bandwidth, R), ls="--", color=f"C{i}",
                       label=f"measured triad bandwidth, {R} rank(s): {triad(bandwidth, R):.1f} GB/s")
    ax.set(xlabel="DOFs", ylabel="GB/s", title="Stiffness matrix-vector product throughput")
    ax.set_ylim(bottom=0)
    finish(fig, [ax], path)


def physical_total(run):
    """The sum of a run's peaks with the pages its processes share (--metrics'
    shared_mb) counted once, not once per rank (MB), or None without shared_mb."""
    shared = run.get("shared_mb") or []
    if len(shared) != run["ranks"] or None in shared:
        return None
    return sum(run["peak_rss_mb"]) - sum(shared) + max(shared)


def measure_baseline(args, ranks):
    """The memory every process holds whatever the problem (the interpreter, numpy,
    scipy, PETSc, MPI and every compiled kernel loaded: built ahead of time, or numba's
    compiler with them where they are not): the small case
    args.baseline run on 1 and on `ranks` ranks with every compiled kernel forced
    (RPIM_PAR_KERNEL=numba, as the large runs load them); with peak = b + d / R (d its
    data, divided over the ranks) the per-process part is b = (R p_R - p_1) / (R - 1),
    p_R the mean peak over the R ranks.  Returns the record of baseline.json."""
    env = {"RPIM_PAR_KERNEL": "numba"}
    one, many = (run_case(args, args.baseline, r, env) for r in (1, ranks))
    record = {"case_file": one["case_file"], "ranks": ranks}
    if one["status"] != "ok" or many["status"] != "ok":
        failed = one if one["status"] != "ok" else many
        print(f"per-process baseline: FAILED ({failed['ranks']} rank(s), exit {failed['returncode']})", flush=True)
        return {**record, "status": "failed", "stderr_tail": failed["stderr_tail"]}
    p1, peaks = one["peak_rss_mb"][0], many["peak_rss_mb"]
    b = (sum(peaks) - p1) / (ranks - 1)
    print(f"per-process baseline: {b:,.0f} MB (`{record['case_file']}`, {one['n_nodes']:,} nodes: peak {p1:,.0f} MB "
          f"on 1 rank, {sum(peaks) / ranks:,.0f} MB per rank on {ranks})", flush=True)
    return {**record, "status": "ok", "n_nodes": one["n_nodes"], "peak_1_mb": p1, "peaks_mb": peaks,
            "shared_mb": many.get("shared_mb"), "baseline_mb": b}


def baseline_mb(baseline):
    """The per-process memory of baseline.json (MB), or None where it was not measured."""
    return baseline.get("baseline_mb") if baseline and baseline.get("status") == "ok" else None


def plot_memory(path, runs, baseline=None):
    fig, (ax_r, ax_t) = plt.subplots(1, 2, figsize=(12, 4.8))
    drawn = False
    for i, case in enumerate(sorted({r["case_file"] for r in ok(runs)})):
        sel = sorted((r for r in ok(runs) if r["case_file"] == case and r.get("peak_rss_mb")),
                     key=lambda r: r["ranks"])
        one = [r for r in sel if r["ranks"] == 1]
        if len(sel) < 2 or not one:
            continue
        drawn = True
        ranks = [r["ranks"] for r in sel]
        base = one[0]["peak_rss_mb"][0]
        name = os.path.basename(case)
        ax_r.loglog(ranks, [max(r["peak_rss_mb"]) for r in sel], "o-", color=f"C{i}", label=f"{name}, largest rank")
        ax_r.loglog(ranks, [min(r["peak_rss_mb"]) for r in sel], "v--", color=f"C{i}", label="smallest rank")
        ax_r.loglog(ranks, [base / R for R in ranks], ":", color=f"C{i}", label="ideal: 1-rank peak / R")
        fixed = baseline_mb(baseline)
        if fixed is not None:  # the floor when each process also holds its fixed part
            ax_r.loglog(ranks, [(base - fixed) / R + fixed for R in ranks], "-.", color=f"C{i}", lw=1,
                        label=f"(1-rank peak - b) / R + b, b = {fixed:,.0f} MB per process")
        ax_t.semilogx(ranks, [sum(r["peak_rss_mb"]) / base for r in sel], "o-", color=f"C{i}", label=name)
        counted_once = [(r["ranks"], physical_total(r) / base) for r in sel if physical_total(r) is not None]
        if counted_once:
            ax_t.semilogx(*zip(*counted_once), "s:", color=f"C{i}", label=f"{name}, shared pages counted once")
        if fixed is not None:  # what grows with the problem: each process's fixed part taken out
            ax_t.semilogx(ranks, [(sum(r["peak_rss_mb"]) - len(r["peak_rss_mb"]) * fixed) / (base - fixed)
                                  for r in sel], "d-.", color=f"C{i}", label=f"{name}, less {fixed:,.0f} MB per process")
    ax_t.axhline(1.25, ls="--", color="gray", label="target 1.25x (issue #14)")
    if not drawn:
        no_data(ax_r, "no case run on 1 and on more ranks")
    ax_r.set(xlabel="ranks", ylabel="peak resident memory per rank (MB)", title="Memory per rank")
    ax_t.set(xlabel="ranks", ylabel="sum of the ranks' peaks / 1-rank peak", title="Total memory")
    counts = sorted({r["ranks"] for r in ok(runs)})
    for ax in (ax_r, ax_t):  # the rank counts as plain ticks on the log axis
        ax.set_xticks(counts, [str(c) for c in counts])
        ax.xaxis.set_minor_locator(matplotlib.ticker.NullLocator())
    ax_t.set_ylim(bottom=0)
    finish(fig, [ax_r, ax_t], path)


def label(r):
    return f"{r.get('case', '?')} (`{r['case_file']}`), {r['n_nodes']:,} nodes, {r['ranks']} rank(s)"


def verdict(target, value, passed, run):
    """A targets-table row; passed None: not applicable."""
    return target, value, "n/a" if passed is None else ("pass" if passed else "FAIL"), run


def at_most_ranks(runs):
    """(the largest rank count of the successful runs, its runs by node count)."""
    R = max((r["ranks"] for r in ok(runs)), default=None)
    return R, sorted(ok(runs, R), key=lambda r: r["n_nodes"])


def targets(runs, bandwidth):
    """Rows (target, measured, pass/fail/n/a, run) of the targets table."""
    rows = []
    row = lambda *cells: rows.append(verdict(*cells))  # noqa: E731
    R, at_r = at_most_ranks(runs)
    if not at_r:
        return [("any successful run", "none", "n/a", "")]
    small, big = at_r[0], at_r[-1]
    row("(a) wall time of the largest run <= 120 s", f"{big['wall_seconds']:.1f} s", big["wall_seconds"] <= 120,
        label(big))
    gib = sum(big["peak_rss_mb"]) / 1024 if big.get("peak_rss_mb") else None
    row("(a) peak memory of the largest run, sum over ranks <= 12 GiB", "n/a" if gib is None else f"{gib:.2f} GiB",
        None if gib is None else gib <= 12, label(big))
    t = group_time(big, "shape functions + assembly")
    ev, qp = (big["n_evaluation_points"] / (R * t), big["n_quadrature_points"] / (R * t)) if t else (None, None)
    row("(b) shape functions + assembly: evaluation points / (ranks x time) >= 200,000 / s / rank",
        f"{ev:,.0f} / s / rank (quadrature points: {qp:,.0f} / s / rank)" if t else "no timings",
        ev >= 200_000 if t else None, label(big))
    pairs = sorted((p for p in strong_pairs(runs) if p[0] == R), key=lambda p: p[1]["n_nodes"])
    for g, goal in (("shape functions + assembly", 0.85), ("end to end", 0.70)):
        a, b = pairs[-1][1:] if pairs else (None, None)
        e = group_time(a, g) / (R * group_time(b, g)) if a and group_time(a, g) and group_time(b, g) else None
        row(f"(c) 1 -> {R} rank efficiency of the largest case run on both, {g} >= {goal:.0%}",
            "no case run on 1 and on R ranks" if e is None else f"{e:.1%}", None if e is None else e >= goal,
            "" if e is None else f"{label(b)} vs 1 rank")
    growth = big["iterations"] / small["iterations"] if small is not big and small.get("iterations") else None
    row(f"(d) CG iteration growth, smallest to largest case on {R} rank(s) <= 1.5x",
        "needs two case sizes" if growth is None else f"{small['iterations']} -> {big['iterations']} iterations "
        f"({growth:.2f}x), {small['n_nodes']:,} -> {big['n_nodes']:,} nodes",
        None if growth is None else growth <= 1.5, label(big) if growth is None else f"{label(small)}; {label(big)}")
    ratio = solve_bound_ratio(big, bandwidth)
    row("(e) solve time / bandwidth bound (iterations x bytes per iteration / triad bandwidth) <= 2x",
        "n/a" if ratio is None else f"{ratio:.2f}x (solve {big['timings']['solve']:.2f} s, {big['iterations']} "
        f"iterations, triad {triad(bandwidth, R):.1f} GB/s)", None if ratio is None else ratio <= 2, label(big))
    return rows


def memory_targets(runs, baseline=None):
    """Rows of issue #14's memory targets for the largest case run on 1 rank and on
    the most ranks (the same case file), or none; with a measured per-process
    baseline (measure_baseline) also the targets on the memory that grows with the
    problem (each peak less the baseline)."""
    one = {r["case_file"]: r for r in ok(runs, 1) if r.get("peak_rss_mb")}
    many = [r for r in ok(runs) if r["ranks"] > 1 and r["case_file"] in one and r.get("peak_rss_mb")]
    if not many:
        return []
    b = max(many, key=lambda r: (r["ranks"], r["n_nodes"]))
    a, R, peaks = one[b["case_file"]], b["ranks"], b["peak_rss_mb"]
    base = a["peak_rss_mb"][0]
    ghosts = [h["ghost_nodes"] for h in b.get("holdings", [])]
    ghost_share = base * max(ghosts) / b["n_nodes"] if ghosts else 0.0  # the ghost layer at the 1-rank cost per node
    ideal = base / R + ghost_share
    rows = [verdict(f"(#14) total peak on {R} ranks <= 1.25x the 1-rank peak",
                    f"{sum(peaks) / base:.2f}x ({sum(peaks):,.0f} / {base:,.0f} MB)", sum(peaks) <= 1.25 * base, label(b)),
            verdict(f"(#14) per-rank peak on {R} ranks within 15% of the 1-rank peak / {R} + the ghost layer's share",
                    f"{max(peaks):,.0f} MB against {ideal:,.0f} MB ({base / R:,.0f} + {ghost_share:,.0f})",
                    max(peaks) <= 1.15 * ideal, label(b)),
            verdict(f"(#14) rank 0's peak <= 1.5x the other ranks' on {R} ranks",
                    f"{peaks[0] / max(peaks[1:]):.2f}x", peaks[0] <= 1.5 * max(peaks[1:]), label(b))]
    physical = physical_total(b)
    if physical is not None:  # the pages R processes share, counted once
        shared = b["shared_mb"]
        rows.append(verdict(f"(#14, physical) total peak on {R} ranks, the pages shared between processes counted "
                            "once, <= 1.25x the 1-rank peak",
                            f"{physical / base:.2f}x ({physical:,.0f} / {base:,.0f} MB; {sum(shared) - max(shared):,.0f}"
                            f" MB of shared pages counted {R - 1} more times in the sum)",
                            physical <= 1.25 * base, label(b)))
    if baseline_mb(baseline) is not None:
        rows += baseline_rows(b, base, max(ghosts, default=0), baseline)
    return rows


def baseline_rows(run, base, ghosts, baseline):
    """issue #14's total and per-rank rows on the memory that grows with the problem:
    every peak of `run` (R ranks) and the 1-rank peak `base` less the per-process
    baseline; ghosts: the most ghost nodes of a rank."""
    fixed, R = baseline_mb(baseline), run["ranks"]
    grown, base_grown = [p - fixed for p in run["peak_rss_mb"]], base - fixed
    share = base_grown * ghosts / run["n_nodes"]
    ideal = base_grown / R + share
    why = f"per-process baseline {fixed:,.0f} MB, `{baseline['case_file']}` on 1 and {baseline['ranks']} ranks"
    return [verdict(f"(#14, less the per-process baseline) total on {R} ranks <= 1.25x the 1-rank one",
                    f"{sum(grown) / base_grown:.2f}x ({sum(grown):,.0f} / {base_grown:,.0f} MB; {why})",
                    sum(grown) <= 1.25 * base_grown, label(run)),
            verdict(f"(#14, less the per-process baseline) per-rank peak on {R} ranks within 15% of the 1-rank "
                    f"one / {R} + the ghost layer's share",
                    f"{max(grown):,.0f} MB against {ideal:,.0f} MB ({base_grown / R:,.0f} + {share:,.0f})",
                    max(grown) <= 1.15 * ideal, label(run))]


def solid_targets(runs, bandwidth):
    """Rows of the 3D targets (issue #10): the first run of 10^6 DOFs or more (else the
    largest) end to end under 300 s and 20 GiB over all ranks, with its nonzeros per
    row, iterations, memory per rank and stage times as figures."""
    rows = []
    row = lambda *cells: rows.append(verdict(*cells))  # noqa: E731
    R, at_r = at_most_ranks(runs)
    if not at_r:
        return [("any successful run", "none", "n/a", "")]
    big = next((r for r in at_r if r["n_dofs"] >= 1_000_000), at_r[-1])
    row("(3D) 10^6 DOFs end to end <= 300 s", f"{big['wall_seconds']:.1f} s ({big['n_dofs']:,} DOFs)",
        big["wall_seconds"] <= 300 if big["n_dofs"] >= 1_000_000 else None, label(big))
    gib = sum(big["peak_rss_mb"]) / 1024 if big.get("peak_rss_mb") else None
    row("(3D) 10^6 DOFs, peak memory summed over ranks <= 20 GiB", "n/a" if gib is None else
        f"{gib:.2f} GiB ({' / '.join(f'{m:,.0f}' for m in big['peak_rss_mb'])} MB per rank)",
        None if gib is None or big["n_dofs"] < 1_000_000 else gib <= 20, label(big))
    stages = ", ".join(f"{k} {v:.1f} s" for k, v in big.get("timings", {}).items() if v >= 0.5)
    row("(3D) figures of that run", f"{big['nonzeros'] / big['n_dofs']:.0f} nonzeros per row, {big['iterations']} "
        f"CG + GAMG iterations; {stages}", None, label(big))
    ratio = solve_bound_ratio(big, bandwidth)
    row("(3D) solve time / bandwidth bound", "n/a" if ratio is None else f"{ratio:.2f}x", None, label(big))
    return rows


def is_solid(run):
    """Whether the run is of a 3D model (3 DOFs per node)."""
    return run.get("n_dofs") == 3 * run.get("n_nodes", 0)


def formulation(run):
    """The run's [formulation] type (runs before issue #12 did not record it: displacement)."""
    return run.get("formulation", "displacement")


def mixed_targets(runs, all_runs):
    """Rows of the targets of the locking-free family (issue #12): `runs` the projected
    (mixed) runs, `all_runs` also the displacement-only runs of the same node sets."""
    rows = []
    row = lambda *cells: rows.append(verdict(*cells))  # noqa: E731
    R, at_r = at_most_ranks(runs)
    if not at_r:
        return [("any successful locking-free run", "none", "n/a", "")]
    small, big = at_r[0], at_r[-1]
    row("(a) wall time of the largest locking-free run <= 240 s", f"{big['wall_seconds']:.1f} s",
        big["wall_seconds"] <= 240, label(big))
    gib = sum(big["peak_rss_mb"]) / 1024
    row("(a) its peak memory, sum over ranks <= 16 GiB", f"{gib:.2f} GiB", gib <= 16, label(big))
    for r in at_r:
        twin = [c for c in ok(all_runs, R) if formulation(c) == "displacement" and c["n_nodes"] == r["n_nodes"]]
        if twin:
            ratio = r["wall_seconds"] / twin[0]["wall_seconds"]
            row("(b) wall time over the displacement-only (nu = 0.3, CG + GAMG) run of the same nodes <= 2.5x",
                f"{ratio:.2f}x ({r['wall_seconds']:.1f} s / {twin[0]['wall_seconds']:.1f} s; peak memory "
                f"{sum(r['peak_rss_mb']) / 1024:.2f} / {sum(twin[0]['peak_rss_mb']) / 1024:.2f} GiB)",
                ratio <= 2.5, f"{label(r)} vs `{twin[0]['case_file']}`")
    growth = big["iterations"] / small["iterations"] if small is not big else None
    row(f"(c) outer FGMRES iteration growth, smallest to largest case on {R} rank(s) <= 1.5x",
        "needs two case sizes" if growth is None else f"{small['iterations']} -> {big['iterations']} iterations "
        f"({growth:.2f}x), {small['n_nodes']:,} -> {big['n_nodes']:,} nodes",
        None if growth is None else growth <= 1.5, f"{label(small)}; {label(big)}")
    return rows


def memory_by_stage(runs):
    """Lines of a table: for the largest case run on 1 rank and on the most ranks R,
    the mean resident memory per rank after each stage against the 1-rank run's / R,
    and the difference (what each rank holds beyond its share), MB; [] without such runs."""
    one = {r["case_file"]: r for r in ok(runs, 1) if r.get("resident_after_stage_mb")}
    many = [r for r in ok(runs) if r["ranks"] > 1 and r["case_file"] in one and r.get("resident_after_stage_mb")]
    if not many:
        return []
    b = max(many, key=lambda r: (r["ranks"], r["n_nodes"]))
    a, R = one[b["case_file"]], b["ranks"]
    lines = ["", f"Resident memory after each stage (`{b['case_file']}`), MB: the mean over {R} ranks against the "
             f"1-rank run's / {R}; beyond: what each rank holds above its share (the fixed part of every process "
             "included).", "", f"| stage | 1 rank | 1 rank / {R} | {R} ranks, mean | beyond |", "| --- | ---: | ---: | ---: | ---: |"]
    for stage, values in a["resident_after_stage_mb"].items():
        mine = b["resident_after_stage_mb"].get(stage)
        if values[0] is None or not mine or None in mine:
            continue
        mean = sum(mine) / len(mine)
        lines.append(f"| {stage} | {values[0]:,.0f} | {values[0] / R:,.0f} | {mean:,.0f} | {mean - values[0] / R:,.0f} |")
    return lines


def write_targets(path, rows, runs, bandwidth):
    lines = ["# Performance targets", "", "| target | measured | result | run |", "| --- | --- | --- | --- |"]
    lines += [f"| {' | '.join(r)} |" for r in rows]
    lines += ["", "The measured bandwidth is the triad of postprocess/stream.py, summed over concurrent ranks:"]
    for R, d in sorted(bandwidth.get("ranks", {}).items(), key=lambda kv: int(kv[0])):
        lines.append(f"- {R} rank(s): " + (f"triad {d['triad_gbps']:.1f} GB/s, copy {d['copy_gbps']:.1f} GB/s"
                                           if "triad_gbps" in d else "measurement failed"))
    if not bandwidth.get("ranks"):
        lines.append("- not measured (no bandwidth.json)")
    lines += ["", "Peak memory: the sum of `peak_rss_mb` over ranks, read as MiB (1 GiB = 1024 MiB)."]
    unrecorded = "not recorded in the metrics (before commit 3df0a93 of 2026-12-24)"
    heaps = sorted({r.get("heap", unrecorded) for r in runs if r["status"] == "ok"})
    lines.append("malloc settings of the runs (core/allocator.heap_setting): " + "; ".join(heaps) + ".")
    lines += memory_by_stage(runs)
    failed = [f"`{r['case_file']}` on {r['ranks']} rank(s) (exit {r.get('returncode')})"
              for r in runs if r["status"] != "ok"]
    if failed:
        lines += ["", "Failed runs, left out: " + ", ".join(failed)]
    with open(path, "w") as f:
        f.write("\n".join(lines) + "\n")
    for t, v, p, _ in rows:
        print(f"{p:>4}  {t}: {v}")


def run_study(args, cases, runs_path):
    """Every case on every rank count, the fastest of args.repeat runs kept; runs.json after each."""
    runs, total, i = [], len(cases) * len(args.ranks) * args.repeat, 0
    for case in cases:
        for ranks in args.ranks:
            tries = []
            for k in range(args.repeat):
                i += 1
                r = run_case(args, case, ranks)
                info = (f"wall {r['wall_seconds']:.2f} s, {r['iterations']} iterations, {r['n_nodes']:,} nodes"
                        if r["status"] == "ok" else
                        f"FAILED (exit {r['returncode']}): " + (r["stderr_tail"].splitlines() or [""])[-1])
                print(f"[{i}/{total}] {r['case_file']} on {ranks} rank(s), run {k + 1}: {info}", flush=True)
                tries.append(r)
            good = [r for r in tries if r["status"] == "ok"]
            runs.append(min(good, key=lambda r: r["wall_seconds"]) if good else tries[-1])
            with open(runs_path, "w") as f:
                json.dump(sort_runs(runs), f, indent=1)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--cases", nargs="+", help="case files (default: cases/scaling/*.toml)")
    ap.add_argument("--ranks", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--out", default=os.path.join(ROOT, "postprocess", "results", "scaling"))
    ap.add_argument("--repeat", type=int, default=1, help="runs per configuration, the fastest wall time kept")
    ap.add_argument("--plot-only", action="store_true", help="redraw from DIR/runs.json and DIR/bandwidth.json")
    ap.add_argument("--mpiexec", default=os.path.join(os.path.dirname(sys.executable), "mpiexec"))
    ap.add_argument("--python", default=sys.executable)
    ap.add_argument("--timeout", type=float, default=3600, help="seconds per run before it is killed")
    ap.add_argument("--stream-doubles", type=int, default=2**25, help="STREAM array length (default 2**25)")
    ap.add_argument("--baseline", default=os.path.join(ROOT, "cases", "scaling", "indentation_0012k.toml"),
                    help="the small case that measures each process's fixed memory (run on 1 and on the most "
                         "ranks when --ranks has 1 and more; 'none': not measured)")
    ap.add_argument("--formulation", choices=["displacement", "projected"],
                    help="plots and targets of these runs only; 'projected': the targets of the locking-free "
                         "family (issue #12), its cost against the displacement-only runs of the same nodes")
    args = ap.parse_args()
    runs_path, bw_path = os.path.join(args.out, "runs.json"), os.path.join(args.out, "bandwidth.json")
    baseline_path = os.path.join(args.out, "baseline.json")
    if args.plot_only and not os.path.exists(runs_path):
        ap.error(f"--plot-only: no {runs_path}")
    if not args.plot_only:
        cases = [os.path.abspath(c) for c in args.cases] if args.cases else \
            sorted(glob.glob(os.path.join(ROOT, "cases", "scaling", "*.toml")))
        if not cases:
            ap.error("no case files (cases/scaling/*.toml is empty; give --cases)")
        os.makedirs(args.out, exist_ok=True)
        with open(bw_path, "w") as f:
            json.dump(measure_bandwidth(args), f, indent=1)
        run_study(args, cases, runs_path)
        if args.baseline != "none" and 1 in args.ranks and max(args.ranks) > 1:
            with open(baseline_path, "w") as f:
                json.dump(measure_baseline(args, max(args.ranks)), f, indent=1)
    with open(runs_path) as f:
        runs = sort_runs(json.load(f))
    bandwidth = {}
    if os.path.exists(bw_path):
        with open(bw_path) as f:
            bandwidth = json.load(f)
    baseline = None
    if os.path.exists(baseline_path):
        with open(baseline_path) as f:
            baseline = json.load(f)
    out = lambda name: os.path.join(args.out, name)  # noqa: E731
    write_csv(out("runs.csv"), runs, bandwidth)
    sel = [r for r in runs if formulation(r) == args.formulation] if args.formulation else runs
    plot_stage_times(out("stage_times.png"), sel)
    plot_strong(out("strong_scaling.png"), sel)
    plot_weak(out("weak_scaling.png"), sel)
    plot_matvec(out("matvec_bandwidth.png"), sel, bandwidth)
    plot_memory(out("memory.png"), sel, baseline)
    if args.formulation == "projected":
        rows = mixed_targets(sel, runs)
    elif sel and all(is_solid(r) for r in ok(sel)):
        rows = solid_targets(sel, bandwidth)
    else:
        rows = targets(sel, bandwidth)
    write_targets(out("targets.md"), rows + memory_targets(sel, baseline), runs, bandwidth)
    print(f"wrote {args.out}: runs.csv, 5 plots, targets.md (from runs.json, bandwidth.json)")


if __name__ == "__main__":
    main()
