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
# Threshold across the scaling family, 2026-12-21 (commit 7904f5e, 2 ranks, one run
# each unless two are given; iterations, set-up + solve in s, largest peak in MB):
#   nodes   0.05 (default)                0.02                        0.01           0.0
#   12k     27, 0.20 + 0.17, 157          31, 0.15 + 0.16, 158        34, 0.25+0.37  43, 0.25+0.46
#   50k     31, 0.69 + 0.59, 454          33, 0.44 + 0.55, 445        36, 0.44+0.68  47, 0.42+0.83
#   100k    30, 1.42 + 1.28, 484          34, 0.90 + 1.15, 465
#   200k    31, 2.76 + 2.40, 738          33, 1.69 + 2.60, 718        34, 1.71+2.54  45, 2.30+6.20
#   500k    30, 7.36 + 5.87, 1,544        33, 9.52 + 8.24, 1,351
#   1000k   31, 18.5 + 13.0 / 18.4 + 14.9, 2,944 / 2,725
#                                         31, 9.95 + 12.65 / 9.82 + 10.99, 2,504 / 2,516
#                                                                     34, 10.8+13.4  (0.1: 31, 28.1+14.3)
# Repeated, interleaved (0.05, 0.03, 0.02; twice; the same evening): 500k 14.02 / 13.19,
# 11.01 / 10.84, 12.05 / 9.34 s (30, 31, 33 iterations); 1000k 31.62 / 27.77, 22.95 /
# 22.39, 18.98 / 19.66 s (31 each), largest peak 2,705 / 2,851, 2,723 / 2,612, 2,465 /
# 2,469 MB: the single slower 500k run above (17.8 s) was not reproduced.  The 2D
# default is 0.02 since (rpim_par/parallel/options.py).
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
