"""The built-in engine's numbers, against stored results of a fixed small case.

tests/data/engine_regression.npz (made by tests/data/make_engine_regression.py) holds, for a
periodic bed and a walled bed with the clamped law: a bed of 80 seeds the engine settled (the
input), the positions, velocities and spins after 300 steps at 1 thread with the tray vibrating
from t = 0 (the output; the tray launches the bed: every contact loads, slides and opens), and
the case's sensitivity R: the largest change of that output when every initial coordinate is
moved by one ulp. An optimisation that only reorders floating-point operations changes results
by about one ulp per operation per step; each such change is amplified at most as a one-ulp
change of the initial state is, so after N steps they add up to at most N x R. That is the
tolerance. Any change of the physics moves the result by far more, which the last check shows
(the seed-seed stiffness changed by 1e-6 of itself).
"""

import os
from pathlib import Path

import numba
import numpy as np
import pytest

from vibroseed.engine import Engine, SineTray
from vibroseed.runs.bed_setup import engine_params
from vibroseed.scenario import load_scenario

DATA = np.load(Path(__file__).parent / "data" / "engine_regression.npz")
CASES = ("periodic", "walls_clamped")


def _run(case: str, kn_factor: float = 1.0) -> Engine:
    ov = [str(x) for x in DATA[f"{case}/overrides"]]
    s = load_scenario(None, ov)
    p = engine_params(s)
    if kn_factor != 1.0:
        from vibroseed.engine import params as P
        from vibroseed.engine.contact_laws import PAIR_KN

        p[P.SEED_SEED_LAW + PAIR_KN] *= kn_factor
    init = {k: DATA[f"{case}/init_{k}"] for k in ("pos", "vel", "omega", "radius", "mass")}
    eng = Engine(init["pos"], init["vel"], init["radius"], init["mass"], p, init["omega"])
    eng.set_tray(SineTray(s.vibration.amplitude, s.vibration.frequency))
    eng.run(int(DATA[f"{case}/steps"]))
    return eng


@pytest.fixture
def one_thread():
    before = numba.get_num_threads()
    numba.set_num_threads(1)
    yield
    numba.set_num_threads(before)


@pytest.mark.parametrize("case", CASES)
def test_engine_reproduces_stored_results(case, one_thread):
    eng = _run(case)
    n = int(DATA[f"{case}/steps"])
    for k in ("pos", "vel", "omega"):
        tol = n * float(DATA[f"{case}/sensitivity_{k}"])
        diff = float(np.max(np.abs(getattr(eng, k) - DATA[f"{case}/final_{k}"])))
        assert diff <= tol, f"{case}: {k} differs by {diff:.3g} (allowed {tol:.3g} = {n} steps x sensitivity)"


def test_the_tolerance_catches_a_change_of_the_law(one_thread):
    case = "periodic"
    eng = _run(case, kn_factor=1.0 + 1e-6)
    n = int(DATA[f"{case}/steps"])
    diff = float(np.max(np.abs(eng.pos - DATA[f"{case}/final_pos"])))
    assert diff > 10 * n * float(DATA[f"{case}/sensitivity_pos"])


def test_stored_file_says_where_it_came_from():
    for key in ("commit", "vibroseed", "numba", "numpy", "python", "date"):
        assert f"provenance/{key}" in DATA.files, key
    assert str(DATA["provenance/commit"]) != "unknown"


def test_regenerating_compares_and_refuses_to_overwrite_without_force():
    """The generator prints each array's change from the stored file (from its stored initial
    state: within the test's tolerance for this engine) and leaves the file as it was unless
    given --force."""
    import subprocess
    import sys

    script = Path(__file__).parent / "data" / "make_engine_regression.py"
    stored = script.with_name("engine_regression.npz")
    before = stored.read_bytes()
    proc = subprocess.run(
        [sys.executable, str(script)], capture_output=True, text=True, env={**os.environ, "NUMBA_NUM_THREADS": "1"}
    )
    assert proc.returncode == 1, proc.stdout + proc.stderr
    assert "not overwritten" in proc.stderr and "--force" in proc.stderr
    changes = [line for line in proc.stdout.splitlines() if "largest change" in line]
    assert len(changes) == 3 * len(CASES)
    ratios = [float(line.split(" = ")[1].split(" x ")[0]) for line in changes]
    assert max(ratios) <= 1.0, proc.stdout
    assert stored.read_bytes() == before
