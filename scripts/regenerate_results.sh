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
from pyquad.engine import SCENARIOS
from pyquad.gains_sets import load_gains_set
from pyquad.render.tables import write_table
from pyquad.studies.across import across_scenarios, across_table

# The league's flights on the airframe (realistic-* from rest, agile-*) are judged in
# docs/league.md; the table keeps the scenarios of docs/results.md.
shown = [s for s in SCENARIOS if not s.startswith(("agile-", "realistic-")) or s == "realistic-tw25"]
table = across_table(across_scenarios(load_gains_set(), shown))
for path in write_table(table, "pyquad/data/results/scenarios"):
    print(f"wrote {path}")
PY
