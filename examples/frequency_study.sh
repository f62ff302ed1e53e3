#!/usr/bin/env bash
# G0, H0 and their harmonics, the transient from rest (Figs. 7-8), the periods to the
# periodic state, the bed's takeoff/landing phase and takeoff velocity and its regime,
# against vibration frequency 10-15 Hz at 4 mm (the paper's range) and so against Kv.
# tray-1k (1000 seeds, periodic 56 mm x 56 mm), three random seeds per point.
# Extra arguments are passed on (e.g. --scheduler ADDRESS, --set key=value).
set -euo pipefail
vibroseed sweep --out "${OUT:-out/frequency_study}" \
  --vary "${VARY:-vibration.frequency=10:15:0.5}" --seeds "${SEEDS:-3}" \
  --set bed.seeds=1000 --set run.transient=auto "$@"
