#!/usr/bin/env bash
# CG + GAMG on a 3D case (2 ranks) under smoothed and unsmoothed aggregation, run
# twice interleaved (this machine is shared): the evidence for GAMG_DEFAULTS_3D in
# rpim_par/parallel/options.py.  Iterations, set-up and solve time, whole-process
# wall time, peak memory per rank, the full-body force and the GAMG levels (rows /
# nonzeros per row).  Run from the repository root after `make setup`:
#   bash benchmarks/gamg_options_3d.sh [CASE.toml]   (default: punch3d_0086k, ~12 min)
# The 3D default (unsmoothed aggregation, Chebyshev/Jacobi, W-cycles) is the empty
# option string; the others name every setting they change (the W-cycle figures of
# options.py: bash benchmarks/gamg_options_3d.sh cases/scaling_3d/punch3d_0240k.toml).
set -u
CASE=${1:-cases/scaling_3d/punch3d_0086k.toml}
OUT=${TMPDIR:-/tmp}/rpim_gamg3d
SOR="-rpim_mg_levels_ksp_type richardson -rpim_mg_levels_pc_type sor"
for rep in 1 2; do
  for o in "-rpim_pc_gamg_agg_nsmooths 1" "" "-rpim_mg_levels_ksp_max_it 4" "$SOR" \
           "-rpim_mg_levels_pc_type sor" "-rpim_pc_gamg_aggressive_coarsening 0" "-rpim_mg_levels_ksp_max_it 1" \
           "-rpim_pc_mg_cycle_type v" "-rpim_pc_mg_cycle_type v -rpim_mg_levels_ksp_max_it 1" \
           "-rpim_pc_gamg_aggressive_square_graph false" "-rpim_pc_gamg_coarse_eq_limit 5000"; do
    .venv/bin/mpiexec -n 2 .venv/bin/python -m rpim_par "$CASE" --output "$OUT" --quiet \
      --metrics "$OUT.json" $o > "$OUT.log" 2>&1 || { echo "failed: $o"; tail -3 "$OUT.log"; continue; }
    .venv/bin/python - "$o" "$OUT.json" <<'PY'
import json, sys
m = json.load(open(sys.argv[2])); t = m["timings"]
force = m["reactions"]["contact"][-1]
levels = " ".join(f"{l['rows']}/{l['nonzeros'] / max(l['rows'], 1):.0f}" for l in m["solve_model"]["levels"])
print(f"{sys.argv[1]:<62s} {m['iterations']:4d} its  set-up {t['solver_setup']:6.2f} s  solve {t['solve']:6.2f} s"
      f"  wall {m['wall_seconds']:6.1f} s  peak {max(m['peak_rss_mb']):6.0f} MB  Fz {force:.6e}  levels {levels}")
PY
  done
done
