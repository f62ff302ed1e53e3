#!/usr/bin/env bash
# A complete design study on the paper's bench (rapeseed, vertical suction disc,
# 4 mm amplitude, 15 r/min):
#   1. calibrate: fit the suction law's uncertain discharge coefficient (a scenario
#      key, never tuned by hand) to the measured hole counts in measured.csv by the
#      binomial likelihood; fitted value with its uncertainty, fit quality, measured
#      against predicted (OUT/calibrate);
#   2. optimize: with the calibrated model, search vibration frequency and vacuum for
#      the largest pass index with at most 5 % misses; best point with its Wilson
#      interval, re-checked with fresh random seeds, response figures and parameter
#      importances (OUT/optimize).
# Every evaluation is a full metering run (250 holes: minutes each), so the whole
# study takes hours on one machine: add --scheduler ADDRESS to use a Dask cluster.
# Interrupted? Run the same command again: finished evaluations are kept (case
# folders, the optuna study in OUT/optimize/study.db) and the study continues.
# Extra arguments (e.g. --set KEY=VALUE, --workers N) are passed to both steps.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
out="${OUT:-out/design_study}"
if [ ! -f "$out/calibrate/fit.json" ]; then
  vibroseed calibrate --data "${DATA:-$here/measured.csv}" \
    --fit "${FIT:-suction.discharge_coefficient=0.3:1.0}" ${CAL_ARGS:-} --out "$out/calibrate" "$@"
fi
# the fitted values, as --set options for the optimisation
fitted=$(python - "$out/calibrate/fit.json" <<'PY'
import json, sys
for key, p in json.load(open(sys.argv[1]))["parameters"].items():
    print(f"--set {key}={p['value']:.6g}")
PY
)
# shellcheck disable=SC2086
vibroseed optimize $fitted --vary "${VARY1:-vibration.frequency=10:15}" --vary "${VARY2:-suction.vacuum=2000:4000}" \
  --objective pass_index --constraint "miss_index<=0.05" --trials "${TRIALS:-30}" --confirm "${CONFIRM:-3}" \
  ${OPT_ARGS:-} --out "$out/optimize" "$@"
