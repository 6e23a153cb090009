#!/usr/bin/env bash
# Time per stage, KSP iterations and peak memory of the cantilever at 697 and
# 100,647 nodes on 2 ranks (run by hand after `make setup`; about 3 minutes).
#   bash benchmarks/stage_times.sh
set -eu
for case in cases/cantilever.toml cases/cantilever_100k.toml; do
  echo "=== $case"
  /usr/bin/time -f "wall %e s, peak RSS of the largest process %M kB" \
    .venv/bin/mpiexec -n 2 .venv/bin/python -m rpim_par "$case" --output /tmp/rpim_bench
done
