"""Regenerate tests/data/engine_regression.npz (only when the engine's numbers are meant to change).

For each case: a small bed settled by the engine (its positions, velocities and spins are the
stored *input*), then N steps with the tray vibrating from t = 0 at 1 thread; the end state is
the stored *output*. The sensitivity R (largest change of the end state when every initial
coordinate is moved by one ulp, up or down) is stored with it: the test allows N x R, the
accumulated effect of rounding differences of about one ulp per step, each amplified at most
as a one-ulp change of the initial state is.

    NUMBA_NUM_THREADS=1 python tests/data/make_engine_regression.py
"""

from pathlib import Path

import numba
import numpy as np

from vibroseed.engine import Engine, SineTray
from vibroseed.runs.bed_setup import build_bed, engine_params, settle
from vibroseed.scenario import load_scenario

CASES = {
    "periodic": ["bed.seeds=80", "tray.length=0.012", "tray.width=0.012"],
    "walls_clamped": [
        "bed.seeds=80",
        "tray.length=0.012",
        "tray.width=0.012",
        'tray.sides="walls"',
        "contact.clamp_normal_force=true",
    ],
}
STEPS = 300


def run_case(overrides, init, steps):
    s = load_scenario(None, list(overrides))
    eng = Engine(init["pos"], init["vel"], init["radius"], init["mass"], engine_params(s), init["omega"])
    eng.set_tray(SineTray(s.vibration.amplitude, s.vibration.frequency))
    eng.run(steps)
    return eng


def main() -> None:
    numba.set_num_threads(1)
    out = {}
    for name, ov in CASES.items():
        s = load_scenario(None, ov)
        e0 = build_bed(s)
        settle(e0, s)
        init = {k: getattr(e0, k).copy() for k in ("pos", "vel", "omega", "radius", "mass")}
        ref = run_case(ov, init, STEPS)
        sens = {"pos": 0.0, "vel": 0.0, "omega": 0.0}
        for direction in (np.inf, -np.inf):
            pert = dict(init, pos=np.nextafter(init["pos"], direction))
            e = run_case(ov, pert, STEPS)
            for k in sens:
                sens[k] = max(sens[k], float(np.max(np.abs(getattr(e, k) - getattr(ref, k)))))
        out[f"{name}/overrides"] = np.array(ov)
        out[f"{name}/steps"] = np.array(STEPS)
        for k, v in init.items():
            out[f"{name}/init_{k}"] = v
        for k in sens:
            out[f"{name}/final_{k}"] = getattr(ref, k).copy()
            out[f"{name}/sensitivity_{k}"] = np.array(sens[k])
        print(name, "contacts at start", len(e0.contact_pairs()), "sensitivity", sens)
    np.savez_compressed(Path(__file__).with_name("engine_regression.npz"), **out)


if __name__ == "__main__":
    main()
