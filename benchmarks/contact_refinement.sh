#!/bin/bash
# Node refinement of the finite-strain punch with side-wall contact
# (cases/indentation_neohookean_contact.toml): the quadtree's spacing at the punch edge
# h0 and its growth slope halved together (about 4x the nodes per level), the whole
# 10 mm loading on 2 ranks.  Prints nodes, the force at 10 mm (bonded face + contact's
# axial share), Newton and linear iterations, cut-backs (steps beyond 40) and the wall time.
#   bash benchmarks/contact_refinement.sh ["0.5 0.1" "0.25 0.05" "0.125 0.025"]
set -e
cd "$(dirname "$0")/.."
levels=("$@")
[ ${#levels[@]} -eq 0 ] && levels=("0.5 0.1" "0.25 0.05" "0.125 0.025")
tmp=$(mktemp -d)
for level in "${levels[@]}"; do
  read -r h0 slope <<< "$level"
  sed -e "s/^h0 = 0.25 /h0 = $h0 /" -e "s/^slope = 0.05 /slope = $slope /" \
      cases/indentation_neohookean_contact.toml > "$tmp/case.toml"
  s=$(date +%s.%N)
  mpiexec -n 2 .venv/bin/python -m rpim_par "$tmp/case.toml" --output "$tmp/o" --quiet
  e=$(date +%s.%N)
  .venv/bin/python - "$tmp/o/indentation_neohookean_contact.h5" "$h0" "$slope" "$(echo "$e - $s" | bc)" <<'PY'
import sys
import h5py
import numpy as np
f = h5py.File(sys.argv[1], "r")
st, a = f["steps"], f["results"].attrs
force = -st["reaction_contact"][-1, 1] - st["contact_axial_force"][-1]
print(f"h0 {sys.argv[2]} slope {sys.argv[3]}: {int(a['n_nodes'])} nodes, force at 10 mm {force:.5f} N, "
      f"Newton {int(np.sum(st['newton_iterations']))}, linear {int(a['iterations'])}, "
      f"steps {len(st['newton_iterations'])}, {float(sys.argv[4]):.0f} s")
PY
  rm -rf "$tmp/o"
done
rm -rf "$tmp"
