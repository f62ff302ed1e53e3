"""One collision with the engine against the closed forms (restitution, contact time)."""

import pytest

from vibroseed.physics.contact_theory import contact_time, restitution
from vibroseed.runs.collision import measure_collision, measure_spread

from .conftest import PAPER_SS, PAPER_SW, M, R

CASES = [("seed_wall", PAPER_SW, M), ("seed_seed", PAPER_SS, M / 2)]


def _theory(pp, m_eff, clamp):
    """Closed-form (restitution, contact time) of a pair."""
    return restitution(pp[0], pp[1], m_eff, clamp), contact_time(pp[0], pp[1], m_eff, clamp)


@pytest.mark.parametrize("clamp", [False, True])
@pytest.mark.parametrize("pair,pp,m_eff", CASES)
def test_restitution_and_contact_time_at_100_steps(pair, pp, m_eff, clamp):
    e0, t0 = _theory(pp, m_eff, clamp)
    d = measure_spread(pair, pp, R, M, t0 / 100, clamp, phases=16)
    # 0.5 %: the requirement; averaged over where in a step the contact begins,
    # the remaining error is second order (measured ~0.2 % at 100 steps)
    assert d["restitution_mean"] == pytest.approx(e0, rel=5e-3)
    assert d["contact_time_mean"] == pytest.approx(t0, rel=5e-3)


@pytest.mark.parametrize("clamp", [False, True])
@pytest.mark.parametrize("pair,pp,m_eff", CASES)
def test_every_contact_start_within_half_percent_at_400_steps(pair, pp, m_eff, clamp):
    # each single collision (not only the average) converges: the dashpot force jumps at
    # the start (and, unclamped, at the end) of a contact, so one collision's error is
    # first order in dt, ~ zeta*omega0*dt; at 400 steps that is below 0.5 %
    e0, t0 = _theory(pp, m_eff, clamp)
    d = measure_spread(pair, pp, R, M, t0 / 400, clamp, phases=8)
    assert d["restitution_min"] == pytest.approx(e0, rel=5e-3)
    assert d["restitution_max"] == pytest.approx(e0, rel=5e-3)
    assert d["contact_time_max"] == pytest.approx(t0, rel=5e-3)


def test_paper_step_error_is_large_and_reported():
    # at the paper's 10 us (~8 steps per contact) the error is not small: it is reported
    d = measure_spread("seed_wall", PAPER_SW, R, M, 1e-5, False, phases=16)
    e0 = restitution(PAPER_SW[0], PAPER_SW[1], M)
    assert d["restitution_max"] - d["restitution_min"] > 0.05  # a spread of > 10 % of e
    assert abs(d["restitution_mean"] / e0 - 1) > 0.01


def test_bad_pair_name():
    with pytest.raises(ValueError, match="allowed"):
        measure_collision("seed_tray", PAPER_SW, R, M, 1e-6)
