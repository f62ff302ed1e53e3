#!/usr/bin/env bash
# The indices against vacuum 1-4 kPa at the paper's 10.5 Hz, 4 mm, 15 r/min.
set -euo pipefail
vibroseed sweep --command meter --out "${OUT:-out/metering_vacuum_study}" \
  --vary "${VARY:-suction.vacuum=1000:4000:500}" --seeds "${SEEDS:-1}" "$@"
