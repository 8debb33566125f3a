#!/usr/bin/env bash
# Installs everything the tests need (idempotent) and runs the whole suite:
# lint (ruff), types (mypy), then pytest. Extra arguments go to pytest.
# pytest runs in DEMDOE_TEST_WORKERS processes (default 2, pytest-xdist), a test module
# whole on one of them (--dist loadfile: module fixtures such as a shared LIGGGHTS run or
# a one-node Slurm are made once), in the order collected (--no-loadscope-reorder: xdist
# would start with the modules of most tests and leave the LIGGGHTS modules of few, long
# tests to the end, one process idle); `-n 0` among the arguments runs it in this process.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$here"
bash scripts/setup.sh --dev
# the MPI build too: tests compare it with the serial one (cached like the serial build)
DEMDOE_LIGGGHTS_MPI=1 bash scripts/build_liggghts.sh
[ -f scripts/services.sh ] && bash scripts/services.sh
# what test_slurm and test_k8s use, installed here so that the suite's time is the tests'
bash scripts/slurm_local.sh install
bash scripts/k8s_tools.sh > /dev/null
venv="${DEMDOE_VENV:-$here/.venv}"
echo "== ruff"; "$venv/bin/ruff" check .
echo "== mypy"; "$venv/bin/mypy"
echo "== dashboard"; DEMDOE_PYTHON="$venv/bin/python" bash scripts/frontend.sh --test
echo "== pytest"
"$venv/bin/python" -m pytest -n "${DEMDOE_TEST_WORKERS:-2}" --dist loadfile --no-loadscope-reorder "$@"
