"""The seed population's own collision with the tray, and the bed's regime.

The bed counterpart of the single-seed Figs. 3–4: each vibration period the
bed as a whole lands on the tray and leaves it again. From phase-locked
samples of the tray's total vertical force on the bed ``F(t)`` and the
bed's mean vertical velocity ``V(t)``:

* the bed is **in flight** while ``F < threshold * W`` (``W`` the bed's
  weight; threshold 0.1 by default, so a few seeds rattling on the floor do
  not count as contact); only flights longer than ``min_flight`` of a period
  count as flights (takeoff, landing); the **flight fraction** is the share of
  the window in flight, flights cut by the window's ends included (a bed in
  flight throughout has 1);
* the **takeoff phase** is where a flight begins and the **landing phase**
  where it ends, both from the tray's upward pass through its mean position
  (linear interpolation between samples), and the **takeoff velocity** is
  ``V`` there: the mean seed velocity the bed leaves the tray with.

The completely inelastic bed model (a bed that lands without rebound and
leaves when the tray decelerates faster than g: takeoff where
``sin(phi) = 1/Kv``, leaving with the tray's velocity ``A w cos(phi)``) is the
reference; see Mehta & Luck, Phys. Rev. Lett. 65 (1990) 393, and Douady,
Fauve & Laroche, Europhys. Lett. 8 (1989) 621, whose inelastic bed doubles
its period near ``Kv = 3.7``.

Regime of a run (:func:`classify_regime`), in this order:

``airborne``
    no complete flight, yet in flight for at least ``min_flight`` of the window:
    the bed leaves the tray and does not come back within the window (a flight
    longer than the window, Kv far above the bed's bifurcations); its takeoffs,
    landings and regime are then unknown (the run says so in a warning);
``resting``
    no flight in the window: the bed never leaves the tray (Kv < 1, or too
    heavy a damping of the tray's motion);
``period-doubled``
    the centre of gravity's f/2 component exceeds 10 % of its f component
    (the bed lands once every two periods, the first bifurcation of the
    inelastic bed);
``boiling``
    the granular temperature ``T = <|v_i - V|^2> / 3`` averaged over the
    window exceeds 1 % of ``(A w)^2 / 3`` (seeds move relative to each other
    with an rms speed above a tenth of the tray's peak speed: the layer is
    fluidised, the state suction metering needs);
``bouncing``
    otherwise: the bed flies and lands as a nearly rigid block.

The thresholds are documented choices, not fitted to any figure.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

#: Contact threshold, fraction of the bed weight.
CONTACT_THRESHOLD = 0.1
#: Shortest flight counted, fraction of a period.
MIN_FLIGHT = 0.05
#: Regime thresholds (see the module docstring).
SUBHARMONIC_RATIO = 0.1
BOILING_TEMPERATURE_RATIO = 0.01


@dataclass
class BedCollisions:
    """Flights of the bed in an analysed window (phases in degrees, velocities in m/s)."""

    takeoff_phase_deg: np.ndarray
    landing_phase_deg: np.ndarray
    takeoff_velocity: np.ndarray
    flight_fraction: float  # share of the window the bed spends in flight

    def as_summary(self) -> dict:
        def stat(a, f):
            return float(f(a)) if len(a) else None

        return {
            "bed_flights": int(len(self.takeoff_phase_deg)),
            "bed_takeoff_phase_deg": stat(self.takeoff_phase_deg, _circular_mean_deg),
            "bed_takeoff_phase_sd_deg": stat(self.takeoff_phase_deg, _circular_sd_deg),
            "bed_landing_phase_deg": stat(self.landing_phase_deg, _circular_mean_deg),
            "bed_landing_phase_sd_deg": stat(self.landing_phase_deg, _circular_sd_deg),
            "bed_takeoff_velocity": stat(self.takeoff_velocity, np.mean),
            "bed_takeoff_velocity_sd": stat(self.takeoff_velocity, np.std),
            "bed_flight_fraction": self.flight_fraction,
        }


def _circular_mean_deg(a) -> float:
    r = np.mean(np.exp(1j * np.radians(a)))
    return float(np.degrees(np.angle(r)) % 360.0)


def _circular_sd_deg(a) -> float:
    r = abs(np.mean(np.exp(1j * np.radians(a))))
    return float(np.degrees(math.sqrt(max(0.0, -2.0 * math.log(max(r, 1e-300))))))


def bed_collisions(
    floor_force: np.ndarray,
    v_mean: np.ndarray,
    weight: float,
    spp: int,
    threshold: float = CONTACT_THRESHOLD,
    min_flight: float = MIN_FLIGHT,
) -> BedCollisions:
    """Flights of the bed from phase-locked samples starting at a whole period.

    ``floor_force`` [N]: tray force on the bed per sample; ``v_mean`` [m/s]:
    the bed's mean vertical velocity per sample; ``weight`` [N]; ``spp``:
    samples per period. A flight cut by the window's ends is not counted as a flight (its
    takeoff or landing is outside), but its time in flight counts in the flight fraction.
    """
    f = np.asarray(floor_force, dtype=float)
    v = np.asarray(v_mean, dtype=float)
    level = threshold * weight
    contact = f > level
    n = len(f)
    ups, downs = [], []  # (fractional sample index) landing, takeoff
    for i in range(1, n):
        if contact[i - 1] != contact[i]:
            s = (f[i - 1] - level) / (f[i - 1] - f[i])
            x = i - 1 + s
            (downs if contact[i - 1] else ups).append((x, v[i - 1] + s * (v[i] - v[i - 1])))
    takeoff, landing, vel = [], [], []
    flight_total = 0.0
    if n and not contact[0]:  # in flight from the window's start to its first landing
        flight_total += ups[0][0] if ups else n
    if n and not contact[-1] and (ups or contact[0]):  # from the last takeoff to the window's end
        flight_total += n - 1 - downs[-1][0]
    j = 0
    for x0, v0 in downs:
        while j < len(ups) and ups[j][0] <= x0:
            j += 1
        if j == len(ups):
            break
        x1 = ups[j][0]
        if (x1 - x0) / spp >= min_flight:
            takeoff.append(360.0 * (x0 % spp) / spp)
            landing.append(360.0 * (x1 % spp) / spp)
            vel.append(v0)
            flight_total += x1 - x0
    return BedCollisions(np.array(takeoff), np.array(landing), np.array(vel), flight_total / max(n, 1))


def granular_temperature(vel: np.ndarray) -> float:
    """T = <|v_i - V|^2> / 3 [m^2/s^2]: the seeds' velocity fluctuation about the bed's mean."""
    d = vel - vel.mean(axis=0)
    return float(np.mean(np.einsum("ij,ij->i", d, d)) / 3.0)


def classify_regime(
    flights: int, subharmonic_ratio: float, temperature_ratio: float, flight_fraction: float = 0.0
) -> str:
    """'airborne', 'resting', 'period-doubled', 'boiling' or 'bouncing' (criteria in the module
    docstring).

    ``flights``: complete flights in the window; ``subharmonic_ratio``: G's f/2 amplitude over
    its f amplitude; ``temperature_ratio``: mean granular temperature over ``(A w)^2 / 3``;
    ``flight_fraction``: the share of the window in flight, cut flights included.
    """
    if flights == 0:
        return "airborne" if flight_fraction >= MIN_FLIGHT else "resting"
    if subharmonic_ratio > SUBHARMONIC_RATIO:
        return "period-doubled"
    if temperature_ratio > BOILING_TEMPERATURE_RATIO:
        return "boiling"
    return "bouncing"
