#!/usr/bin/env bash
# Regenerates every committed result from the shipped gains: Tables 3 and 4 and the
# Monte Carlo study (pyquad/data/results) and the regression reference runs
# (tests/python/data/reference_runs.npz). Run it whenever the numerics change, then
# update docs/results.md from the tables. Uses the installed package (.venv by default).
set -euo pipefail
cd "$(dirname "$0")/.."
venv=${QUADBENCH_VENV:-.venv}
out=pyquad/data/results
"$venv/bin/quadbench" nominal    --out "$out" --no-figures
"$venv/bin/quadbench" robustness --out "$out" --no-figures
"$venv/bin/quadbench" montecarlo --out "$out" --no-figures
"$venv/bin/python" tests/python/test_regression.py --regenerate
"$venv/bin/python" -P - <<'PY'
from pyquad.gains_sets import load_gains_set
from pyquad.render.tables import write_table
from pyquad.studies.across import across_scenarios, across_table

table = across_table(across_scenarios(load_gains_set()))
for path in write_table(table, "pyquad/data/results/scenarios"):
    print(f"wrote {path}")
PY
