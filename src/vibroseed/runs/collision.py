"""Single collisions simulated with the engine, measured against contact theory.

:func:`measure_collision` runs one normal collision (a seed dropped onto the
floor, or two seeds head on) with the real :class:`~vibroseed.engine.Engine`
at a chosen step, with gravity off so that only the contact law acts, and
measures the restitution (separation over approach speed) and the contact
duration (first to last instant of overlap, or of non-zero force for the
clamped law, located to a fraction of a step by linear interpolation).
Repeating it with the contact starting at different fractions of a step
shows the spread of a discretisation error, which the paper's step (about
8 steps per contact) makes large.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from vibroseed.engine import Engine
from vibroseed.engine import params as P

IMPACT_SPEED = 0.5  # m/s: about the seeds' speed at the paper's operating point


@dataclass(frozen=True)
class CollisionMeasurement:
    pair: str
    timestep: float
    impact_speed: float
    restitution: float
    contact_time: float

    def as_dict(self) -> dict:
        return asdict(self)


def _engine_params(pair_params, dt, clamp):
    return P.pack(
        dt=dt,
        gravity=0.0,
        lx=0.05,
        ly=0.05,
        periodic=True,
        clamp=clamp,
        max_overlap=0.5,
        skin=1e-4,
        seed_seed=pair_params,
        seed_wall=pair_params,
    )


def measure_collision(
    pair: str,
    pair_params,
    radius: float,
    mass: float,
    dt: float,
    clamp: bool = False,
    phase: float = 0.0,
    impact_speed: float = IMPACT_SPEED,
) -> CollisionMeasurement:
    """One normal collision of ``pair`` ('seed_wall' or 'seed_seed').

    ``pair_params`` is (kn, cn, kt, ct, mu); ``phase`` in [0, 1) shifts the
    start so that the contact begins that fraction of a step later.
    """
    if pair not in ("seed_wall", "seed_seed"):
        raise ValueError(f"pair = {pair!r}: allowed 'seed_wall', 'seed_seed'")
    v = impact_speed
    approach_steps = 10
    if pair == "seed_wall":
        gap = v * dt * (approach_steps + phase)
        pos = np.array([[0.025, 0.025, radius + gap]])
        vel = np.array([[0.0, 0.0, -v]])
        rad, m = np.array([radius]), np.array([mass])
    else:  # each seed at v/2 towards the other: closing speed v
        gap = 0.5 * v * dt * (approach_steps + phase)
        pos = np.array([[0.025 - radius - gap, 0.025, 0.01], [0.025 + radius + gap, 0.025, 0.01]])
        vel = np.array([[0.5 * v, 0.0, 0.0], [-0.5 * v, 0.0, 0.0]])
        rad, m = np.array([radius, radius]), np.array([mass, mass])
    eng = Engine(pos, vel, rad, m, _engine_params(tuple(pair_params), dt, clamp))

    kn, cn = pair_params[0], pair_params[1]

    def gap_and_force():
        """Gap [m], normal force of the law before any clamping [N], closing speed [m/s]."""
        if pair == "seed_wall":
            g, closing = eng.pos[0, 2] - radius, -eng.vel[0, 2]
        else:
            g, closing = eng.pos[1, 0] - eng.pos[0, 0] - 2 * radius, eng.vel[0, 0] - eng.vel[1, 0]
        return g, (-kn * g + cn * closing) if g < 0.0 else 0.0, closing

    m_eff = mass if pair == "seed_wall" else mass / 2
    tc_est = np.pi / np.sqrt(kn / m_eff)
    t_start = t_end = None
    prev_g, prev_f, _ = gap_and_force()
    max_steps = approach_steps + 10 + int(10 * tc_est / dt)
    for _ in range(max_steps):
        t0 = eng.time
        eng.run(1)
        g, f, closing = gap_and_force()
        if t_start is None and g < 0.0 <= prev_g:
            t_start = t0 + dt * prev_g / (prev_g - g)
        if t_start is not None and t_end is None:
            if clamp:
                # the clamped force ends the contact when it returns to zero
                if f <= 0.0 < prev_f:
                    t_end = t0 + dt * prev_f / (prev_f - f) if prev_f != f else t0 + dt
            elif g >= 0.0 > prev_g:
                t_end = t0 + dt * (-prev_g) / (g - prev_g)
        if t_end is not None and g > 0.0:
            break
        prev_g, prev_f = g, f
    if t_start is None or t_end is None:
        raise RuntimeError(f"{pair} collision at dt = {dt} did not complete")
    return CollisionMeasurement(pair, dt, v, -closing / v, t_end - t_start)


def measure_spread(
    pair: str, pair_params, radius: float, mass: float, dt: float, clamp: bool = False, phases: int = 16
) -> dict:
    """Restitution and contact time over ``phases`` contact-start offsets within a step.

    Offsets are the midpoints ``(k + 1/2) / phases``: a contact that begins
    exactly on a step (offset 0, an event of measure zero in a real bed) is
    registered one step early by rounding, with the full dashpot force.
    """
    ms = [measure_collision(pair, pair_params, radius, mass, dt, clamp, (k + 0.5) / phases) for k in range(phases)]
    e = np.array([m.restitution for m in ms])
    tc = np.array([m.contact_time for m in ms])
    return {
        "pair": pair,
        "timestep": dt,
        "impact_speed": IMPACT_SPEED,
        "phases": phases,
        "restitution_mean": float(e.mean()),
        "restitution_min": float(e.min()),
        "restitution_max": float(e.max()),
        "contact_time_mean": float(tc.mean()),
        "contact_time_min": float(tc.min()),
        "contact_time_max": float(tc.max()),
    }


def contact_study(s, measure: bool = False, phases: int = 16) -> dict:
    """What ``contact.json`` holds: the force-law variant, the mass convention and, per pair,
    the :class:`vibroseed.physics.contact_theory.PairReport` (and with ``measure`` the engine's collisions
    over ``phases`` contact-start offsets, :func:`measure_spread`)."""
    reports = [r.as_dict() for r in s.contact_reports()]
    if measure:
        for rep in reports:
            if s.pair_model(rep["pair"]).name != "linear":
                rep["measured"] = {"skipped": "the step-phase measurement models the linear law only"}
                continue
            rep["measured"] = measure_spread(
                rep["pair"],
                s.pair_parameters(rep["pair"]),
                s.seed.radius,
                s.seed_mass,
                s.run.timestep,
                s.contact.clamp_normal_force,
                phases,
            )
    out = {
        "clamp_normal_force": s.contact.clamp_normal_force,
        "damping_mass": s.contact.damping_mass,
        "pairs": reports,
        "input_warnings": s.input_warnings(),
    }
    if s.meshes:  # the step a moving mesh allows (no seed passes into it between two steps)
        from vibroseed.runs.mesh_setup import mesh_step_advice

        out["meshes"] = mesh_step_advice(s)
    return out
