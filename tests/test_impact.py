"""Single seed on the vibrating tray: closed forms and the exact event-driven map."""
import math
import time

import numpy as np
import pytest

from vibroseed import impact as I

F = 10.5


def test_threshold_and_flip_closed_forms():
    assert I.threshold_kv(1.0) == pytest.approx(0.0)  # elastic seed: any Kv
    assert I.threshold_kv(0.5) == pytest.approx(math.pi / 3)
    # the flip lies above the existence threshold, and both fall as e rises (paper Fig. 5)
    es = np.linspace(0.1, 0.9, 9)
    th = [I.threshold_kv(e) for e in es]
    assert np.all(np.diff(th) < 0)
    assert all(I.flip_kv(e) > I.threshold_kv(e) for e in es)
    # linear in the mass ratio (paper Fig. 6): equal steps
    mus = np.linspace(0, 0.5, 6)
    assert np.allclose(np.diff([I.threshold_kv(0.5, mu) for mu in mus]), 2 * math.pi * 0.1 / 1.5)
    # a finite tray acts as a heavy one with e_eff: same threshold
    ee = I.effective_restitution(0.5, 0.2)
    assert I.threshold_kv(0.5, 0.2) == pytest.approx(I.threshold_kv(ee))


def test_impact_phase_limits():
    e = 0.5
    assert I.impact_phase(I.threshold_kv(e), e) == pytest.approx(0.0, abs=1e-6)  # delta = 0 at onset
    assert math.isnan(I.impact_phase(0.9 * I.threshold_kv(e), e))
    assert I.impact_phase(1e6, e) == pytest.approx(math.pi / 2, abs=1e-5)  # -> 90 deg (paper Fig. 4)
    assert I.inelastic_takeoff_phase(2.0) == pytest.approx(math.pi / 6)


@pytest.mark.parametrize("kv", [1.15, 1.3, 1.45])
def test_event_map_matches_closed_form_in_period_one_window(kv):
    label, v, ph, _ = I.event_orbit(kv, F, 0.5)
    assert label == "1"
    # exact map against the exact orbit: far inside 0.1 % (root finding to 1e-13)
    assert v == pytest.approx(I.takeoff_velocity(F), rel=1e-3)
    assert math.radians(ph) == pytest.approx(I.impact_phase(kv, 0.5), rel=1e-3)


def test_event_map_with_mass_ratio():
    kv, e, mu = 1.4, 0.6, 0.1
    assert I.threshold_kv(e, mu) < kv < I.flip_kv(e, mu)
    label, v, ph, _ = I.event_orbit(kv, F, e, mu)
    assert label == "1"
    assert math.radians(ph) == pytest.approx(I.impact_phase(kv, e, mu), rel=1e-3)


def test_period_two_just_above_the_flip():
    kv = I.flip_kv(0.5) * 1.03
    label, *_ = I.event_orbit(kv, F, 0.5)
    assert label == "2"


def test_below_threshold_sticks_without_hanging():
    t0 = time.perf_counter()
    for kv in (0.5, 0.99, 1.02):  # no toss at all, and tossed but no periodic orbit
        label, *_ = I.event_orbit(kv, F, 0.5, transient=300)
        assert label == "sticking"
    assert time.perf_counter() - t0 < 20  # chattering is cut off, not followed forever


def test_chattering_accumulates_then_sticks():
    seed = I.BouncingSeed(amplitude=1e-3, frequency=F, restitution=0.3)  # Kv = 0.44: never tossed
    seq = seed.run(0.0, 0.05, 200)  # dropped onto a tray that cannot toss it
    assert seq.stuck[-1]
    assert np.all(np.diff(seq.t[:5]) > 0)
    # the flights between impacts shrink (by about e each in the flat-tray limit): chattering
    d = np.diff(seq.t[:6])
    assert np.all(d[1:] < d[:-1])
