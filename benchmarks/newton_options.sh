#!/bin/bash
# Newton settings for finite strain, side by side in one run: SNES line search and the
# KSP rtol of each Newton step, on the first 0.5 mm step of
# cases/indentation_neohookean.toml (3,125 nodes, mixed u-p, one rank), the hardest step
# (from the undeformed state, the punch edge singular).  Prints the wall time, the
# Newton iterations and the punch force (which must not change).
#   bash benchmarks/newton_options.sh [CASE]
# Measured 2026-12-14 (s, Newton iterations): bt 60.1 / 9, basic 52.3 / 8, l2 43.4 / 7,
# bt + ksp_rtol 1e-5 30.2 / 9, basic + 1e-5 26.5 / 8 (ksp rtol 1e-10 otherwise); the
# force -4.313655e-02 N in every run.
set -e
cd "$(dirname "$0")/.."
case=${1:-cases/indentation_neohookean.toml}
tmp=$(mktemp -d)
sed -e 's/^uy = -10.0/uy = -0.5/' -e 's/^steps = 20 .*/steps = 1\nmax_cutbacks = 0/' "$case" > "$tmp/one.toml"
for opts in "-rpim_snes_linesearch_type bt -rpim_ksp_rtol 1e-10" "-rpim_snes_linesearch_type basic -rpim_ksp_rtol 1e-10" \
            "-rpim_snes_linesearch_type l2 -rpim_ksp_rtol 1e-10" "-rpim_snes_linesearch_type bt -rpim_ksp_rtol 1e-5" \
            "-rpim_snes_linesearch_type l2 -rpim_ksp_rtol 1e-5" "-rpim_snes_linesearch_type l2 -rpim_ksp_rtol 1e-3"; do
  s=$(date +%s.%N)
  out=$(.venv/bin/python -m rpim_par "$tmp/one.toml" --output "$tmp/o" $opts 2>&1 | grep -E "step 1|error|contact " | tr '\n' ' ')
  e=$(date +%s.%N)
  printf '%-55s %6.1f s  %s\n' "$opts" "$(echo "$e - $s" | bc)" "$out"
done
rm -rf "$tmp"
