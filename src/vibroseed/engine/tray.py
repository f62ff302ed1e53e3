"""Tray motions: small objects that give the floor's height and exact velocity.

The compiled stepper evaluates the same closed forms through
:func:`tray_kinematics`, so Python-side analysis (sampling, plots) and the
kernels can never disagree about where the tray is.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from . import params as P
from .space import STANDARD_GRAVITY

#: Slots of the engine's ``tray_state``: the floor's height [m], velocity [m/s] and
#: acceleration [m/s^2] at the current step.
TRAY_Z, TRAY_V, TRAY_A = range(3)
TRAY_STATE_SIZE = 3


@njit(cache=True)
def tray_kinematics(mode: int, amplitude: float, omega: float, t: float) -> tuple[float, float]:
    """Floor height z [m] and velocity dz/dt [m/s] at time t [s].

    mode 0: at rest, z = 0. mode 1: ``z = A sin(omega t)``, ``v = A omega cos(omega t)``.
    """
    if mode == 1:
        return amplitude * math.sin(omega * t), amplitude * omega * math.cos(omega * t)
    return 0.0, 0.0


@dataclass(frozen=True)
class StaticTray:
    """The tray at rest at z = 0."""

    mode: int = P.TRAY_STATIC
    amplitude: float = 0.0
    omega: float = 0.0

    def position(self, t):
        return np.zeros_like(np.asarray(t, dtype=float))

    def velocity(self, t):
        return np.zeros_like(np.asarray(t, dtype=float))


@dataclass(frozen=True)
class SineTray:
    """Prescribed vertical vibration ``z = A sin(2 pi f t)`` (paper; DESIGN §1.4).

    ``amplitude`` A [m], ``frequency`` f [Hz].
    """

    amplitude: float
    frequency: float
    mode: int = P.TRAY_SINE

    @property
    def omega(self) -> float:
        return 2.0 * math.pi * self.frequency

    def position(self, t):
        return self.amplitude * np.sin(self.omega * np.asarray(t, dtype=float))

    def velocity(self, t):
        return self.amplitude * self.omega * np.cos(self.omega * np.asarray(t, dtype=float))

    def vibration_intensity(self, gravity: float = STANDARD_GRAVITY) -> float:
        """Kv = A omega^2 / g."""
        return self.amplitude * self.omega**2 / gravity


@njit(cache=True)
def tray_acceleration(p, t: float, z: float, v: float, seed_force_z: float) -> float:
    """Dynamic tray: ``a = (F0 sin(omega t + phi) - k z - c v - sum_i F_i) / M`` [m/s^2].

    ``seed_force_z`` is the total vertical force the tray exerts on the seeds
    (floor and side walls); by Newton's third law the seeds push the tray with
    its negative. ``z`` is measured from the empty tray's equilibrium under
    gravity, so the tray's own weight is balanced by the spring's preload.
    """
    drive = p[P.TRAY_FORCE] * math.sin(p[P.TRAY_OMEGA] * t + p[P.TRAY_PHASE])
    return (drive - p[P.TRAY_K] * z - p[P.TRAY_C] * v - seed_force_z) / p[P.TRAY_MASS]


@dataclass(frozen=True)
class DynamicTray:
    """A tray of mass M on a suspension (spring k, damper c), driven by a harmonic force.

    Equation of motion (DESIGN §1.4), ``z`` from the empty tray's equilibrium::

        M z'' + c z' + k z = F0 sin(omega t + phi) - sum_i F_i,z

    with ``F_i,z`` the vertical force of floor and walls on seed i. The drive
    is chosen so that the *empty* tray's steady state is exactly
    ``z = A sin(omega t)``: ``F0 = A sqrt((k - M omega^2)^2 + (c omega)^2)``,
    ``phi = atan2(c omega, k - M omega^2)``. Loaded, the tray lags, shrinks
    or grows in amplitude and takes the momentum of every impact, which is
    how a finite mass ratio ``mu = m / M`` enters (paper Figs. 5–6).

    ``amplitude`` A [m], ``frequency`` f [Hz], ``mass`` M [kg],
    ``stiffness`` k [N/m], ``damping`` c [N s/m].
    """

    amplitude: float
    frequency: float
    mass: float
    stiffness: float
    damping: float
    mode: int = P.TRAY_DYNAMIC

    def __post_init__(self):
        for name in ("mass", "stiffness"):
            if not getattr(self, name) > 0.0:
                raise ValueError(f"DynamicTray.{name} = {getattr(self, name)}: must be > 0")
        if self.damping < 0.0:
            raise ValueError(f"DynamicTray.damping = {self.damping}: must be >= 0")

    @classmethod
    def from_suspension(
        cls, amplitude: float, frequency: float, mass: float, natural_frequency: float, damping_ratio: float
    ) -> DynamicTray:
        """From the empty tray's natural frequency f_n [Hz] and damping ratio zeta:
        ``k = M (2 pi f_n)^2``, ``c = 2 zeta M (2 pi f_n)``."""
        wn = 2.0 * math.pi * natural_frequency
        return cls(amplitude, frequency, mass, mass * wn * wn, 2.0 * damping_ratio * mass * wn)

    @property
    def omega(self) -> float:
        return 2.0 * math.pi * self.frequency

    @property
    def natural_frequency(self) -> float:
        """f_n = sqrt(k/M) / (2 pi) [Hz] of the empty tray."""
        return math.sqrt(self.stiffness / self.mass) / (2.0 * math.pi)

    @property
    def damping_ratio(self) -> float:
        """zeta = c / (2 sqrt(k M))."""
        return self.damping / (2.0 * math.sqrt(self.stiffness * self.mass))

    @property
    def drive_force(self) -> float:
        w = self.omega
        return self.amplitude * math.hypot(self.stiffness - self.mass * w * w, self.damping * w)

    @property
    def drive_phase(self) -> float:
        w = self.omega
        return math.atan2(self.damping * w, self.stiffness - self.mass * w * w)

    @property
    def empty_motion(self) -> SineTray:
        """The empty tray's steady state ``A sin(omega t)`` (the loaded tray is in the engine state)."""
        return SineTray(self.amplitude, self.frequency)

    def position(self, t):
        return self.empty_motion.position(t)

    def velocity(self, t):
        return self.empty_motion.velocity(t)

    def vibration_intensity(self, gravity: float = STANDARD_GRAVITY) -> float:
        """Nominal Kv = A omega^2 / g of the empty tray."""
        return self.empty_motion.vibration_intensity(gravity)
