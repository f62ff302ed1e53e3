"""Layout of the flat parameter vector handed to the compiled kernels.

Kernels take one ``float64`` vector ``P`` instead of dozens of scalars; the
indices below are module constants, so numba folds them at compile time.
:func:`pack` builds the vector from named values and validates them, so a
bad parameter is refused when it is set, never inside a kernel.
"""

from __future__ import annotations

import numpy as np

DT = 0  # time step [s]
GRAVITY = 1  # g [m/s^2], acting along -z
LX = 2  # tray length (x) [m]
LY = 3  # tray width (y) [m]
PERIODIC = 4  # 1.0: periodic x, y; 0.0: four side walls
CLAMP = 5  # 1.0: normal force clamped at >= 0
MAX_OVERLAP = 6  # largest overlap allowed, fraction of the smaller radius
SKIN = 7  # neighbour-list skin [m]
SS_KN = 8  # seed-seed kn, cn, kt, ct, mu
SS_CN = 9
SS_KT = 10
SS_CT = 11
SS_MU = 12
SW_KN = 13  # seed-wall kn, cn, kt, ct, mu
SW_CN = 14
SW_KT = 15
SW_CT = 16
SW_MU = 17
TRAY_MODE = 18  # 0 tray at rest, 1 prescribed z = A sin(omega t), 2 dynamic (mass on a suspension)
TRAY_AMP = 19  # A [m]: the prescribed amplitude, or the empty dynamic tray's steady amplitude
TRAY_OMEGA = 20  # omega = 2 pi f [rad/s]
TRAY_MASS = 21  # dynamic tray: mass M [kg]
TRAY_K = 22  # dynamic tray: suspension stiffness [N/m]
TRAY_C = 23  # dynamic tray: suspension damping [N s/m]
TRAY_FORCE = 24  # dynamic tray: drive force amplitude F0 [N], F(t) = F0 sin(omega t + phase)
TRAY_PHASE = 25  # dynamic tray: drive phase [rad]
SIZE = 26

TRAY_STATIC = 0
TRAY_SINE = 1
TRAY_DYNAMIC = 2


def pack(
    *,
    dt: float,
    gravity: float,
    lx: float,
    ly: float,
    periodic: bool,
    clamp: bool,
    max_overlap: float,
    skin: float,
    seed_seed: tuple[float, float, float, float, float],
    seed_wall: tuple[float, float, float, float, float],
    tray_mode: int = TRAY_STATIC,
    amplitude: float = 0.0,
    omega: float = 0.0,
    tray_mass: float = 0.0,
    stiffness: float = 0.0,
    damping: float = 0.0,
    drive_force: float = 0.0,
    drive_phase: float = 0.0,
) -> np.ndarray:
    """Validated parameter vector for the kernels (SI units)."""
    checks = {"dt": dt, "lx": lx, "ly": ly, "max_overlap": max_overlap, "skin": skin}
    for name, value in checks.items():
        if not value > 0.0:
            raise ValueError(f"engine parameter {name} = {value}: must be > 0")
    for label, pair in (("seed_seed", seed_seed), ("seed_wall", seed_wall)):
        kn, cn, kt, ct, mu = pair
        if not kn > 0.0 or min(cn, kt, ct, mu) < 0.0:
            raise ValueError(f"{label} contact (kn, cn, kt, ct, mu) = {pair}: kn must be > 0 and the rest >= 0")
    if tray_mode not in (TRAY_STATIC, TRAY_SINE, TRAY_DYNAMIC):
        raise ValueError(
            f"tray_mode = {tray_mode}: allowed {TRAY_STATIC} (static), {TRAY_SINE} (sine), {TRAY_DYNAMIC} (dynamic)"
        )
    if tray_mode == TRAY_DYNAMIC and (not tray_mass > 0.0 or not stiffness > 0.0 or damping < 0.0):
        raise ValueError(
            f"dynamic tray (mass, stiffness, damping) = ({tray_mass}, {stiffness}, {damping}): "
            "mass and stiffness must be > 0, damping >= 0"
        )
    p = np.zeros(SIZE)
    p[DT], p[GRAVITY], p[LX], p[LY] = dt, gravity, lx, ly
    p[PERIODIC], p[CLAMP] = float(periodic), float(clamp)
    p[MAX_OVERLAP], p[SKIN] = max_overlap, skin
    p[SS_KN : SS_MU + 1] = seed_seed
    p[SW_KN : SW_MU + 1] = seed_wall
    p[TRAY_MODE], p[TRAY_AMP], p[TRAY_OMEGA] = tray_mode, amplitude, omega
    p[TRAY_MASS], p[TRAY_K], p[TRAY_C] = tray_mass, stiffness, damping
    p[TRAY_FORCE], p[TRAY_PHASE] = drive_force, drive_phase
    return p
