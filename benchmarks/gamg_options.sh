#!/usr/bin/env bash
# CG + GAMG iterations, set-up and solve time (2 ranks) under a few GAMG settings:
# the evidence for GAMG_DEFAULTS in rpim_par/parallel/solver.py.  Run from the
# repository root after `make setup`:
#   bash benchmarks/gamg_options.sh [CASE.toml]     (default: the 45k-node scaling case)
# Measured 2026-12-14, cases/scaling/indentation_0050k.toml:
#   threshold 0.05, aggressive 0:  27 its, set-up 2.4 s, solve 3.9 s
#   threshold 0.05, aggressive 1:  30 its, set-up 0.9 s, solve 1.4 s   <- the default
#   threshold 0.01, aggressive 1:  33 its, set-up 0.9 s, solve 1.4 s
#   agg_nsmooths 0 (unsmoothed):   71 its, set-up 0.7 s, solve 7.7 s
# (the 697-node cantilever prefers aggressive 0: 94 vs 124 its, 0.12 vs 0.13 s).
set -u
CASE=${1:-cases/scaling/indentation_0050k.toml}
for o in "-rpim_pc_gamg_threshold 0.05 -rpim_pc_gamg_aggressive_coarsening 0" \
         "-rpim_pc_gamg_threshold 0.05 -rpim_pc_gamg_aggressive_coarsening 1" \
         "-rpim_pc_gamg_threshold 0.01 -rpim_pc_gamg_aggressive_coarsening 1" \
         "-rpim_pc_gamg_threshold 0.0 -rpim_pc_gamg_aggressive_coarsening 1" \
         "-rpim_pc_gamg_threshold 0.05 -rpim_pc_gamg_aggressive_coarsening 1 -rpim_mg_levels_ksp_max_it 3" \
         "-rpim_pc_gamg_agg_nsmooths 0"; do
  .venv/bin/mpiexec -n 2 .venv/bin/python -m rpim_par "$CASE" --output /tmp/rpim_gamg --quiet \
    --metrics /tmp/rpim_gamg.json $o || continue
  .venv/bin/python -c "
import json, sys
m = json.load(open('/tmp/rpim_gamg.json')); t = m['timings']
print(f\"{sys.argv[1]:<90s} {m['iterations']:4d} its  set-up {t['solver_setup']:6.2f} s  solve {t['solve']:6.2f} s\")" "$o"
done
