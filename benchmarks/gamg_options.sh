#!/usr/bin/env bash
# CG iterations of the cantilever case (2 ranks) under a few GAMG settings.
# Run from the repository root after `make setup`:  bash benchmarks/gamg_options.sh
set -u
CASE=${1:-cases/cantilever.toml}
for o in "-rpim_pc_gamg_threshold 0 -rpim_pc_gamg_aggressive_coarsening 1" \
         "-rpim_pc_gamg_threshold 0.05 -rpim_pc_gamg_aggressive_coarsening 1" \
         "-rpim_pc_gamg_threshold 0 -rpim_pc_gamg_aggressive_coarsening 0" \
         "-rpim_pc_gamg_threshold 0.05 -rpim_pc_gamg_aggressive_coarsening 0" \
         "-rpim_pc_gamg_threshold 0.1 -rpim_pc_gamg_aggressive_coarsening 0"; do
  printf '%-70s ' "$o"
  .venv/bin/mpiexec -n 2 .venv/bin/python -m rpim_par "$CASE" --output /tmp/rpim_gamg $o | grep -o 'KSP.*iterations'
done
