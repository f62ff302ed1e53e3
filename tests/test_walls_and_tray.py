"""Walls as a table and tray motions as objects (:mod:`vibroseed.engine.walls`, :mod:`vibroseed.engine.tray`).

* The table's plane walls give the tray box's overlaps to the bit (the kernels' old
  expressions ``r - (z - z_tray)``, ``r - x``, ``r - (length - x)``, ...).
* A wall that is not the tray's, added as one entry: a fixed inclined plane. A sphere released
  on it rolls without slipping (``mu > 2/7 tan(theta)``) down the slope at the closed-form
  ``a = 5/7 g sin(theta)`` (solid sphere, ``I = 2/5 m r^2``), and a fixed wall loads no tray.
* Every tray motion packs into the parameter vector and reads back as itself, and gives the
  same acceleration as the engine's kernels.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from numba import njit

from vibroseed.engine import TRAY_MOTIONS, DynamicTray, Engine, SineTray, StaticTray
from vibroseed.engine import params as P
from vibroseed.engine.codes import N_WALLS
from vibroseed.engine.walls import FLOOR, WALL_KIND, PlaneWall, floor_contact, tray_walls, wall_contact, wall_table

from .conftest import PAPER_SW, R, make_params

LX, LY = 0.03, 0.02  # [m]


@njit
def _overlaps(walls, pts, r, tz, tv):
    """Each point's overlap with each row, as the sweep computes it (and, in the last column, the
    floor's by the generic plane)."""
    out = np.empty((pts.shape[0], walls.shape[0] + 1))
    for k in range(pts.shape[0]):
        for w in range(walls.shape[0]):
            if walls[w, WALL_KIND] == FLOOR:
                out[k, w] = floor_contact(walls, w, pts[k, 2], r, tz, tv)[0]
            else:
                out[k, w] = wall_contact(walls, w, pts[k, 0], pts[k, 1], pts[k, 2], r, tz, tv)[3]
        out[k, -1] = wall_contact(walls, 0, pts[k, 0], pts[k, 1], pts[k, 2], r, tz, tv)[3]
    return out


def test_the_tray_box_gives_the_old_overlaps_to_the_bit(rng):
    walls = wall_table(tray_walls(LX, LY, periodic=False))
    assert (
        walls.shape[0] == N_WALLS
        and walls[0, WALL_KIND] == FLOOR
        and wall_table(tray_walls(LX, LY, periodic=True)).shape[0] == 1
    )
    pts = rng.random((500, 3)) * [LX, LY, 0.01] - [0.0, 0.0, 0.002]
    pts[:3] = 0.0  # the corner, with signed zeros in the products
    for tz in (0.0, -1.3e-3, 2.7e-3):
        got = _overlaps(walls, pts, R, tz, 0.4)
        x, y, z = pts.T
        old = np.stack([R - (z - tz), R - x, R - (LX - x), R - y, R - (LY - y), R - (z - tz)], axis=1)
        assert np.array_equal(got, old)


def _on_the_incline(theta, mu):
    """A seed resting on a fixed plane through the origin, inclined by theta about y, the tray far below."""
    n = np.array([-math.sin(theta), 0.0, math.cos(theta)])
    kn, cn, kt, ct, _ = PAPER_SW
    m = 2e-5
    params = make_params(
        dt=2e-6, gravity=9.81, lx=1.0, ly=1.0, seed_wall=(kn, cn, kt, ct, mu), seed_seed=(kn, cn, kt, ct, mu)
    )
    delta0 = m * 9.81 * math.cos(theta) / kn  # the static overlap
    pos = (np.array([0.5, 0.5, 0.5]) + n * (R - delta0))[None, :]
    eng = Engine(pos, np.zeros((1, 3)), np.array([R]), np.array([m]), params)
    eng.set_tray(StaticTray())
    incline = PlaneWall(tuple(n), float(n @ [0.5, 0.5, 0.5]), "the incline", moves_with_tray=False)
    floor = PlaneWall((0.0, 0.0, 1.0), -1.0, "the floor far below")
    eng.set_walls([floor, incline])
    return eng, n


def test_a_sphere_rolls_down_a_fixed_incline_at_five_sevenths_g_sin_theta():
    theta = math.radians(20.0)
    eng, n = _on_the_incline(theta, mu=0.5)
    down = np.array([math.cos(theta), 0.0, math.sin(theta)]) * -1.0  # along the slope, downwards
    eng.run(5000)  # 10 ms: the contact settles, the seed starts to roll
    x0, v0, t0 = eng.pos[0] @ down, eng.vel[0] @ down, eng.time
    eng.run(50000)  # 100 ms more
    t = eng.time - t0
    a = 2.0 * ((eng.pos[0] @ down) - x0 - v0 * t) / t**2
    assert a == pytest.approx(5.0 / 7.0 * 9.81 * math.sin(theta), rel=1e-2)
    spin = -eng.omega[0, 1] * R  # rolling: the contact point at rest, v = r w x n = -r w_y (down the slope)
    assert spin == pytest.approx(eng.vel[0] @ down, rel=1e-2)
    assert eng.floor_fz[0] == 0.0  # a fixed wall loads no tray


def test_the_engine_refuses_a_table_it_cannot_hold():
    with pytest.raises(ValueError, match="1 to 8"):
        wall_table([])
    with pytest.raises(ValueError, match="unit vector"):
        PlaneWall((1.0, 1.0, 0.0), 0.0, "skew")
    with pytest.raises(ValueError, match="start of a pair type's law"):
        PlaneWall((1.0, 0.0, 0.0), 0.0, "lawless", law=3)


@pytest.mark.parametrize(
    "tray",
    [StaticTray(), SineTray(2e-3, 35.0), DynamicTray.from_suspension(2e-3, 35.0, 0.5, 20.0, 0.1)],
    ids=lambda t: type(t).__name__,
)
def test_every_motion_packs_and_reads_back_as_itself(tray):
    p = make_params()
    tray.pack(p)
    back = TRAY_MOTIONS[int(p[P.TRAY_MODE])].from_params(p)
    assert type(back) is type(tray)
    for name in ("amplitude", "omega", "mass", "stiffness", "damping"):
        if hasattr(tray, name):
            assert getattr(back, name) == pytest.approx(getattr(tray, name), rel=1e-14)


def test_the_sine_tray_gives_the_kernels_acceleration():
    tray = SineTray(2e-3, 35.0)
    t = np.linspace(0.0, 0.05, 7)
    h = 1e-6
    num = (tray.position(t + h) - 2 * tray.position(t) + tray.position(t - h)) / h**2
    assert tray.acceleration(t) == pytest.approx(num, rel=1e-4, abs=1e-3)  # the second derivative
    eng = Engine(np.array([[0.01, 0.01, 0.01]]), np.zeros((1, 3)), np.array([R]), np.array([2e-5]), make_params())
    eng.set_tray(tray)
    eng.run(1234)
    assert eng.tray_acceleration == pytest.approx(float(tray.acceleration(eng.time)), rel=1e-12, abs=1e-12)
    assert eng.tray.frequency == pytest.approx(tray.frequency, rel=1e-14)
