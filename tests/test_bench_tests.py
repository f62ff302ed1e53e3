"""The bench calibration tests in the DEM (issue 23, item 5): drop, slide, and the repose angle
against rolling friction.

Analytic tier: the drop test's rebound restitution is the contact's own (theory) at a fine
step, for the linear law and for Hertz–Mindlin; a seed that cannot turn slides at atan(mu)
(the lag of the tilt at 1 deg/s and the 1 mm/s detection: under 0.2 deg). Invariant: the
heap's angle rises with rolling friction.
"""

import json
import math

import numpy as np
import pytest
from typer.testing import CliRunner

from vibroseed.cli import app
from vibroseed.runs.bench_tests import FLIGHT_MARGIN_STEPS, DropRun, free_flight_steps, run_drop
from vibroseed.runs.repose import run_repose
from vibroseed.scenario import GRAVITY, load_scenario

RAPESEED = ['seed.preset="rapeseed"']


@pytest.mark.parametrize("base", [[], RAPESEED], ids=["linear", "hertz_mindlin"])
def test_drop_test_rebound_gives_the_contacts_restitution_at_a_fine_step(base):
    """e = sqrt(h1/h0) of the first rebound against the pair's restitution (vibroseed contact) at
    dt = 1 us: within 1e-3 (gravity during the 80-130 us contact and the apex's step)."""
    s = load_scenario(None, [*base, "run.timestep=1e-6"])
    sm = run_drop(s).summary
    assert sm["drop_restitution"] == pytest.approx(sm["contact_restitution"], abs=1e-3)
    assert sm["impact_speed"] == pytest.approx(math.sqrt(2 * 9.80665 * 0.1), rel=1e-3)


def test_free_flight_jumps_stop_short_of_the_contact_and_the_apex():
    """The drop test's jump (``free_flight_steps``) in the engine: falling from rest, the seed is
    still clear of the plate after the jump and touches within the margin's steps after it;
    rising from the plate, it is still rising after the jump and turns within the margin."""
    s = load_scenario(None, ["run.timestep=1e-5"])
    run = DropRun(s)
    eng = run.prepare(None)
    dt, r = eng.dt, run.r
    k = free_flight_steps(eng.pos[0, 2] - r, 0.0, dt, rising=False)
    assert k == int(math.sqrt(2.0 * run.h0 / GRAVITY) / dt) - FLIGHT_MARGIN_STEPS
    eng.run(k)
    assert eng.pos[0, 2] - r > 0.0
    eng.run(FLIGHT_MARGIN_STEPS + 1)
    assert eng.pos[0, 2] - r < 0.0
    eng = DropRun(s).prepare(None)  # a new seed, at the plate's surface, thrown up at the impact speed
    eng.pos[0, 2] = r
    eng.vel[0, 2] = math.sqrt(2.0 * GRAVITY * run.h0)
    k = free_flight_steps(0.0, eng.vel[0, 2], dt, rising=True)
    eng.run(k)
    assert eng.vel[0, 2] > 0.0
    eng.run(FLIGHT_MARGIN_STEPS + 1)
    assert eng.vel[0, 2] <= 0.0
    assert free_flight_steps(0.0, 0.0, dt, rising=False) == 0  # at the event: no jump


@pytest.mark.parametrize("base", [[], RAPESEED], ids=["linear", "hertz_mindlin"])
def test_slide_test_angle_is_the_friction_angle(base, tmp_path):
    res = CliRunner().invoke(app, ["slide", "--out", str(tmp_path), *sum((["--set", x] for x in base), [])])
    assert res.exit_code == 0, res.output
    sm = json.loads((tmp_path / "summary.json").read_text())
    assert sm["slide_angle_deg"] == pytest.approx(sm["friction_angle_deg"], abs=0.2)
    assert sm["slide_angle_deg"] >= sm["friction_angle_deg"]  # it holds below, slides just above
    assert (tmp_path / "track.csv").is_file()


def test_repose_angle_rises_with_rolling_friction():
    """The rapeseed preset's heap (1000 seeds) without rolling resistance and with mu_r = 0.3
    (EDEM's constant torque, seed-seed and seed-wall). 1000 seeds, not fewer: a heap of 400 gave
    19.6 +- 2.5 and 24.0 +- 2.0 deg, a rise of 1.4 standard errors (one rounding-level change of
    the rolling code moved it across 3); 1000 give 19.4 +- 1.0 and 28.2 +- 0.9 deg (session 17)."""
    heap = [*RAPESEED, "bed.seeds=1000", "run.settle_energy_ratio=1e-3"]
    angles = {}
    for mu_r in (0.0, 0.3):
        rolling = [f"contact.{p}.rolling_friction={mu_r}" for p in ("seed_seed", "seed_wall")]
        angles[mu_r] = run_repose(load_scenario(None, [*heap, *rolling])).summary
    low, high = angles[0.0], angles[0.3]
    se = np.hypot(low["repose_angle_se_deg"], high["repose_angle_se_deg"])
    assert high["repose_angle_deg"] > low["repose_angle_deg"] + 3 * se, (low, high)
