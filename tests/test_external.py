"""The engine's seam for external forces (:mod:`vibroseed.engine.external`).

A second provider beside the suction plate, the uniform body force
(:mod:`vibroseed.engine.body_force`: its own module, one overload, one registered class),
plugs into the compiled time loop without touching it: a lone seed in flight then follows the
closed form ``x(t) = x0 + v0 t + a t^2 / 2`` with ``a = F/m - g e_z``, which velocity Verlet integrates
exactly for a constant force (to rounding). Saved states name their provider and restore it;
a state naming an unregistered one is refused by name.
"""

from __future__ import annotations

import numpy as np
import pytest

from vibroseed.engine import Engine, StaticTray
from vibroseed.engine import params as P
from vibroseed.engine.body_force import BodyForce
from vibroseed.engine.external import UnknownProviderError, provider_from_state

from .conftest import make_params

MASS = 2e-4  # [kg]
FORCE = (3e-4, -1e-4, 5e-4)  # [N]


def _lone_seed():
    pos = np.array([[0.05, 0.05, 0.05]])  # 50 mm above the floor: in flight throughout
    eng = Engine(
        pos,
        np.array([[0.01, 0.0, 0.02]]),
        np.array([1e-3]),
        np.array([MASS]),
        make_params(dt=1e-5, gravity=9.81, lx=0.1, ly=0.1),
    )
    eng.set_tray(StaticTray())
    return eng


def test_a_provider_written_outside_the_engine_drives_a_seed_by_the_closed_form():
    eng = _lone_seed()
    eng.set_external(BodyForce(1, FORCE))
    eng.run(1)  # its force is in from the end of this step (the start-up force had none)
    x0, v0 = eng.pos[0].copy(), eng.vel[0].copy()
    steps = 2000
    eng.run(steps)
    t = steps * eng.dt
    a = np.array(FORCE) / MASS - np.array([0.0, 0.0, eng.params[P.GRAVITY]])
    assert eng.pos[0] == pytest.approx(x0 + v0 * t + 0.5 * a * t * t, rel=1e-9, abs=1e-12)
    assert eng.vel[0] == pytest.approx(v0 + a * t, rel=1e-9, abs=1e-12)
    assert np.array_equal(eng.ext_force[0], FORCE)


def test_without_a_provider_the_seed_falls_freely():
    eng = _lone_seed()
    eng.set_external(BodyForce(1, FORCE))
    eng.run(1)
    eng.set_external(None)
    eng.run(1)
    x0, v0 = eng.pos[0].copy(), eng.vel[0].copy()
    eng.run(1000)
    t = 1000 * eng.dt
    g = np.array([0.0, 0.0, eng.params[P.GRAVITY]])
    assert eng.pos[0] == pytest.approx(x0 + v0 * t - 0.5 * g * t * t, rel=1e-9, abs=1e-12)
    assert not np.any(eng.ext_force)


def test_a_state_names_its_provider_and_continues_bit_for_bit():
    eng = _lone_seed()
    eng.set_external(BodyForce(1, FORCE))
    eng.run(100)
    st = eng.state()
    assert st["external"] == BodyForce.name
    again = Engine.from_state(st)
    assert isinstance(again.external, BodyForce)
    eng.run(300)
    again.run(300)
    assert np.array_equal(eng.pos, again.pos) and np.array_equal(eng.vel, again.vel)
    assert Engine.from_state(_lone_seed().state()).external is None


def test_a_state_with_an_unregistered_provider_is_refused_by_name():
    st = {"external": "no_such_provider", "pos": np.zeros((1, 3))}
    with pytest.raises(UnknownProviderError, match="'no_such_provider', which is not registered.*body_force"):
        provider_from_state(st)


def test_a_provider_for_another_number_of_seeds_is_refused():
    with pytest.raises(ValueError, match="made for 3 seeds, the engine has 1"):
        _lone_seed().set_external(BodyForce(3, FORCE))
