"""The validation tier, run in CI (marker ``validation``, about 4 minutes on 2 cores): the whole
bed against theory and against LAMMPS, and one seed against its closed-form periodic orbit.

- one seed on the vibrating floor settles into the period-1 orbit of the impact oscillator
  (closed form, DESIGN §1.5);
- the tray-1k bed at the paper's point leaves the tray near where a completely inelastic bed
  would (sin(phi) = 1/Kv, velocity A w cos(phi));
- the tray-1k bed in vibroseed and in LAMMPS (the paper's protocol, three random seeds): G0,
  H0 and h_s agree within the seed-to-seed spread.
"""

import math
import shutil

import numba
import numpy as np
import pytest

from vibroseed.engine import Engine, SineTray
from vibroseed.engine.events import EV_START, EV_V_OUT
from vibroseed.physics.contact_theory import damping_from_restitution

from .conftest import M, R, make_params

pytestmark = pytest.mark.validation


def test_single_seed_period_one_orbit_at_kv_1_3():
    g, A, kv, e = 9.81, 4e-3, 1.3, 0.5
    omega = math.sqrt(kv * g / A)
    f = omega / (2 * math.pi)
    T = 1 / f  # the period-1 orbit is stable for 1.047 < Kv < 1.527 at e = 0.5
    kn = 30000.0
    cn = damping_from_restitution(e, kn, M)
    dt = 1e-6  # ~83 steps per contact: e within 0.1 % (test_collisions)
    delta = math.degrees(math.acos(math.pi * (1 - e) / (kv * (1 + e))))
    # from rest the seed falls into the coexisting chattering/sticking motion; start it
    # instead off the orbit (10 deg late, 10 % too fast) and check that it settles onto it
    t0 = math.radians(delta + 10.0) / omega
    z0 = A * math.sin(omega * t0) + R + 1e-7
    eng = Engine(
        np.array([[0.01, 0.01, z0]]),
        np.array([[0.0, 0.0, 1.1 * g * T / 2]]),
        np.array([R]),
        np.array([M]),
        make_params(dt=dt, gravity=g, seed_wall=(kn, cn, 0.0, 0.0, 0.0)),
    )
    eng.set_tray(SineTray(A, f))
    eng.step_count = round(t0 / dt)
    # every floor contact logged by the compiled loop: its first step and the take-off velocity
    before = numba.get_num_threads()
    numba.set_num_threads(1)  # one seed: a second thread only adds the launches' cost
    try:
        log = eng.run_logging_tray_contacts(int(80 * T / dt))
    finally:
        numba.set_num_threads(before)
    impacts, takeoff_v = log[:, EV_START] * dt, log[:, EV_V_OUT]
    # closed form (DESIGN §1.5, mu = 0): cos(delta) = pi (1 - e) / (Kv (1 + e)), v = g T / 2;
    # 80 periods: started off the orbit, the seed approaches it slowly, oscillating (measured:
    # its period within 1.3 % after 30 periods, 0.3 % after 50, 3e-4 after 70)
    last = impacts[-10:]
    phases = np.degrees((2 * math.pi * f * last) % (2 * math.pi))
    assert np.allclose(np.diff(last), T, rtol=2e-3)  # one impact per period
    # tolerances: a contact lasts 83 us = 0.27 deg of phase (the phase is read at touch-down,
    # the take-off comes a contact later), and e at 1 us is within 0.1 % of the closed form
    assert phases == pytest.approx(delta, abs=1.0)
    assert takeoff_v[-10:] == pytest.approx(g * T / 2, rel=1e-2)


def test_bed_takes_off_near_the_inelastic_bed_phase():
    # tray-1k at the paper's point, Kv 1.775: a completely inelastic bed leaves the tray
    # where sin(phi) = 1/Kv (34.3 deg) with the tray's velocity A w cos(phi). The real bed
    # is slightly elastic and compressible and "leaves" when the floor force falls below
    # 0.1 of its weight, a little before the last seed lifts off: 5 deg and 10 % bound that.
    from vibroseed.runs.simulate import run_simulation
    from vibroseed.scenario import load_scenario

    sm = run_simulation(load_scenario(None, ["bed.seeds=1000", "run.sample=1.0"])).summary
    assert sm["inelastic_takeoff_phase_deg"] == pytest.approx(math.degrees(math.asin(1 / sm["kv"])), rel=1e-12)
    assert sm["bed_takeoff_phase_deg"] == pytest.approx(sm["inelastic_takeoff_phase_deg"], abs=5.0)
    assert sm["bed_takeoff_velocity"] == pytest.approx(sm["inelastic_takeoff_velocity"], rel=0.1)


def test_bed_in_vibroseed_and_in_lammps_agree_within_the_seeds_spread(tmp_path):
    """The paper's protocol (0.8 s transient, 2 s sampled) on tray-1k, random seeds 1-3, both
    codes on 2 threads / ranks. Two earlier runs of this comparison (docs/decisions.md) found
    every difference of the means within 0.71 spreads (spread: both codes' standard deviations
    over the seeds combined); 2 spreads leaves room for three seeds' rough estimate of it, and
    is about 1 % of G0 (0.04 mm), so a change of the physics of a per cent fails it."""
    if not (shutil.which("lmp") or shutil.which("lmp_serial") or shutil.which("lmp_mpi")):
        pytest.skip("LAMMPS is not installed (.ci/run installs Debian's lammps)")
    from vibroseed.studies.lammps_compare import compare_beds, compare_table

    rows = {r["key"]: r for r in compare_table(compare_beds(3, 0.8, 2.0, tmp_path))}
    for key in ("G0", "H0", "h_s"):
        r = rows[key]
        assert r["vibroseed"]["n"] == r["lammps"]["n"] == 3, key
        # a floor under the spread: three equal values would give 0 (1e-3 of the value)
        spread = max(r["spread"], 1e-3 * abs(r["vibroseed"]["mean"]))
        assert abs(r["difference"]) < 2.0 * spread, (key, r)
    assert abs(rows["transient_periods"]["difference"]) <= 1  # 3 periods in every earlier run of both
