#!/usr/bin/env bash
# The indices against plate speed 5-30 r/min at 10.5 Hz, 4 mm, 3 kPa.
set -euo pipefail
vibroseed sweep --command meter --out "${OUT:-out/metering_speed_study}" \
  --vary "${VARY:-suction.plate_speed=5,10,15,20,30}" --seeds "${SEEDS:-1}" "$@"
