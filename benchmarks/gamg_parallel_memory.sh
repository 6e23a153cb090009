#!/usr/bin/env bash
# GAMG's set-up memory on R ranks against one (issue #14): a case run with PETSc
# options, printing the iterations, set-up and solve seconds, the set-up's resident
# growth per rank (resident after solver_setup less after boundary_conditions, mean and
# sum over the ranks), its peak above that, and the sum of the ranks' peaks.  Compare
# the mean growth on R ranks with the 1-rank growth / R.  From the repository root:
#   bash benchmarks/gamg_parallel_memory.sh R [CASE.toml] [PETSc options...]
#   e.g. bash benchmarks/gamg_parallel_memory.sh 8 cases/scaling/indentation_0200k.toml -rpim_pc_gamg_aggressive_square_graph true
set -u
R=${1:?ranks}; CASE=${2:-cases/scaling/indentation_0200k.toml}; shift; shift || true
OUT=${TMPDIR:-/tmp}/rpim_gamg_memory
.venv/bin/mpiexec -n "$R" .venv/bin/python -m rpim_par "$CASE" --quiet --output "$OUT" --metrics "$OUT.json" "$@" \
  > "$OUT.log" 2>&1 || { echo "failed:"; tail -3 "$OUT.log"; exit 1; }
.venv/bin/python - "$R" "$OUT.json" "$*" <<'PY'
import json, sys
R, m = int(sys.argv[1]), json.load(open(sys.argv[2]))
res, peak = m["resident_after_stage_mb"], m["peak_after_stage_mb"]
grow = [a - b for a, b in zip(res["solver_setup"], res["boundary_conditions"])]
above = [p - b for p, b in zip(peak["solver_setup"], res["boundary_conditions"])]
print(f"{R} rank(s) {sys.argv[3]!r}: {m['iterations']} iterations, set-up {m['timings']['solver_setup']:.1f} s, "
      f"solve {m['timings']['solve']:.1f} s; set-up resident growth per rank {sum(grow) / R:.0f} MB "
      f"(sum {sum(grow):.0f}), peak above the pre-set-up resident {sum(above) / R:.0f} MB per rank; "
      f"sum of the peaks {sum(m['peak_rss_mb']):.0f} MB")
PY
