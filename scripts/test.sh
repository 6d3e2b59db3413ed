#!/usr/bin/env bash
# Sets up (scripts/setup.sh), then runs every test: the C++ suite through ctest,
# the Python style checks (ruff) and the Python suite through pytest, the browser tests
# included (required here: a missing browser fails them). Extra arguments go to pytest.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
venv=${QUADBENCH_VENV:-.venv}

cmake -S . -B build/tests -DQUADBENCH_BUILD_TESTS=ON -DQUADBENCH_BUILD_PYTHON=OFF >/dev/null
cmake --build build/tests -j 2
ctest --test-dir build/tests --output-on-failure

"$venv/bin/ruff" check pyquad cli tests benchmarks examples
"$venv/bin/ruff" format --check pyquad cli tests benchmarks examples

# The browser tests (test_report_page.py) fail here, rather than skip, if chromium or
# Playwright is missing: setup.sh installed both.
QUADBENCH_BROWSER_TESTS=required MPLBACKEND=Agg "$venv/bin/pytest" "$@"
