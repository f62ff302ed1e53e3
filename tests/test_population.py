"""The bed's collision with the tray and its regime, on hand-built signals."""

import numpy as np
import pytest

from vibroseed.physics.bed_regime import (
    bed_collisions,
    classify_regime,
    granular_temperature,
)

W = 0.3  # N, bed weight


def _signal(periods=10, spp=100, off=10, on=70):
    """Tray force W except samples [off, on) of each period (flight); mean velocity = phase."""
    f = np.full(periods * spp, W)
    for k in range(periods):
        f[k * spp + off : k * spp + on] = 0.0
    v = np.tile(np.arange(spp) / spp, periods)
    return f, v


def test_takeoff_and_landing_phases_interpolated():
    f, v = _signal()
    bc = bed_collisions(f, v, W, 100)
    # the force falls from W to 0 between samples 9 and 10: the 0.1 W level is crossed
    # at 9.9; it rises between 69 and 70: crossed at 69.1
    assert len(bc.takeoff_phase_deg) == 10
    assert bc.takeoff_phase_deg == pytest.approx(np.full(10, 360 * 9.9 / 100))
    assert bc.landing_phase_deg == pytest.approx(np.full(10, 360 * 69.1 / 100))
    assert bc.takeoff_velocity == pytest.approx(np.full(10, 0.099))
    assert bc.flight_fraction == pytest.approx((69.1 - 9.9) / 100)
    sm = bc.as_summary()
    assert sm["bed_takeoff_phase_deg"] == pytest.approx(35.64)
    assert sm["bed_takeoff_phase_sd_deg"] == pytest.approx(0.0, abs=1e-6)


def test_flight_across_the_period_boundary_and_short_rattles():
    f, v = _signal(off=80, on=100)
    f[-20:] = W  # the last flight is cut by the window's end: not counted
    f[5::100] = 0.0  # one-sample rattles (1 % of a period) are not flights
    bc = bed_collisions(f, v, W, 100)
    assert len(bc.takeoff_phase_deg) == 9
    assert bc.landing_phase_deg == pytest.approx(np.full(9, 360 * 99.1 / 100 % 360))


def test_resting_bed_has_no_flights():
    bc = bed_collisions(np.full(500, W), np.zeros(500), W, 100)
    assert len(bc.takeoff_phase_deg) == 0 and bc.flight_fraction == 0.0
    assert bc.as_summary()["bed_takeoff_phase_deg"] is None


def test_granular_temperature():
    vel = np.array([[1.0, 0, 0], [-1.0, 0, 0], [0, 2.0, 0], [0, -2.0, 0]]) + [0.3, 0.1, -0.2]
    # fluctuations 1, 1, 2, 2 along single axes: <|dv|^2> = (1 + 1 + 4 + 4) / 4 = 2.5
    assert granular_temperature(vel) == pytest.approx(2.5 / 3)


def test_regime_order():
    assert classify_regime(0, 0.0, 1.0) == "resting"
    assert classify_regime(5, 0.5, 1.0) == "period-doubled"
    assert classify_regime(5, 0.01, 0.05) == "boiling"
    assert classify_regime(5, 0.01, 0.001) == "bouncing"


def test_a_bed_in_flight_throughout_is_airborne_not_resting():
    # issue 27: a bed that never touches the tray in the window was reported as "resting"
    bc = bed_collisions(np.zeros(500), np.linspace(1.0, -1.0, 500), W, 100)
    assert len(bc.takeoff_phase_deg) == 0 and bc.flight_fraction == 1.0
    assert classify_regime(0, 0.0, 0.0, bc.flight_fraction) == "airborne"
    assert classify_regime(0, 0.0, 0.0, 0.0) == "resting"


def test_flights_cut_by_the_window_count_in_the_flight_fraction():
    f, v = _signal(periods=3, off=10, on=70)
    cut = np.r_[np.zeros(30), f, np.zeros(40)]  # in flight for 30 samples at the start, 40 at the end
    bc = bed_collisions(cut, np.r_[np.zeros(30), v, np.zeros(40)], W, 100)
    assert len(bc.takeoff_phase_deg) == 3  # the complete flights only
    # the leading flight ends at the first landing (the force jumps 0 -> W between samples 29
    # and 30: the 0.1 W level is crossed at 29.1); the trailing one begins at the last takeoff
    # (W -> 0 between samples 329 and 330, crossed at 329.9) and runs to the last sample, 369
    complete = 3 * (69.1 - 9.9)
    assert bc.flight_fraction == pytest.approx((29.1 + complete + (369 - 329.9)) / 370)
