"""Closed-form contact theory: the paper's parameters and the inverse relations."""

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from vibroseed.physics import contact_theory as C
from vibroseed.scenario import Scenario

from .conftest import M


def test_paper_damping_follows_from_e_half_with_whole_seed_mass():
    # all four of the paper's damping values are c = 2 zeta sqrt(k m) with e = 0.5, M = m;
    # the paper prints 4 significant digits, so agreement to 0.05 % is all it can give
    for k, c in ((15000, 0.236), (10000, 0.1927), (30000, 0.3338), (20000, 0.2725)):
        assert C.damping_from_restitution(0.5, k, M) == pytest.approx(c, rel=5e-4)


def test_paper_seed_seed_really_has_e_037():
    reports = {r.pair: r for r in Scenario().contact_reports()}
    ss, sw = reports["seed_seed"], reports["seed_wall"]
    assert ss.effective_mass == pytest.approx(M / 2)
    assert ss.restitution == pytest.approx(0.366, abs=1e-3)
    assert ss.restitution_whole_seed_mass == pytest.approx(0.5, abs=1e-3)
    assert sw.restitution == pytest.approx(0.5, abs=1e-3)
    assert any("m/2" in w for w in ss.warnings)
    # the paper's step resolves a contact in about 8 steps: warned
    assert 8 < sw.steps_per_contact < 9
    assert any("steps" in w for w in sw.warnings)


def test_clamped_restitution_for_paper_wall_values():
    # DESIGN §1.2: 0.50 unclamped, about 0.55 clamped
    e = C.restitution(30000, 0.3338, M, clamped=True)
    assert 0.545 < e < 0.555


def test_clamped_equals_unclamped_without_damping():
    assert C.restitution(1e4, 0.0, M, True) == pytest.approx(1.0)
    assert C.contact_time(1e4, 0.0, M, True) == pytest.approx(math.pi / math.sqrt(1e4 / M))


@settings(max_examples=60, deadline=None)
@given(e=st.floats(0.05, 0.99), k=st.floats(1e3, 1e6), clamped=st.booleans())
def test_damping_restitution_roundtrip(e, k, clamped):
    if clamped and e < math.exp(-2) + 1e-6:
        with pytest.raises(C.ContactError, match="exp"):
            C.damping_from_restitution(e, k, M, clamped)
        return
    c = C.damping_from_restitution(e, k, M, clamped)
    assert C.restitution(k, c, M, clamped) == pytest.approx(e, rel=1e-9)


def test_overdamped_is_refused():
    with pytest.raises(C.ContactError, match="overdamped"):
        C.restitution(1e4, 2 * math.sqrt(1e4 * M) * 1.01, M)


def test_critical_timestep_undamped():
    assert C.critical_timestep(1e4, 0.0, M) == pytest.approx(2 / math.sqrt(1e4 / M))
