#!/usr/bin/env bash
# Re-tunes the shipped gains (pyquad/data/tuned_gains) at the paper's budget, the way
# they were made: FPA-GA, population 80 x 1000 iterations, seed 0, nominal, 2 workers.
# Run it when the engine's numerics change, then scripts/regenerate_results.sh.
# Resumable: a killed run continues from its checkpoint in build/retune.
# Usage: scripts/retune_shipped.sh [CTRL ...]   (default: every registered law)
set -euo pipefail
cd "$(dirname "$0")/.."
venv=${QUADBENCH_VENV:-.venv}
out=build/retune
ctrls=("$@")
((${#ctrls[@]})) || mapfile -t ctrls < <("$venv/bin/python" -P -c "import pyquad; print(*pyquad.CONTROLLERS, sep=chr(10))")
for c in "${ctrls[@]}"; do
  resume=()
  [[ -f $out/$c/checkpoint.json ]] && resume=(--resume)
  if [[ ! -f $out/$c/gains.json ]]; then
    "$venv/bin/quadbench" tune --ctrl "$c" --scenario nominal --optimizer fpa-ga \
      --population 80 --iterations 1000 --seed 0 --workers 2 --out "$out" "${resume[@]}"
  fi
  "$venv/bin/python" -P - "$out/$c/gains.json" "pyquad/data/tuned_gains/$c.json" <<'PY'
import json, sys
doc = json.load(open(sys.argv[1]))
doc = {k: v for k, v in doc.items() if v is not None}  # the shipped files leave out "none"
with open(sys.argv[2], "w") as f:
    json.dump(doc, f, indent=2)
    f.write("\n")
print(f"shipped {sys.argv[2]}: ITSE {doc['itse']:.6g}, {doc['wall_time']:.1f} s")
PY
done
