#!/usr/bin/env bash
# The same metrics against vibration amplitude 2-6 mm at 10.5 Hz (Kv 0.89-2.66).
set -euo pipefail
vibroseed sweep --out "${OUT:-out/amplitude_study}" \
  --vary "${VARY:-vibration.amplitude=0.002:0.006:0.0005}" --seeds "${SEEDS:-3}" \
  --set bed.seeds=1000 --set run.transient=auto "$@"
