#!/usr/bin/env bash
# The same metrics against layer thickness: seeds on one 56 mm x 56 mm patch
# (1600 is the default bed, h_s ~ 3.8), at the paper's 10.5 Hz, 4 mm.
set -euo pipefail
vibroseed sweep --out "${OUT:-out/layer_study}" \
  --vary "${VARY:-bed.seeds=400:2400:400}" --seeds "${SEEDS:-3}" --set run.transient=auto "$@"
