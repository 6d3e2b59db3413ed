#!/usr/bin/env bash
# Runs (or resumes, or extends) the committed leagues and regenerates what is made of them:
# docs/league/data/<protocol>.sqlite, the reports in docs/league/<protocol>/ and the shipped
# median-seed gains in pyquad/data/league_gains/<protocol>/ (`--tuned <protocol>`; the
# paper protocol's as paper-league). Run it
# whenever the numerics change (delete the databases first: a league never mixes engines)
# or when a law joins (it is tuned and judged, the others are kept). Protocols default to
# paper and realistic; name others as arguments (e.g. agile). Uses .venv by default.
set -euo pipefail
cd "$(dirname "$0")/.."
venv=${QUADBENCH_VENV:-.venv}
protocols=("$@")
[ ${#protocols[@]} -eq 0 ] && protocols=(paper realistic)
for p in "${protocols[@]}"; do
  db="docs/league/data/$p.sqlite"
  "$venv/bin/quadbench" league --protocol "$p" --db "$db" --workers "${QUADBENCH_WORKERS:-2}"
  "$venv/bin/quadbench" league report --db "$db" --out "docs/league/$p"
  # the set's name is the protocol's, but for paper's: "paper" is the shipped tuned gains
  set=$p; [ "$p" = paper ] && set=paper-league
  rm -rf "pyquad/data/league_gains/$set"
  "$venv/bin/quadbench" league export --db "$db" --out "pyquad/data/league_gains/$set"
done
