#!/usr/bin/env bash
# Pass, multiple and miss index against vibration frequency 10-15 Hz at 4 mm, 3 kPa,
# 15 r/min (the paper's Fig. 9), each point with its 95 % Wilson interval.
set -euo pipefail
vibroseed sweep --command meter --out "${OUT:-out/metering_frequency_study}" \
  --vary "${VARY:-vibration.frequency=10:15:1}" --seeds "${SEEDS:-1}" "$@"
