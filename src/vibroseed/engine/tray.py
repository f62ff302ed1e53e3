"""Tray motions: small objects that give the floor's height, exact velocity and acceleration.

Each motion (HOOMD's ``Variant`` in spirit) is a frozen dataclass with a ``mode`` code,
``position(t)``, ``velocity(t)`` and ``acceleration(t)`` [m, m/s, m/s^2] for Python-side
analysis (sampling, plots), :meth:`pack` to write its parameters into the engine's vector,
:meth:`from_params` to read them back and :meth:`initial_state` for the tray's state when it
is installed; :data:`TRAY_MOTIONS` maps each code to its class. In the kernels a prescribed
motion is one function, :func:`prescribed_motion`, evaluating the same closed forms, so
analysis and kernels never disagree about where the tray is; the dynamic tray is a degree of
freedom the time loop integrates (:func:`tray_is_dynamic`, :func:`tray_acceleration`).
A new prescribed motion is a class here, a code in :mod:`vibroseed.engine.params` and its
closed form in :func:`prescribed_motion`.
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


@njit(cache=True, error_model="numpy")
def prescribed_motion(p, t: float) -> tuple[float, float, float]:
    """The floor's height z [m], velocity [m/s] and acceleration [m/s^2] at time t [s] under the
    prescribed motion of ``p[TRAY_MODE]``: at rest (``TRAY_STATIC``) or
    ``z = A sin(omega t)``, ``v = A omega cos(omega t)``, ``a = -omega^2 z`` (``TRAY_SINE``)."""
    if p[P.TRAY_MODE] == P.TRAY_SINE:
        amplitude = p[P.TRAY_AMP]
        omega = p[P.TRAY_OMEGA]
        z = amplitude * math.sin(omega * t)
        return z, amplitude * omega * math.cos(omega * t), -(omega**2) * z
    return 0.0, 0.0, 0.0


@njit(cache=True, error_model="numpy")
def tray_is_dynamic(p) -> bool:
    """Whether the tray is a degree of freedom (:class:`DynamicTray`) rather than prescribed."""
    return p[P.TRAY_MODE] == P.TRAY_DYNAMIC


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

    def acceleration(self, t):
        return np.zeros_like(np.asarray(t, dtype=float))

    def pack(self, p: np.ndarray) -> None:
        """Write the motion into the parameter vector ``p``."""
        _pack_sine(p, self.mode, 0.0, 0.0)

    @classmethod
    def from_params(cls, p) -> StaticTray:
        return cls()

    def initial_state(self, p, load: float) -> tuple[float, float, float]:
        """The tray's ``(z, v, a)`` when installed at t = 0 (``load``: the seeds' vertical force
        on the tray [N], read by a dynamic tray)."""
        return _initial(self)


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

    def acceleration(self, t):
        return -(self.omega**2) * self.position(t)

    def vibration_intensity(self, gravity: float = STANDARD_GRAVITY) -> float:
        """Kv = A omega^2 / g."""
        return self.amplitude * self.omega**2 / gravity

    def pack(self, p: np.ndarray) -> None:
        """Write the motion into the parameter vector ``p``."""
        _pack_sine(p, self.mode, self.amplitude, self.omega)

    @classmethod
    def from_params(cls, p) -> SineTray:
        return cls(float(p[P.TRAY_AMP]), float(p[P.TRAY_OMEGA]) / (2.0 * math.pi))

    def initial_state(self, p, load: float) -> tuple[float, float, float]:
        """The tray's ``(z, v, a)`` when installed at t = 0 (see :meth:`StaticTray.initial_state`)."""
        return _initial(self)


def _pack_sine(p: np.ndarray, mode: int, amplitude: float, omega: float) -> None:
    p[P.TRAY_MODE] = mode
    p[P.TRAY_AMP] = amplitude
    p[P.TRAY_OMEGA] = omega


def _initial(tray) -> tuple[float, float, float]:
    """A prescribed motion's ``(z, v, a)`` at t = 0."""
    z = float(tray.position(0.0))
    return z, float(tray.velocity(0.0)), -(tray.omega**2) * z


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

    def acceleration(self, t):
        return self.empty_motion.acceleration(t)

    def pack(self, p: np.ndarray) -> None:
        """Write the tray into the parameter vector ``p`` (drive, suspension and mass)."""
        _pack_sine(p, self.mode, self.amplitude, self.omega)
        p[P.TRAY_MASS] = self.mass
        p[P.TRAY_K] = self.stiffness
        p[P.TRAY_C] = self.damping
        p[P.TRAY_FORCE] = self.drive_force
        p[P.TRAY_PHASE] = self.drive_phase

    @classmethod
    def from_params(cls, p) -> DynamicTray:
        f = float(p[P.TRAY_OMEGA]) / (2.0 * math.pi)
        return cls(float(p[P.TRAY_AMP]), f, float(p[P.TRAY_MASS]), float(p[P.TRAY_K]), float(p[P.TRAY_C]))

    def initial_state(self, p, load: float) -> tuple[float, float, float]:
        """The empty tray's steady state at t = 0, ``z = 0``, ``v = A omega``, and its acceleration
        under the seeds' current ``load`` [N] (the packed parameters ``p``)."""
        v = self.amplitude * self.omega
        return 0.0, v, tray_acceleration(p, 0.0, 0.0, v, load)

    def vibration_intensity(self, gravity: float = STANDARD_GRAVITY) -> float:
        """Nominal Kv = A omega^2 / g of the empty tray."""
        return self.empty_motion.vibration_intensity(gravity)


#: tray motion code (``params.TRAY_*``) -> its class
TRAY_MOTIONS = {cls.mode: cls for cls in (StaticTray, SineTray, DynamicTray)}
