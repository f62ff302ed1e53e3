"""Regenerate tests/data/engine_regression.npz (only when the engine's numbers are meant to change).

For each case: a small bed settled by the engine (its positions, velocities and spins are the
stored *input*), then N steps with the tray vibrating from t = 0 at 1 thread; the end state is
the stored *output*. The sensitivity R (largest change of the end state when every initial
coordinate is moved by one ulp, up or down) is stored with it: the test allows N x R, the
accumulated effect of rounding differences of about one ulp per step, each amplified at most
as a one-ulp change of the initial state is.

    NUMBA_NUM_THREADS=1 python tests/data/make_engine_regression.py          # compare only
    NUMBA_NUM_THREADS=1 python tests/data/make_engine_regression.py --force  # and overwrite

It always prints how far this engine's results are from the stored file (from the stored initial
state, in units of the test's tolerance N x R) and whether the newly settled initial state is the
stored one; it writes only with ``--force``, and stores its provenance with the data (the
commit and whether the tree had changes, vibroseed, numba, numpy and Python versions, the date).
"""

import argparse
import platform
import subprocess
import sys
import time
from pathlib import Path

import numba
import numpy as np

import vibroseed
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


STORED = Path(__file__).with_name("engine_regression.npz")


def provenance() -> dict[str, str]:
    """Where the data came from: commit (with ``+changes`` for a dirty tree) and versions."""
    root = Path(__file__).resolve().parents[2]

    def git(*args: str) -> str:
        try:
            return subprocess.run(["git", *args], cwd=root, capture_output=True, text=True, check=True).stdout.strip()
        except (OSError, subprocess.CalledProcessError):
            return "unknown"

    commit = git("rev-parse", "HEAD")
    if git("status", "--porcelain", "--untracked-files=no"):
        commit += "+changes"
    return {
        "commit": commit,
        "vibroseed": vibroseed.__version__,
        "numba": numba.__version__,
        "numpy": np.__version__,
        "python": platform.python_version(),
        "date": time.strftime("%Y-%m-%d %H:%M:%S %Z"),
        "command": " ".join(["python", *sys.argv]),
    }


def report_difference(out: dict) -> float:
    """Print, per case and array, the largest change of this engine's end state from the stored
    one, both from the *stored* initial state (what the test checks), in units of the test's
    tolerance (steps x sensitivity), and whether the newly settled initial state is the stored
    one; returns the largest change in tolerances (inf: no stored file or another case set)."""
    if not STORED.is_file():
        print(f"no stored {STORED.name}: nothing to compare")
        return np.inf
    old = np.load(STORED)
    worst = 0.0
    for name in CASES:
        if f"{name}/overrides" not in old.files:
            print(f"{name}: not in the stored file")
            worst = np.inf
            continue
        init = {k: old[f"{name}/init_{k}"] for k in ("pos", "vel", "omega", "radius", "mass")}
        same_init = all(np.array_equal(init[k], out[f"{name}/init_{k}"]) for k in init)
        print(f"{name}: the settled initial state is {'the stored one' if same_init else 'not the stored one'}")
        steps = int(old[f"{name}/steps"])
        eng = run_case([str(x) for x in old[f"{name}/overrides"]], init, steps)
        for k in ("pos", "vel", "omega"):
            tol = steps * float(old[f"{name}/sensitivity_{k}"])
            diff = float(np.max(np.abs(getattr(eng, k) - old[f"{name}/final_{k}"])))
            worst = max(worst, diff / tol if tol > 0 else (np.inf if diff else 0.0))
            print(
                f"{name}/final_{k} from the stored initial state: largest change {diff:.3g} = "
                f"{diff / tol if tol else 0.0:.3g} x the tolerance {tol:.3g}"
            )
    return worst


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--force", action="store_true", help=f"overwrite {STORED.name}")
    args = parser.parse_args()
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
    report_difference(out)
    if STORED.is_file() and not args.force:
        print(f"{STORED} exists: not overwritten (give --force to replace it)", file=sys.stderr)
        raise SystemExit(1)
    for k, v in provenance().items():
        out[f"provenance/{k}"] = np.array(v)
    np.savez_compressed(STORED, **out)
    print(f"wrote {STORED}")


if __name__ == "__main__":
    main()
