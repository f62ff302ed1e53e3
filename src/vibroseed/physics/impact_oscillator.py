"""One seed on the vibrating tray: closed forms and the exact event-driven map.

The tray moves as ``z_T(t) = A sin(omega t)``, ``omega = 2 pi f``; the
vibration intensity is ``Kv = A omega^2 / g``. A hard seed flies freely
between impacts; an impact with restitution ``e`` against a tray of mass
ratio ``mu = m / M`` (momentum exchanged, the drive restoring the tray's
motion afterwards) sends the seed off with

    v+ = U - e_eff (v- - U),   e_eff = (e - mu) / (1 + mu)

(``U`` the tray velocity; from momentum conservation and the restitution
law for the relative velocity), so a finite tray acts as an infinitely
heavy one with restitution ``e_eff``. Phases are measured from the tray's
upward pass through its mean position (``omega t mod 2 pi``).

Sources: Holmes, J. Sound Vib. 84 (1982) 173 (the bouncing-ball map);
Luck & Mehta, Phys. Rev. E 48 (1993) 3988 (chattering, sticking);
Tufillaro, Abbott & Reilly, *An Experimental Approach to Nonlinear
Dynamics and Chaos* (1992), ch. 3. DESIGN §1.5.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from vibroseed.engine.space import STANDARD_GRAVITY as GRAVITY

# ---------------------------------------------------------------------------
# closed forms


def effective_restitution(e: float, mass_ratio: float) -> float:
    """``e_eff = (e - mu) / (1 + mu)``: restitution seen by the seed against a tray of mass ratio mu."""
    return (e - mass_ratio) / (1.0 + mass_ratio)


def takeoff_velocity(frequency: float, n: int = 1, gravity: float = GRAVITY) -> float:
    """Upward lab velocity [m/s] after each impact of a period-n orbit: ``n g / (2 f)``.

    The seed returns to the same tray height after n periods:
    ``v n T - g (n T)^2 / 2 = 0``.
    """
    return n * gravity / (2.0 * frequency)


def impact_phase(kv: float, e: float, mass_ratio: float = 0.0, n: int = 1) -> float:
    """Impact phase delta [rad] of the period-n orbit, ``NaN`` where it does not exist.

    ``cos delta = n pi (1 - e + 2 mu) / (Kv (1 + e))``: with ``v+ = n g T/2``
    and the arrival speed ``v- = -n g T/2``, the impact law
    ``v+ - U = -e_eff (v- - U)`` gives the tray velocity
    ``U = A omega cos delta = (n g T / 2)(1 - e_eff)/(1 + e_eff)``.
    """
    c = n * math.pi * (1.0 - e + 2.0 * mass_ratio) / (kv * (1.0 + e))
    return math.acos(c) if abs(c) <= 1.0 else math.nan


def threshold_kv(e: float, mass_ratio: float = 0.0, n: int = 1) -> float:
    """Least Kv for a period-n orbit: ``n pi (1 - e + 2 mu) / (1 + e)`` (where cos delta = 1)."""
    return n * math.pi * (1.0 - e + 2.0 * mass_ratio) / (1.0 + e)


def flip_kv(e: float, mass_ratio: float = 0.0, n: int = 1) -> float:
    """Kv above which the period-n orbit loses stability by period doubling.

    ``Kv^2 = [n pi (1 - e')/(1 + e')]^2 + [2 (1 + e'^2) / (1 + e')^2]^2``
    with ``e' = e_eff``: the linearised map's eigenvalue passes -1 (Holmes
    1982; Tufillaro et al. 1992).
    """
    ee = effective_restitution(e, mass_ratio)
    a = n * math.pi * (1.0 - ee) / (1.0 + ee)
    b = 2.0 * (1.0 + ee * ee) / (1.0 + ee) ** 2
    return math.sqrt(a * a + b * b)


def inelastic_takeoff_phase(kv: float) -> float:
    """Phase [rad] where a completely inelastic bed leaves the tray: ``sin phi = 1/Kv`` (NaN if Kv <= 1)."""
    return math.asin(1.0 / kv) if kv > 1.0 else math.nan


# ---------------------------------------------------------------------------
# event-driven map


@dataclass
class ImpactSequence:
    """Impacts of the event-driven map: times [s], lab velocities after them [m/s],
    and whether the seed was stuck to the tray after each."""

    t: np.ndarray
    v_after: np.ndarray
    stuck: np.ndarray
    frequency: float

    @property
    def phase(self) -> np.ndarray:
        """Impact phases [rad] in [0, 2 pi) (NaN for the 'never again' marker of a stuck seed)."""
        t = np.where(np.isfinite(self.t), self.t, np.nan)
        return np.mod(2.0 * math.pi * self.frequency * t, 2.0 * math.pi)


class BouncingSeed:
    """Exact event-driven motion of a hard seed on the sinusoidally moving tray.

    Flights are parabolas; the next impact is the first root of seed height
    minus tray height, bracketed on a grid finer than a fiftieth of a period
    (and bounded by when the parabola passes below the tray's lowest point)
    and polished by Brent's method. A flight shorter than ``chatter_time``
    or slower than ``chatter_speed`` relative to the tray ends a chattering
    sequence (infinitely many impacts in finite time): the seed then sticks
    to the tray until the tray's downward acceleration exceeds g.
    """

    def __init__(
        self, amplitude: float, frequency: float, restitution: float, mass_ratio: float = 0.0, gravity: float = GRAVITY
    ):
        if amplitude <= 0 or frequency <= 0:
            raise ValueError("amplitude and frequency must be > 0")
        if not 0.0 <= restitution <= 1.0 or mass_ratio < 0.0:
            raise ValueError("restitution must be in [0, 1] and mass_ratio >= 0")
        self.A, self.f, self.g = amplitude, frequency, gravity
        self.w = 2.0 * math.pi * frequency
        self.e_eff = effective_restitution(restitution, mass_ratio)
        self.kv = amplitude * self.w**2 / gravity
        T = 1.0 / frequency
        self.chatter_time = 1e-7 * T
        self.chatter_speed = 1e-7 * gravity * T

    def tray(self, t):
        return self.A * np.sin(self.w * t), self.A * self.w * np.cos(self.w * t)

    def _release_time(self, t0: float) -> float:
        """First time >= t0 when a seed stuck to the tray leaves it (tray acceleration < -g)."""
        if self.kv <= 1.0:
            return math.inf
        s = 1.0 / self.kv
        phi0 = self.w * t0
        if math.sin(phi0) > s:
            return t0  # the tray already falls away faster than g
        base = math.floor(phi0 / (2 * math.pi)) * 2 * math.pi
        phi_r = base + math.asin(s)
        if phi_r < phi0:
            phi_r += 2 * math.pi
        return phi_r / self.w

    def _next_impact(self, t0: float, v0: float) -> float:
        """Time of the next impact after leaving the tray at t0 with lab velocity v0."""
        z0, _ = self.tray(t0)
        g, A = self.g, self.A
        tau_max = (v0 + math.sqrt(v0 * v0 + 2.0 * g * (z0 + A))) / g + 1e-12
        n = max(64, int(math.ceil(tau_max * self.f * 50)))
        tau = np.linspace(0.0, tau_max, n + 1)[1:]
        h = z0 + v0 * tau - 0.5 * g * tau * tau - A * np.sin(self.w * (t0 + tau))
        neg = np.nonzero(h <= 0.0)[0]
        if len(neg) == 0:
            return t0 + tau_max
        k = neg[0]
        lo = tau[k - 1] if k > 0 else 0.0

        def hf(x):
            return z0 + v0 * x - 0.5 * g * x * x - A * math.sin(self.w * (t0 + x))

        if k == 0:  # landed within the first grid cell: bracket from just after departure
            lo = tau[0] * 1e-9
            if hf(lo) <= 0.0:
                return t0 + lo
        return t0 + brentq(hf, lo, tau[k], xtol=1e-15, rtol=1e-13)

    def run(self, t0: float, v0: float, impacts: int) -> ImpactSequence:
        """Follow the seed from leaving the tray at t0 with lab velocity v0 for ``impacts`` impacts."""
        ts, vs, stuck = [], [], []
        t, v = t0, v0
        for _ in range(impacts):
            _, u0 = self.tray(t)
            if v - u0 <= self.chatter_speed:  # resting on the tray: stick until release
                t = self._release_time(t)
                if not math.isfinite(t):
                    ts.append(math.inf)
                    vs.append(math.nan)
                    stuck.append(True)
                    break
                _, v = self.tray(t)
            t_hit = self._next_impact(t, v)
            vin = v - self.g * (t_hit - t)
            _, u = self.tray(t_hit)
            vout = u - self.e_eff * (vin - u)
            is_stuck = (t_hit - t) < self.chatter_time or (vout - u) < self.chatter_speed
            if is_stuck:
                vout = u
            ts.append(t_hit)
            vs.append(vout)
            stuck.append(is_stuck)
            t, v = t_hit, vout
        return ImpactSequence(np.array(ts), np.array(vs), np.array(stuck), self.f)


def classify(seq: ImpactSequence, max_period: int = 16, tol: float = 1e-6) -> tuple[str, float, float]:
    """Orbit of the last impacts: ('1', '2', ... periods of the motion), 'sticking' or 'chaotic',
    with the mean takeoff velocity [m/s] and the impact phase [deg] of the first impact of the cycle.

    A cycle of p impacts is recognised when phases and takeoff velocities
    repeat with lag p to ``tol`` (relative); its period is the whole number
    of vibration periods it spans.
    """
    if len(seq.t) == 0 or not np.all(np.isfinite(seq.t)):
        return "sticking", math.nan, math.nan
    if np.any(seq.stuck[-max_period * 2 :]):
        return "sticking", float(np.mean(seq.v_after[-4:])), float(np.degrees(seq.phase[-1]))
    ph = seq.phase
    v = seq.v_after
    vs = max(float(np.max(np.abs(v))), 1e-30)
    for p in range(1, max_period + 1):
        if len(ph) < 3 * p:
            break
        dph = np.angle(np.exp(1j * (ph[-2 * p :] - ph[-3 * p : -p])))
        dv = (v[-2 * p :] - v[-3 * p : -p]) / vs
        if np.all(np.abs(dph) < tol * 2 * math.pi) and np.all(np.abs(dv) < tol):
            span = (seq.t[-1] - seq.t[-1 - p]) * seq.frequency
            periods = int(round(span))
            if periods < 1:  # p impacts within less than a period: chattering, not an orbit
                break
            return str(periods), float(np.mean(v[-p:])), float(np.degrees(ph[-p]))
    return "chaotic", float(np.mean(v[-max_period:])), float(np.degrees(ph[-1]))


def event_orbit(
    kv: float,
    frequency: float,
    restitution: float,
    mass_ratio: float = 0.0,
    transient: int = 400,
    keep: int = 64,
    gravity: float = GRAVITY,
):
    """Settle the event-driven map at (Kv, f, e, mu) from a seed dropped onto the tray;
    returns (orbit label, takeoff velocity [m/s], impact phase [deg], the impacts kept)."""
    w = 2.0 * math.pi * frequency
    amplitude = kv * gravity / w**2
    seed = BouncingSeed(amplitude, frequency, restitution, mass_ratio, gravity)
    # start from a gentle toss at the tray's upward pass (not from rest: from rest the seed
    # may lock into the coexisting chattering motion instead of the periodic orbit)
    v0 = takeoff_velocity(frequency, 1, gravity)
    seq = seed.run(0.0, v0, transient + keep)
    tail = ImpactSequence(seq.t[-keep:], seq.v_after[-keep:], seq.stuck[-keep:], frequency)
    label, v_after, phase = classify(tail)
    return label, v_after, phase, tail
