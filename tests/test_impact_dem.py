"""The DEM column of the single-seed analysis against the closed form, and the
simulated thresholds against theirs."""

import math

import numpy as np
import pytest

from vibroseed.physics import impact_oscillator as I
from vibroseed.physics.contact_theory import contact_time, damping_from_restitution
from vibroseed.runs.single_seed import dem_orbit, step_noise
from vibroseed.scenario import load_scenario
from vibroseed.studies.impact_study import keeps_bouncing, threshold_by_simulation

F = 10.5


def _tolerances(s, kv, e, mu, orbit, keep):
    """Bounds on DEM - closed form that the soft contact explains.

    velocity: the takeoff comes one contact time t_c after the touch-down, so the
    flight is shorter by t_c: |dv| / v <~ t_c / T (bound 2 t_c / T), plus three
    standard errors of the median of ``keep`` impacts.
    phase: the hard impact is instantaneous, the soft one is read at touch-down and
    lasts t_c: omega t_c, plus three standard errors.
    """
    m_eff = s.seed_mass / (1 + mu)
    kn = s.pair_parameters("seed_wall")[0]
    tc = contact_time(kn, damping_from_restitution(e, kn, m_eff), m_eff)
    T = 1 / F
    v_tol = 2 * tc / T * I.takeoff_velocity(F) + 3 * orbit.v_spread / math.sqrt(keep)
    ph_tol = math.degrees(2 * math.pi * F * tc) + 3 * orbit.phase_spread_deg / math.sqrt(keep)
    return v_tol, ph_tol


# Each case lies inside the period-1 window (I.threshold_kv, I.flip_kv): 1.05-1.53 for mu = 0,
# 1.47-1.91 for mu = 0.1. Near the flip the orbit's multiplier approaches -1, so the step's
# impact-to-impact noise is amplified into alternating takeoffs and the lag-1 test can read
# '2' (Kv = 1.8, at 94 % of the flip, did for some rounding sequences): the mu = 0.1 case sits
# mid-window instead.
@pytest.mark.parametrize("kv, e, mu", [(1.3, 0.5, 0.0), (1.69, 0.5, 0.1)])
def test_dem_period_one_against_closed_form(kv, e, mu):
    # a fine step (1 us, ~80 steps per contact): the step's own restitution noise
    # (2 zeta omega_0 dt ~ 1.7 %) bounds the impact-to-impact spread
    s = load_scenario(None, ["run.timestep=1e-6"])
    keep = 16
    o = dem_orbit(s, kv, F, e, mu, periods=45, keep=keep)
    assert o.label == "1"
    v_tol, ph_tol = _tolerances(s, kv, e, mu, o, keep)
    assert o.v_spread < 2 * step_noise(s, e, mu) * I.takeoff_velocity(F)
    assert o.v_after == pytest.approx(I.takeoff_velocity(F), abs=v_tol)
    assert o.phase_deg == pytest.approx(math.degrees(I.impact_phase(kv, e, mu)), abs=ph_tol)


def test_dem_sticks_below_the_threshold():
    s = load_scenario(None, [])
    o = dem_orbit(s, 0.8 * I.threshold_kv(0.5), F, 0.5, periods=30)
    assert o.label == "sticking"


def test_event_thresholds_match_closed_form():
    # bisection resolution 0.8 * 2^-7 of the threshold ~ 0.63 %
    for e, mu in [(0.3, 0.0), (0.5, 0.0), (0.8, 0.0), (0.5, 0.2), (0.3, 0.2)]:
        th = threshold_by_simulation("event", e, mu, F)
        assert th == pytest.approx(I.threshold_kv(e, mu), rel=0.0063)


def test_keeps_bouncing():
    T = 1 / F
    assert keeps_bouncing(np.arange(12) * T, F)
    assert not keeps_bouncing(np.arange(12) * 0.3 * T, F)  # chattering
    assert not keeps_bouncing(np.arange(3) * T, F)  # too few impacts
    assert not keeps_bouncing(np.r_[np.arange(11) * T, np.inf], F)  # stuck at the end


def test_dem_rejects_bad_restitution():
    s = load_scenario(None, [])
    with pytest.raises(ValueError, match="restitution"):
        dem_orbit(s, 1.3, F, 1.0)
