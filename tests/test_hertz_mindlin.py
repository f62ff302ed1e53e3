"""Hertz–Mindlin (no slip) in the engine: the law through the dispatcher against its formulas,
one collision against Hertz's closed form and against an independent integration (scipy), and
a sphere sliding into rolling (issue 23, item 1: the kernel side).

Closed forms (Johnson, *Contact Mechanics*, 1985, section 11.1; Thornton & Ning 1998): an elastic
Hertz impact of effective mass m*, radius R*, modulus E* at speed v0 lasts
``t_c = 2.868 (m*^2 / (R* E*^2 v0))^(1/5)`` (the integral 2.94 x delta_max / v0) with the
largest overlap ``delta_max = (15 m* v0^2 / (16 E* sqrt(R*)))^(2/5)``.
"""

import math

import numba
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

from vibroseed.engine import Engine, StaticTray
from vibroseed.engine import contact_laws as L

from .conftest import make_params
from .test_contact_seam import _force

#: rapeseed-like: E = 50 MPa seed on steel would be E* ~ 55 MPa; the seed-seed case, E* = E / (2 (1 - nu^2))
E_EFF, G_EFF = 2.7e7, 1.1e7
R1, R2, M1, M2 = 1.0e-3, 1.2e-3, 4.0e-6, 6.0e-6


def _edem_gamma(e: float) -> tuple[float, float]:
    """EDEM's damping factors as the kernel takes them: 2 sqrt(5/6) |beta| times sqrt(2) (S_n = 2 E* a)
    and sqrt(8) (S_t = 8 G* a), beta = ln e / sqrt(ln^2 e + pi^2)."""
    beta = math.log(e) / math.sqrt(math.log(e) ** 2 + math.pi**2)
    return 2 * math.sqrt(5 / 6) * abs(beta) * math.sqrt(2), 2 * math.sqrt(5 / 6) * abs(beta) * math.sqrt(8)


unit = st.tuples(*[st.floats(-1.0, 1.0)] * 3).filter(lambda a: 0.1 < math.hypot(*a))


@settings(max_examples=200, deadline=None)
@given(n=unit, delta=st.floats(1e-9, 1e-4), v=st.tuples(*[st.floats(-2.0, 2.0)] * 3), mu=st.floats(0.0, 1.0))
def test_hertz_mindlin_through_the_dispatcher_is_its_formula(n, delta, v, mu):
    """A fresh contact (no history): f_n = 4/3 E* sqrt(R*) delta^1.5 - gamma_n sqrt(m* E* a) v_n,
    f_t = -gamma_t sqrt(m* G* a) v_t capped at mu |f_n|, evaluated in plain numpy."""
    n = np.array(n) / np.linalg.norm(n)
    v = np.array(v)
    gn, gt = _edem_gamma(0.6)
    law = L.hertz_mindlin_law(E_EFF, gn, G_EFF, gt, mu)
    f = np.array(_force(law, n, delta, v, np.zeros(3), False, 0.0, R1, R2, np.array([1 / M1, 1 / M2]))[:3])
    r_eff, m_eff = R1 * R2 / (R1 + R2), M1 * M2 / (M1 + M2)
    a = math.sqrt(r_eff * delta)
    vn = float(v @ n)
    fn = 4 / 3 * E_EFF * a * delta - gn * math.sqrt(m_eff * E_EFF * a) * vn
    ft = -gt * math.sqrt(m_eff * G_EFF * a) * (v - vn * n)
    if np.linalg.norm(ft) > mu * abs(fn):
        ft *= mu * abs(fn) / np.linalg.norm(ft)
    expect = fn * n + ft
    scale = 4 / 3 * E_EFF * a * delta + abs(fn) + np.linalg.norm(v) * math.sqrt(m_eff * E_EFF * a) + 1e-30
    assert np.allclose(f, expect, rtol=0.0, atol=1e-12 * scale)


def _collide(e_law: float, v0: float, dt: float, kt_scale: float = 1.0):
    """Two seeds (R1, M1 and R2, M2), no gravity, approaching head-on at v0 along x: the contact
    time, the largest overlap and the restitution the engine gives."""
    gn, gt = _edem_gamma(e_law) if e_law < 1 else (0.0, 0.0)
    law = L.hertz_mindlin_law(E_EFF, gn, G_EFF * kt_scale, gt, 0.5)
    gap = 1e-7
    pos = np.array([[0.02, 0.02, 0.02], [0.02 + R1 + R2 + gap, 0.02, 0.02]])
    vel = np.array([[v0 * M2 / (M1 + M2), 0, 0], [-v0 * M1 / (M1 + M2), 0, 0]])
    p = make_params(dt=dt, gravity=0.0, seed_seed=law, seed_wall=law, lx=0.04, ly=0.04)
    eng = Engine(pos, vel, np.array([R1, R2]), np.array([M1, M2]), p)
    eng.set_tray(StaticTray())
    start = end = None
    most = 0.0
    before = numba.get_num_threads()
    numba.set_num_threads(1)  # two seeds, one step per call: a second thread only adds its launches
    try:
        for k in range(200000):
            eng.run(1)
            overlap = R1 + R2 - (eng.pos[1, 0] - eng.pos[0, 0])
            if overlap > 0 and start is None:
                start = k
            if start is not None:
                most = max(most, overlap)
                if overlap <= 0:
                    end = k
                    break
    finally:
        numba.set_num_threads(before)
    v_rel = eng.vel[1, 0] - eng.vel[0, 0]
    return (end - start) * dt, most, v_rel / v0


def test_elastic_hertz_collision_is_the_closed_form():
    v0, dt = 0.5, 1e-8
    r_eff, m_eff = R1 * R2 / (R1 + R2), M1 * M2 / (M1 + M2)
    t_c = 2.868 * (m_eff**2 / (r_eff * E_EFF**2 * v0)) ** 0.2
    d_max = (15 * m_eff * v0**2 / (16 * E_EFF * math.sqrt(r_eff))) ** 0.4
    tc, most, e = _collide(1.0, v0, dt)
    # step 1e-8 s against t_c ~ 5e-5 s: the contact is resolved in 5000 steps; the step's own
    # error (Verlet, second order) is far below the 2.868's four digits
    assert tc == pytest.approx(t_c, rel=2e-3)
    assert most == pytest.approx(d_max, rel=1e-4)
    assert e == pytest.approx(1.0, abs=1e-4)  # elastic: energy conserved


def _restitution_by_ode(gamma_n: float, v0: float) -> float:
    """The same damped Hertz contact, m* x'' = -4/3 E* sqrt(R*) x^1.5 - gamma_n sqrt(m* E* sqrt(R* x)) x',
    integrated by scipy (an independent code) to 1e-12: the restitution."""
    r_eff, m_eff = R1 * R2 / (R1 + R2), M1 * M2 / (M1 + M2)

    def rhs(t, y):
        x, u = y
        xp = max(x, 0.0)
        a = math.sqrt(r_eff * xp)
        return [u, (-4 / 3 * E_EFF * a * xp - gamma_n * math.sqrt(m_eff * E_EFF * a) * u) / m_eff]

    def leave(t, y):
        return y[0]

    leave.terminal, leave.direction = True, -1
    sol = solve_ivp(rhs, (0, 1e-2), [0.0, v0], events=leave, rtol=1e-12, atol=1e-16, max_step=1e-7)
    return -sol.y_events[0][0][1] / v0


@pytest.mark.parametrize("e_law", [0.3, 0.6, 0.9])
def test_damped_hertz_restitution_against_an_independent_integration(e_law):
    """The engine's restitution is that of the damped Hertz oscillator integrated by scipy, and
    EDEM's damping formula gives the input e (measured: within 1.2e-5 of scipy and of the input
    at e = 0.3, 0.6, 0.9, v0 = 0.5 m/s, dt = 10 ns; the velocity-independent delta^(1/4) damping of
    Tsuji's form with the factor 2 sqrt(5/6))."""
    v0, dt = 0.5, 1e-8
    _, _, e = _collide(e_law, v0, dt)
    e_ode = _restitution_by_ode(_edem_gamma(e_law)[0], v0)
    assert e == pytest.approx(e_ode, rel=2e-4)
    assert e == pytest.approx(e_law, rel=1e-3)


def test_sphere_sliding_on_the_floor_ends_rolling_at_five_sevenths():
    """A sphere launched sliding on the floor with the Hertz–Mindlin law: friction brings it to
    rolling without slip at 5/7 of its speed (a solid sphere, any contact law with a Coulomb
    cap), after the closed-form sliding time 2 v0 / (7 mu g)."""
    g, v0, dt, mu = 9.81, 0.1, 1e-6, 0.3
    r, m = 1.4e-3, 2.0e-5
    e_wall, g_wall = 1.0e8, 4.0e7
    gn, gt = _edem_gamma(0.5)
    law = L.hertz_mindlin_law(e_wall, gn, g_wall, gt, mu)
    z0 = r - (3 * m * g / (4 * e_wall * math.sqrt(r))) ** (2 / 3)  # at rest: 4/3 E* sqrt(R) d^1.5 = m g
    eng = Engine(
        np.array([[0.01, 0.01, z0]]),
        np.array([[v0, 0.0, 0.0]]),
        np.array([r]),
        np.array([m]),
        make_params(dt=dt, gravity=g, lx=0.5, ly=0.5, seed_seed=law, seed_wall=law),
    )
    eng.set_tray(StaticTray())
    t_roll = 2 * v0 / (7 * mu * g)
    eng.run(int(2.0 * t_roll / dt))
    # 0.5 %: the stick transient of the tangential spring, as for the linear law (test_engine)
    assert eng.vel[0, 0] == pytest.approx(5 / 7 * v0, rel=5e-3)
    assert eng.omega[0, 1] * r == pytest.approx(eng.vel[0, 0], rel=5e-3)
    assert abs(eng.pos[0, 2] - z0) < 1e-3 * r  # it stayed on the floor at its static overlap
