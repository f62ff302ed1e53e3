"""Making a seed bed: seed sizes, insertion without overlap, settling at rest.

Seeds are placed on a loose lattice (spacing 2.2 r_max, random jitter and
small random velocities from the scenario's ``run.random_seed``) above the
floor and fall onto the tray at rest. The bed counts as settled when the
mean kinetic energy per seed (translation and rotation) drops below
``run.settle_energy_ratio * m g r`` (default 1e-4: an rms speed of about
1.6 mm/s for the paper's seed) in two consecutive checks 5 ms apart.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from vibroseed.engine import DynamicTray, Engine, SimulationError, SineTray, StaticTray
from vibroseed.engine import params as P
from vibroseed.runs.mesh_setup import check_start_overlaps, mesh_walls, no_analytic_tray
from vibroseed.scenario import GRAVITY, Scenario, max_radius, min_radius, n_seeds

SETTLE_CHECK = 5.0e-3  # s between kinetic-energy checks while settling
LATTICE_SPACING = 2.2  # lattice pitch in units of the largest radius


def seed_sizes(s: Scenario, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Radii [m] and masses [kg] of all seeds; one material, so m ~ r^3."""
    n = n_seeds(s)
    r0 = s.seed.radius
    sd = s.seed.size_distribution
    if sd is None:
        radius = np.full(n, r0)
    elif sd.kind == "table":
        w = np.asarray(sd.weights or [1.0] * len(sd.radii), dtype=float)
        radius = rng.choice(np.asarray(sd.radii), size=n, p=w / w.sum())
    else:
        lo = sd.min_radius if sd.min_radius is not None else r0 - 3 * sd.std
        hi = sd.max_radius if sd.max_radius is not None else r0 + 3 * sd.std
        radius = np.clip(rng.normal(r0, sd.std, size=n), lo, hi)
    mass = s.seed_mass * (radius / r0) ** 3
    return radius, mass


def insert_seeds(s: Scenario, radius: np.ndarray, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Non-overlapping lattice positions above the floor and small random velocities."""
    n = len(radius)
    rmax = max_radius(s)
    a = LATTICE_SPACING * rmax
    lx, ly = s.tray.length, s.tray.width
    if s.tray.sides == "periodic":
        nx, ny = max(1, int(lx / a)), max(1, int(ly / a))
        xs, ys = (np.arange(nx) + 0.5) * lx / nx, (np.arange(ny) + 0.5) * ly / ny
    else:
        nx, ny = max(1, int((lx - 2 * rmax) / a) + 1), max(1, int((ly - 2 * rmax) / a) + 1)
        xs = rmax * 1.05 + np.arange(nx) * (lx - 2.1 * rmax) / max(nx - 1, 1)
        ys = rmax * 1.05 + np.arange(ny) * (ly - 2.1 * rmax) / max(ny - 1, 1)
        if nx == 1:
            xs = np.array([lx / 2])
        if ny == 1:
            ys = np.array([ly / 2])
    # the lattice's first n sites, filled from the bottom (layer by layer, row by row in y, x
    # fastest), computed site by site: never the whole lattice of a large tray
    site = np.arange(n)
    per_layer = nx * ny
    grid = np.column_stack(
        [xs[site % nx], ys[(site % per_layer) // nx], rmax * 1.1 + a * (site // per_layer).astype(float)]
    )
    # number the seeds slab by slab along x: each thread's contiguous share of seeds is then
    # a full-height slab of the bed (balanced work) whose neighbours are near in memory
    grid = grid[np.lexsort((grid[:, 2], grid[:, 1], grid[:, 0]))]
    jitter = 0.1 * (a - 2 * rmax)
    pos = grid + rng.uniform(-jitter, jitter, size=(n, 3))
    pos[:, 2] = np.maximum(pos[:, 2], radius * 1.01)
    vel = rng.normal(0.0, 0.02, size=(n, 3))
    return pos, vel


def engine_params(s: Scenario) -> np.ndarray:
    """The kernel parameter vector for a scenario (tray at rest)."""
    return P.pack(
        dt=s.run.timestep,
        gravity=GRAVITY,
        lx=s.tray.length,
        ly=s.tray.width,
        periodic=s.tray.sides == "periodic",
        clamp=s.contact.clamp_normal_force,
        max_overlap=s.run.max_overlap,
        skin=s.run.skin * max_radius(s),
        seed_seed=s.pair_law("seed_seed"),
        seed_wall=s.pair_law("seed_wall"),
        seed_side_wall=s.pair_law("seed_side_wall"),
        seed_plate=s.pair_law("seed_plate"),
    )


def vibrating_tray(s: Scenario) -> SineTray | DynamicTray:
    """The tray motion of a scenario: prescribed, or dynamic when ``tray.mass`` is given."""
    f, a = s.vibration.frequency, s.vibration.amplitude
    if s.tray.mass is None:
        return SineTray(a, f)
    return DynamicTray.from_suspension(a, f, s.tray.mass, s.tray.suspension_frequency, s.tray.suspension_damping_ratio)


def check_timestep(s: Scenario) -> None:
    """Refuse a step at or above the stability limit of either pair type."""
    for rep in s.contact_reports():
        if s.run.timestep >= rep.critical_timestep:
            raise SimulationError(
                f"run.timestep = {s.run.timestep:g} s is unstable for {rep.pair} contacts: the "
                f"limit is {rep.critical_timestep:.3g} s; use at most {rep.advised_timestep:.3g} s "
                "(advised) or stiffen less"
            )
    # a lone seed of the smallest radius at rest on the floor: its weight compresses the contact
    r_min = min_radius(s)
    m_min = s.seed_mass * (r_min / s.seed.radius) ** 3
    sag = s.static_overlap("seed_wall", m_min * GRAVITY, r_min)
    if sag > s.run.max_overlap * r_min:
        stiffer = (
            f"kn above {m_min * GRAVITY / (s.run.max_overlap * r_min):.3g} N/m"
            if s.pair_model("seed_wall").name == "linear"
            else "a stiffer seed material (seed.material's modulus)"
        )
        raise SimulationError(
            f"seed.radius = {s.seed.radius:g} m: a seed of {r_min:g} m at rest on the floor overlaps it "
            f"by its weight, {sag:.3g} m = {sag / r_min:.3g} radii (contact.seed_wall), more than "
            f"run.max_overlap = {s.run.max_overlap:g}; allowed: a larger seed, a stiffer contact "
            f"({stiffer}) or a lighter one"
        )
    if s.tray.mass is not None:
        period = 1.0 / s.tray.suspension_frequency
        if s.run.timestep > period / 50.0:
            raise SimulationError(
                f"run.timestep = {s.run.timestep:g} s resolves the suspension's period "
                f"(tray.suspension_frequency = {s.tray.suspension_frequency:g} Hz) in fewer than 50 "
                "steps: lower tray.suspension_frequency or run.timestep"
            )


def build_bed(s: Scenario) -> Engine:
    """Seeds inserted above the tray at rest, ready to settle; the scenario's meshes installed
    (:mod:`vibroseed.runs.mesh_setup`)."""
    check_timestep(s)
    rng = np.random.default_rng(s.run.random_seed)
    radius, mass = seed_sizes(s, rng)
    pos, vel = insert_seeds(s, radius, rng)
    eng = Engine(pos, vel, radius, mass, engine_params(s))
    eng.set_tray(StaticTray())
    walls = mesh_walls(s, eng.n)
    if walls is not None:
        if s.tray.sides == "mesh":
            eng.set_walls(no_analytic_tray(float(walls.arrays.guard[0])))
        check_start_overlaps(eng, walls)
        eng.set_external(walls)
    return eng


def settle(
    eng: Engine,
    s: Scenario,
    progress: Callable[[float, str], None] | None = None,
    advance: Callable[[Engine, int], None] | None = None,
) -> float:
    """Step the bed with the tray at rest until it is settled; returns the time taken [s].
    ``advance(eng, nsteps)`` makes the steps (default ``eng.run``; the Warp backend's otherwise)."""
    threshold = s.run.settle_energy_ratio * s.seed_mass * GRAVITY * s.seed.radius
    chunk = max(1, int(round(SETTLE_CHECK / s.run.timestep)))
    max_steps = int(math.ceil(s.run.settle / s.run.timestep))
    below = 0
    ke = math.inf
    while eng.step_count < max_steps:
        if advance is None:
            eng.run(min(chunk, max_steps - eng.step_count))
        else:
            advance(eng, min(chunk, max_steps - eng.step_count))
        ke = float(np.mean(eng.kinetic_energy()))
        below = below + 1 if ke < threshold else 0
        if progress is not None:
            progress(eng.step_count / max_steps, f"settling: KE/seed {ke:.2e} J (target {threshold:.1e})")
        if below >= 2:
            return eng.time
    raise SimulationError(
        f"the bed did not settle within run.settle = {s.run.settle} s: kinetic energy per seed "
        f"{ke:.3g} J is above {threshold:.3g} J (run.settle_energy_ratio = "
        f"{s.run.settle_energy_ratio} x m g r). Increase run.settle or run.settle_energy_ratio."
    )
