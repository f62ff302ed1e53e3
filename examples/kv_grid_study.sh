#!/usr/bin/env bash
# A frequency x amplitude grid: every metric against frequency (one line per amplitude)
# and against Kv, which shows whether Kv alone decides the bed's state.
set -euo pipefail
vibroseed sweep --out "${OUT:-out/kv_grid_study}" \
  --vary "${VARY:-vibration.frequency=10:15:1}" --vary "${VARY2:-vibration.amplitude=0.003,0.004,0.005}" \
  --seeds "${SEEDS:-2}" --set bed.seeds=1000 --set run.transient=auto "$@"
