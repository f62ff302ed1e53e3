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

    def vibration_intensity(self, gravity: float = 9.81) -> float:
        """Kv = A omega^2 / g."""
        return self.amplitude * self.omega**2 / gravity
