#!/usr/bin/env bash
# Sets up quadbench on a Debian machine: the system packages the build needs
# (only those missing; chromium for the browser tests), a virtual environment, and the
# package with its tests' dependencies (Playwright among them, driving that chromium).
# Re-running it is cheap. QUADBENCH_VENV picks the venv (default .venv).
set -euo pipefail
cd "$(dirname "$0")/.."

sudo_cmd=()
[[ $(id -u) -eq 0 ]] || sudo_cmd=(sudo)

missing=()
# chromium: the browser the report page's tests open it in (tests/python/test_report_page.py)
for pkg in libeigen3-dev libxsimd-dev libgtest-dev cmake g++ chromium; do
  dpkg -s "$pkg" >/dev/null 2>&1 || missing+=("$pkg")
done
python3 -c 'import ensurepip, venv' >/dev/null 2>&1 || missing+=(python3-venv)
python3 - <<'PY' || missing+=(python3-dev)
import os, sysconfig, sys
sys.exit(0 if os.path.exists(os.path.join(sysconfig.get_paths()["include"], "Python.h")) else 1)
PY
if ((${#missing[@]})); then
  echo "setup: installing ${missing[*]}"
  "${sudo_cmd[@]}" apt-get update -qq
  DEBIAN_FRONTEND=noninteractive "${sudo_cmd[@]}" apt-get install -y -qq "${missing[@]}" >/dev/null
fi

venv=${QUADBENCH_VENV:-.venv}
[[ -x $venv/bin/python ]] || python3 -m venv "$venv"
"$venv/bin/python" -m pip install -q --upgrade pip
echo "setup: building and installing quadbench into $venv"
"$venv/bin/python" -m pip install -q ".[test]"
echo "setup: done; run $venv/bin/quadbench --help"
