"""The dynamic tray: a mass on a suspension, driven harmonically, loaded by the seeds.

Analytic cases: the empty tray's steady state, the static deflection under
the bed's weight, and one seed–tray collision (momentum conserved, the
restitution of the pair's reduced mass).
"""

import math

import numpy as np
import pytest

from vibroseed.engine import DynamicTray, Engine
from vibroseed.engine import params as P
from vibroseed.physics.contact_theory import contact_time, restitution

from .conftest import PAPER_SW, M, R, make_params

F = 10.5
A = 4e-3


def _single(z0, vz0, gravity, dt=1e-6):
    return Engine(
        np.array([[0.01, 0.01, z0]]),
        np.array([[0.0, 0.0, vz0]]),
        np.array([R]),
        np.array([M]),
        make_params(dt=dt, gravity=gravity, lx=0.02, ly=0.02),
    )


def test_empty_tray_follows_its_steady_state():
    # Started on its steady state, the empty tray stays on z = A sin(wt); velocity
    # Verlet's phase error is O((w_n dt)^2) ~ 1e-5 of the amplitude per period here,
    # so 1e-4 of A after two periods is a margin of several times that.
    eng = _single(0.5, 0.0, 0.0, dt=1e-5)  # one seed far above, no gravity: no contact
    tray = DynamicTray.from_suspension(A, F, 0.5, 50.0, 0.3)
    eng.set_tray(tray)
    t_end = 2.0 / F
    zs, ts = [], []
    for _ in range(40):
        eng.run(int(round(t_end / 40 / eng.dt)))
        zs.append(eng.tray_z)
        ts.append(eng.time)
    expected = A * np.sin(2 * math.pi * F * np.array(ts))
    assert np.max(np.abs(np.array(zs) - expected)) < 1e-4 * A


def test_drive_for_the_given_amplitude():
    tray = DynamicTray(A, F, 0.2, 1e4, 3.0)
    w = 2 * math.pi * F
    # the response of M z'' + c z' + k z = F0 sin(wt + phi) to the drive is A sin(wt)
    resp = tray.drive_force / abs(complex(tray.stiffness - tray.mass * w * w, tray.damping * w))
    assert resp == pytest.approx(A, rel=1e-12)
    assert tray.natural_frequency == pytest.approx(math.sqrt(1e4 / 0.2) / (2 * math.pi))
    with pytest.raises(ValueError, match="mass"):
        DynamicTray(A, F, 0.0, 1e4, 1.0)


def test_static_deflection_under_the_bed_weight():
    # Seeds resting on a tray at rest on its suspension: z = -sum(m) g / k once the
    # (heavily damped) suspension has settled; 1e-3 relative covers the residual decay.
    n = 9
    xy = np.array([[0.003 + 0.004 * (i % 3), 0.003 + 0.004 * (i // 3)] for i in range(n)])
    pos = np.column_stack([xy, np.full(n, R)])
    eng = Engine(
        pos, np.zeros((n, 3)), np.full(n, R), np.full(n, M), make_params(dt=5e-6, gravity=9.81, lx=0.012, ly=0.012)
    )
    tray = DynamicTray.from_suspension(0.0, F, 5e-3, 30.0, 1.0)
    eng.set_tray(tray)
    eng.run(int(0.5 / eng.dt))
    expected = -n * M * 9.81 / tray.stiffness
    assert eng.tray_z == pytest.approx(expected, rel=1e-3)


@pytest.mark.parametrize("mass_ratio", [0.1, 1.0])
def test_collision_with_a_light_tray(mass_ratio):
    # A seed falls on a free tray (soft suspension: its period is ~10^3 contact times,
    # so the spring passes an impulse below 1e-5 of the seed's momentum during contact).
    # Momentum is conserved within that, and the relative velocity's restitution and
    # the contact time are the linear spring-dashpot's for the reduced mass
    # m M / (m + M) (contact.restitution) within the 0.5 % of 100+ steps per contact.
    tray_mass = M / mass_ratio
    eng = _single(R + 1e-5, -0.5, 0.0, dt=1e-7)
    tray = DynamicTray(0.0, F, tray_mass, tray_mass * (2 * math.pi * 20.0) ** 2, 0.0)
    eng.set_tray(tray)
    p0 = M * eng.vel[0, 2] + tray_mass * eng.tray_velocity
    v_rel0 = eng.vel[0, 2] - eng.tray_velocity
    t_in = t_out = None
    for _ in range(20000):
        eng.run(1)
        touching = eng.pos[0, 2] - eng.tray_z < R
        if touching and t_in is None:
            t_in = eng.time
        if t_in is not None and not touching:
            t_out = eng.time
            break
    assert t_out is not None
    p1 = M * eng.vel[0, 2] + tray_mass * eng.tray_velocity
    assert p1 == pytest.approx(p0, rel=1e-4)
    m_eff = M * tray_mass / (M + tray_mass)
    kn, cn = PAPER_SW[0], PAPER_SW[1]
    e = -(eng.vel[0, 2] - eng.tray_velocity) / v_rel0
    assert e == pytest.approx(restitution(kn, cn, m_eff), rel=5e-3)
    assert t_out - t_in == pytest.approx(contact_time(kn, cn, m_eff), rel=5e-3)


def test_dynamic_tray_parameters_are_validated():
    with pytest.raises(ValueError, match="dynamic tray"):
        make_params(tray_mode=P.TRAY_DYNAMIC, tray_mass=0.0, stiffness=1.0)
