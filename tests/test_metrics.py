"""G, h_v, H, periodic-state detection and spectra on constructed signals."""

import numpy as np
import pytest

from vibroseed.physics import bed_metrics as mt


def test_g_and_hv_on_hand_built_bed():
    r = 1e-3
    z = np.array([1e-3, 3e-3, 5e-3, 3e-3])  # lowest seed on the floor at z = r
    assert mt.centre_of_gravity(z) == pytest.approx(3e-3)
    # h_v = sum(z - min z + r) / (n r) = (1 + 3 + 5 + 3) / 4
    assert mt.bed_height(z, r) == pytest.approx(3.0)
    assert mt.expansion(np.array([3.0, 6.0]), 3.0) == pytest.approx([1.0, 2.0])


def test_single_layer_hv_is_one():
    z = np.full(10, 1.4e-3)
    assert mt.bed_height(z, 1.4e-3) == pytest.approx(1.0)


def _synthetic(spp, periods, f):
    t = np.arange(spp * periods) / (spp * f)
    w = 2 * np.pi * f
    x = (
        2.0
        + 0.7 * np.cos(w * t + 0.3)
        + 0.2 * np.cos(2 * w * t - 1.1)
        + 0.05 * np.cos(3 * w * t + 2.0)
        + 0.1 * np.cos(0.5 * w * t + 0.9)
    )
    return t, x


def test_fft_harmonics_of_known_signal():
    spp, f = 95, 10.5
    _, x = _synthetic(spp, 22, f)
    mean, h = mt.harmonics(x, spp, f)
    got = {q.label: q for q in h}
    assert mean == pytest.approx(2.0, abs=1e-12)
    for label, amp, ph in (("f", 0.7, 0.3), ("2f", 0.2, -1.1), ("3f", 0.05, 2.0), ("f/2", 0.1, 0.9)):
        # the window is a whole number of double periods: no leakage, exact to rounding
        assert got[label].amplitude == pytest.approx(amp, abs=1e-12)
        assert np.radians(got[label].phase_deg) == pytest.approx(ph, abs=1e-10)


def test_fft_equals_direct_least_squares_on_noisy_signal(rng):
    spp, f = 40, 12.0
    _, x = _synthetic(spp, 10, f)
    x = x + rng.normal(0, 0.05, x.size)
    m1, h1 = mt.harmonics(x, spp, f)
    m2, h2 = mt.harmonics_direct(x, spp, f)
    assert m1 == pytest.approx(m2, abs=1e-12)
    for a, b in zip(h1, h2):
        # on a whole-period window the DFT bins and the least-squares sinusoids coincide
        assert a.amplitude == pytest.approx(b.amplitude, abs=1e-10)
        assert a.phase_deg == pytest.approx(b.phase_deg, abs=1e-6)


def test_window_must_be_even_whole_periods():
    with pytest.raises(ValueError, match="even number"):
        mt.harmonics(np.zeros(95 * 3), 95, 10.0)
    with pytest.raises(ValueError):
        mt.harmonics(np.zeros(95 * 4 + 1), 95, 10.0)


def test_periodic_onset_after_decaying_transient():
    spp, f = 50, 10.0
    t = np.arange(spp * 30) / (spp * f)
    x = np.sin(2 * np.pi * f * t) + 3.0 * np.exp(-t / 0.25)  # transient dies over ~0.25 s
    mis = mt.period_mismatch(x, spp)
    k = mt.periodic_onset([mis], tolerance=0.15, confirm=3)
    assert k is not None
    # closed form: consecutive periods differ by 3 e^{-t/0.25}(1 - e^{-0.4}); below 0.15 x rms
    # (0.707) first when t > 0.25 ln(3 x 0.33 / 0.106) ~ 0.56 s, i.e. period 5 or 6
    assert 4 <= k <= 7


def test_period_doubling_counts_as_periodic():
    spp, f = 40, 10.0
    t = np.arange(spp * 20) / (spp * f)
    x = np.sin(2 * np.pi * f * t) + 0.5 * np.cos(np.pi * f * t)  # period 2T
    mis = mt.period_mismatch(x, spp)
    assert mt.periodic_onset([mis], 0.05, 3) == 2  # compared with two periods before


def test_never_periodic():
    rng = np.random.default_rng(0)
    x = rng.normal(size=40 * 20)
    assert mt.periodic_onset([mt.period_mismatch(x, 40)], 0.15, 3) is None


def test_samples_per_period():
    assert mt.samples_per_period(1000.0, 10.5) == 95
    assert mt.samples_per_period(1000.0, 200.0) == 8  # at least 8
