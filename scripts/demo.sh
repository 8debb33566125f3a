#!/usr/bin/env bash
# Installs demdoe (idempotent, including our LIGGGHTS build) and runs the main job on the
# embedded default, no external services needed:
#  1. the reference stubble-chopper study on its published results: run sheet, analysis with
#     ANOVA, optimum, HTML report (out/reference/);
#  2. a study simulated end to end: every design point of examples/chopper_smoke_study.yaml
#     run in LIGGGHTS at smoke fidelity, then analysed and optimised (out/chopper-smoke/);
#  3. the dashboard left being served: `demdoe up` in the background on a database of its
#     own (out/dashboard/, an admin key to sign in with there); DEMDOE_DEMO_SERVE=0 skips it,
#     `bash scripts/serve_dashboard.sh --stop` stops it.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$here"
bash scripts/setup.sh
venv="${DEMDOE_VENV:-$here/.venv}"
out="${DEMDOE_DEMO_OUT:-$here/out/reference}"
mkdir -p "$out"
"$venv/bin/demdoe" design examples/reference_study.yaml --out "$out/runsheet.csv"
"$venv/bin/demdoe" optimize examples/reference_study.yaml \
  --results examples/reference_bbd_results.csv --report "$out/report.html"
"$venv/bin/demdoe" optimize examples/reference_study.yaml \
  --results examples/reference_bbd_results.csv --json > "$out/optimum.json"
"$venv/bin/demdoe" run examples/chopper_smoke_study.yaml --jobs "$(nproc)" \
  --out "$here/out/chopper-smoke" > "$here/out/chopper-smoke.txt"
echo "demo: published-data study in $out (runsheet.csv, report.html, optimum.json)"
echo "demo: simulated study in $here/out/chopper-smoke (results.csv, analysis.json, report.html, runs/)"
if [ "${DEMDOE_DEMO_SERVE:-1}" != 0 ]; then
  bash scripts/serve_dashboard.sh
fi
