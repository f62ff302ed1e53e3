#!/usr/bin/env bash
# The example device: make its meshes, shake the bed (simulate), meter seeds (meter), draw it.
#   OUT=out/suction_drum bash examples/suction_drum/run.sh [--set KEY=VALUE ...]
# The scenario and its meshes are written into OUT beside the results. EVERY: the meter run keeps
# a trajectory frame every EVERY checks (one check: 1 degree of the drum's turn).
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
out="${OUT:-out/suction_drum}"
mkdir -p "$out"
cp "$here/device.toml" "$out/device.toml"
python "$here/make_meshes.py" --out "$out"
vibroseed simulate "$out/device.toml" --out "$out/simulate" "$@"
vibroseed meter "$out/device.toml" --out "$out/meter" --trajectory-every "${EVERY:-10}" "$@"
python "$here/draw_device.py" "$out/meter" --out "$out/device.png"
