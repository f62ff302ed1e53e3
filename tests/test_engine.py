"""Engine: analytic cases and invariants (free flight, rolling, energy, momentum, neighbours)."""

from fractions import Fraction

import numba
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numba import njit

from vibroseed.engine import Engine, SimulationError
from vibroseed.engine import params as P
from vibroseed.engine.contact_laws import fma
from vibroseed.engine.neighbors import (
    brute_force_pairs,
    build_upper_rows,
    wrap_positions,
)

from .conftest import PAPER_SW, M, R, make_params


def test_free_flight_is_exact_parabola():
    dt, g = 1e-5, 9.81
    x0, v0 = np.array([[0.01, 0.01, 0.05]]), np.array([[0.1, -0.05, 0.8]])
    e = Engine(x0, v0, np.array([R]), np.array([M]), make_params(dt=dt, gravity=g))
    n = 5000
    e.run(n)
    t = n * dt
    expect = x0 + v0 * t - 0.5 * g * t * t * np.array([0, 0, 1])
    # velocity Verlet integrates constant acceleration exactly: only rounding remains
    assert np.allclose(e.pos, expect, rtol=0, atol=1e-12)
    assert np.allclose(e.vel, v0 - g * t * np.array([0, 0, 1]), rtol=0, atol=1e-12)


def test_sliding_sphere_ends_rolling_at_five_sevenths():
    g, v0, dt = 9.81, 0.1, 1e-6
    z0 = R - M * g / PAPER_SW[0]  # resting overlap
    e = Engine(
        np.array([[0.01, 0.01, z0]]),
        np.array([[v0, 0.0, 0.0]]),
        np.array([R]),
        np.array([M]),
        make_params(dt=dt, gravity=g, lx=0.5, ly=0.5),
    )
    t_roll = 2 * v0 / (7 * PAPER_SW[4] * g)  # closed form: sliding phase duration
    e.run(int(2.0 * t_roll / dt))
    # 5/7 for a solid sphere; 0.5 %: the tangential spring-dashpot's stick transient
    # leaves an oscillation that damps within ~0.1 ms, far below this
    assert e.vel[0, 0] == pytest.approx(5 / 7 * v0, rel=5e-3)
    assert e.omega[0, 1] * R == pytest.approx(e.vel[0, 0], rel=5e-3)  # rolling: contact point at rest


def _energy(e, kn_ss, kn_sw, g):
    ke = e.kinetic_energy().sum()
    pe = np.sum(e.mass * g * e.pos[:, 2])
    d = e.pos[:, None, :] - e.pos[None, :, :]
    lx, ly = e.params[P.LX], e.params[P.LY]
    d[..., 0] -= lx * np.round(d[..., 0] / lx)
    d[..., 1] -= ly * np.round(d[..., 1] / ly)
    dist = np.sqrt((d**2).sum(-1))
    ov = np.triu(np.clip(e.radius[:, None] + e.radius[None, :] - dist, 0, None), 1)
    el = 0.5 * kn_ss * np.sum(ov**2) + 0.5 * kn_sw * np.sum(np.clip(e.radius - e.pos[:, 2], 0, None) ** 2)
    return ke + pe + el


def test_energy_conserved_without_damping_and_friction(rng):
    ss = (15000.0, 0.0, 0.0, 0.0, 0.0)
    sw = (30000.0, 0.0, 0.0, 0.0, 0.0)
    n, lx = 60, 0.02
    pos = np.column_stack([rng.uniform(0, lx, n), rng.uniform(0, lx, n), np.zeros(n)])
    pos[:, 2] = R + 3.2 * R * np.arange(n) / 8  # a loose column, no initial overlap
    pos[:, :2] = np.array([(i % 4, (i // 4) % 2) for i in range(n)]) * 3.5 * R + 2 * R
    vel = rng.normal(0, 0.3, (n, 3))
    e = Engine(
        pos,
        vel,
        np.full(n, R),
        np.full(n, M),
        make_params(dt=5e-7, gravity=9.81, seed_seed=ss, seed_wall=sw, lx=lx, ly=lx),
    )
    e0 = _energy(e, ss[0], sw[0], 9.81)
    with_pairs = with_floor = 0
    for _ in range(200):
        e.run(100)
        # symplectic integrator: energy error bounded, ~ (omega dt)^2 of the contact energy;
        # 1e-3 of the total is far above that and far below any damping (e = 0.5 would lose ~75 %)
        assert _energy(e, ss[0], sw[0], 9.81) == pytest.approx(e0, rel=1e-3)
        with_pairs += len(e.contact_pairs()) > 0
        with_floor += bool(np.any(e.pos[:, 2] < e.radius))
    # the energy was tested through contacts, of seeds with seeds and with the floor (at the
    # 200 checks: 43 with seed-seed contacts and 6 with a seed on the floor, measured)
    assert with_pairs >= 20 and with_floor >= 3, (with_pairs, with_floor)


def test_momentum_conserved_in_seed_collisions(rng):
    # a cloud of seeds in a periodic box, no gravity, far above the floor: only seed-seed forces
    n, lx = 40, 0.02
    grid = np.array([(i % 4, (i // 4) % 4, i // 16) for i in range(n)], float) * 2.9 * R
    pos = grid + np.array([R, R, 0.05])
    vel = rng.normal(0, 0.5, (n, 3))
    omega = rng.normal(0, 200, (n, 3))
    e = Engine(pos, vel, np.full(n, R), np.full(n, M), make_params(dt=1e-6, lx=lx, ly=lx), omega=omega)
    p0 = (e.mass[:, None] * e.vel).sum(0)
    collided = 0
    for _ in range(20):
        e.run(200)
        collided += len(e.contact_pairs())
        assert np.allclose((e.mass[:, None] * e.vel).sum(0), p0, rtol=0, atol=1e-15)
    assert collided > 0


def _random_packing(rng, n, lx, ly, height):
    return np.column_stack([rng.uniform(0, lx, n), rng.uniform(0, ly, n), rng.uniform(R, height, n)])


@pytest.mark.parametrize("periodic", [True, False])
@pytest.mark.parametrize("seed", [0, 1, 2])
@pytest.mark.parametrize("height", [0.02, 0.004])  # tall: column by column; a thin layer: three columns in one run
# 7 x 6 cells: the periodic image is taken only in the outer cells; 4 x 3: in every cell
@pytest.mark.parametrize("n, lx, ly", [(600, 0.03, 0.025), (200, 0.016, 0.015)])
def test_cell_list_equals_brute_force(periodic, seed, height, n, lx, ly):
    rng = np.random.default_rng(seed)
    skin = 0.3 * R
    pos = _random_packing(rng, n, lx, ly, height)
    radius = rng.uniform(0.8 * R, 1.2 * R, n)
    cap = 64
    nbr = np.zeros((n, cap + 1), np.int32)  # the last column: the build's spare
    nnbr = np.zeros(n, np.int32)
    most = build_upper_rows(pos, radius, lx, ly, periodic, skin, nbr, nnbr)
    assert most <= cap
    got = [(i, int(nbr[i, k])) for i in range(n) for k in range(nnbr[i])]
    assert len(got) == len(set(got))  # no pair twice
    assert set(got) == brute_force_pairs(pos, radius, lx, ly, periodic, skin)  # every pair i < j, once


def test_cell_list_overflow_is_reported():
    rng = np.random.default_rng(5)
    n = 300
    pos = _random_packing(rng, n, 0.02, 0.02, 0.006)
    nbr = np.zeros((n, 3), np.int32)  # a capacity of 2, and the spare column
    nnbr = np.zeros(n, np.int32)
    most = build_upper_rows(pos, np.full(n, R), 0.02, 0.02, True, 0.3 * R, nbr, nnbr)
    assert most > 2  # never silently truncated


def test_wrap_positions():
    pos = np.array([[-0.001, 0.031, 0.0], [0.0305, -0.0301, 1.0]])
    wrap_positions(pos, 0.03, 0.03)
    assert np.all((pos[:, :2] >= 0) & (pos[:, :2] < 0.03))
    assert pos[0, 0] == pytest.approx(0.029) and pos[1, 1] == pytest.approx(0.0299)


def _dense_bed(capacity=16, n=400, steps=3000, slots_per_seed=6, overrides=()):
    from vibroseed.runs.bed_setup import engine_params, insert_seeds
    from vibroseed.scenario import load_scenario

    s = load_scenario(None, [f"bed.seeds={n}", "tray.length=0.02", "tray.width=0.02", *overrides])
    radius = np.full(n, R)
    pos, vel = insert_seeds(s, radius, np.random.default_rng(3))
    e = Engine(pos, vel, radius, np.full(n, M), engine_params(s), capacity=capacity, slots_per_seed=slots_per_seed)
    e.run(steps)
    return e


def test_capacity_overflow_grows_and_changes_nothing():
    # rows of one partner and room for 0.5 pairs per seed: both grow, during stepping too
    # (the bed is still compacting), and no contact is lost on the way
    a = _dense_bed(capacity=1, slots_per_seed=0.5)
    b = _dense_bed(capacity=32, slots_per_seed=10)
    assert a.capacity > 1 and a.slot_capacity > 0.5 * a.n
    assert np.array_equal(a.pos, b.pos) and np.array_equal(a.vel, b.vel)


def test_thread_count_changes_nothing():
    if numba.config.NUMBA_NUM_THREADS < 2:
        pytest.skip("needs 2 threads")
    numba.set_num_threads(1)
    a = _dense_bed()
    numba.set_num_threads(2)
    b = _dense_bed()
    numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)
    # forces are gathered per seed in a fixed order: bitwise identical, not merely close
    assert np.array_equal(a.pos, b.pos) and np.array_equal(a.omega, b.omega)


def test_history_survives_rebuilds():
    # a seed pressed onto another and sheared: a tiny skin forces many rebuilds, a big one none
    def run(skin):
        pos = np.array([[0.01, 0.01, 0.01], [0.01, 0.01, 0.01 + 2 * R - 1e-6]])
        vel = np.array([[0.0, 0.0, 0.0], [0.02, 0.0, 0.0]])
        e = Engine(pos, vel, np.full(2, R), np.full(2, M), make_params(dt=1e-6, skin=skin))
        e.run(400)
        return e

    # 6e-8: a rebuild about every second step (the list is rebuilt when the spread of the
    # displacements, here half the sliding distance either way, reaches half the skin)
    a, b = run(6e-8), run(0.5 * R)
    assert a.rebuilds > 100 and b.rebuilds == 1
    assert np.allclose(a.vel, b.vel, rtol=1e-9, atol=1e-12)
    assert np.allclose(a.omega, b.omega, rtol=1e-9, atol=1e-9)
    assert np.any(a.omega != 0)  # the tangential spring acted


def test_a_bed_moving_as_one_keeps_its_list():
    # the list is rebuilt on the spread of the displacements, not on the displacement itself:
    # seeds flying in formation (same velocity, same gravity) keep it however far they go
    rng = np.random.default_rng(5)
    n = 64
    g = np.stack(np.meshgrid(np.arange(4), np.arange(4), np.arange(4), indexing="ij"), -1).reshape(-1, 3)
    pos = 0.004 + g * 3.0 * R  # apart: no contacts
    vel = np.tile([0.05, -0.03, 1.0], (n, 1))
    e = Engine(
        pos, vel, np.full(n, R), np.full(n, M), make_params(dt=1e-5, gravity=9.81, periodic=False, lx=0.05, ly=0.05)
    )
    e.run(2000)  # 20 mm up: about 160 skins
    assert e.rebuilds == 1 and np.ptp(e.pos[:, 2] - pos[:, 2]) < 1e-12
    # a relative velocity of 2 skins per 1000 steps (each seed +-1 skin) brings rebuilds back: the
    # spread reaches skin/2 every 500 steps
    vel[:, 0] += rng.choice([-1.0, 1.0], n) * 0.3 * R * 2 / (1000 * 1e-5) / 2
    e = Engine(
        pos, vel, np.full(n, R), np.full(n, M), make_params(dt=1e-5, gravity=9.81, periodic=False, lx=0.05, ly=0.05)
    )
    e.run(2000)
    assert 4 <= e.rebuilds - 1 <= 6


def test_list_holds_every_contact_while_the_tray_carries_the_bed():
    # a bed launched and landed by the vibrating tray, checked against brute force after every
    # step: every touching pair is in the list (the list may never have been built with it)
    from vibroseed.engine import SineTray

    e = _dense_bed(n=300, steps=3000)
    e.set_tray(SineTray(0.004, 25.0))
    lx, ly = e.params[P.LX], e.params[P.LY]
    before = e.rebuilds
    touching_seen = 0
    for step in range(1200):
        e.run(1)
        listed = set(zip(e._pair_owners().tolist(), e.up_j[: e.pairs].tolist()))
        touching = brute_force_pairs(e.pos, e.radius, lx, ly, e.params[P.PERIODIC] > 0, 0.0)
        assert touching <= listed, f"step {step}: contacts missing from the list: {touching - listed}"
        touching_seen += len(touching)
    assert touching_seen > 20 * 1200 and e.rebuilds > before  # contacts all along; rebuilds happened


def test_runaway_overlap_stops_with_advice():
    pos = np.array([[0.01 - 1.2 * R, 0.01, 0.01], [0.01 + 1.2 * R, 0.01, 0.01]])
    vel = np.array([[30.0, 0, 0], [-30.0, 0, 0]])
    e = Engine(pos, vel, np.full(2, R), np.full(2, M), make_params(dt=1e-6, skin=R))
    with pytest.raises(SimulationError, match="increase kn|reduce run.timestep"):
        e.run(2000)


def test_unstable_step_gives_nan_or_overlap_message():
    # a step 5x the stability limit: the guard stops it with a message, never silently
    pos = np.array([[0.01, 0.01, R * 0.999]])
    e = Engine(pos, np.zeros((1, 3)), np.array([R]), np.array([M]), make_params(dt=2e-4, gravity=9.81, max_overlap=0.5))
    with pytest.raises(SimulationError, match="timestep"):
        e.run(2000)


def test_pack_refuses_bad_parameters():
    with pytest.raises(ValueError, match="kn must be > 0"):
        make_params(seed_seed=(0.0, 0.1, 1.0, 0.1, 0.2))
    with pytest.raises(ValueError, match="dt"):
        make_params(dt=0.0)


def test_pair_forces_are_exact_mirror_images(rng):
    # each pair is evaluated once and the partner takes the negated force: they cancel to the last bit
    for _ in range(5):
        d = rng.normal(size=3)
        d *= (2 * R - 1e-5) / np.linalg.norm(d)
        pos = np.array([[0.01, 0.01, 0.01], [0.01, 0.01, 0.01]]) + np.vstack([np.zeros(3), d])
        vel = rng.normal(0, 0.01, (2, 3))
        omega = rng.normal(0, 10, (2, 3))
        e = Engine(pos, vel, np.full(2, R), np.full(2, M), make_params(dt=1e-6), omega=omega)
        for _ in range(5):
            e.run(1)
            assert np.any(e.force[0] != 0)
            assert np.array_equal(e.force[0], -e.force[1])
            assert np.array_equal(e.torque[0], e.torque[1])  # equal radii: equal torques


@pytest.mark.parametrize("sides", ["periodic", "walls"])
def test_splitting_a_run_into_calls_changes_nothing(sides):
    # the next step's drift is fused into the force pass and lists are always rebuilt
    # after a drift, so where a run is cut into calls (output, checkpoints) must not matter
    from vibroseed.engine import SineTray
    from vibroseed.runs.bed_setup import build_bed
    from vibroseed.scenario import load_scenario

    s = load_scenario(None, ["bed.seeds=200", "tray.length=0.025", "tray.width=0.025", f'tray.sides="{sides}"'])

    def run(chunks):
        e = build_bed(s)
        e.run(1500)
        e.set_tray(SineTray(s.vibration.amplitude, s.vibration.frequency))
        for c in chunks:
            e.run(c)
        return e

    a = run([2000])
    b = run([1] * 13 + [7] * 41 + [250] * 6 + [200])
    assert a.rebuilds > 20  # rebuilds happen inside the calls and at their edges
    assert np.array_equal(a.pos, b.pos) and np.array_equal(a.vel, b.vel) and np.array_equal(a.omega, b.omega)


def test_packed_rows_and_their_transpose():
    e = _dense_bed(steps=500)
    m = e.pairs
    owner = np.repeat(np.arange(e.n), np.diff(e.up_start))
    j = e.up_j[:m].astype(np.int64)
    assert np.all(j > owner)  # upper rows: higher-numbered partners only
    assert e.slot_on[:m].sum() > 0
    # the lower rows list every slot exactly once, under its partner, partners in increasing order
    seen = np.zeros(m, int)
    for k in range(e.n):
        slots = e.lo_slot[e.lo_start[k] : e.lo_start[k + 1]]
        assert np.all(j[slots] == k)
        assert np.all(np.diff(owner[slots]) > 0)
        seen[slots] += 1
    assert np.all(seen == 1) and e.lo_start[-1] == m
    # the rows are the list of every pair within the skin at the build positions
    from vibroseed.engine import params as P

    half = brute_force_pairs(
        e.pos_build, e.radius, e.params[P.LX], e.params[P.LY], e.params[P.PERIODIC] > 0, e.params[P.SKIN]
    )
    assert len(half) > e.n and set(zip(owner.tolist(), j.tolist())) == half


#: Hertz-Mindlin with both rolling models: the spring-dashpot-slider between seeds, the constant
#: torque on the floor and the side walls (the bench's rapeseed material on the paper's seed)
ROLLING_BED = (
    'seed.preset="rapeseed"',
    "seed.radius=1.4e-3",
    "seed.mass=2e-5",
    "seed.size_distribution.std=0",
    'contact.seed_seed.rolling="sds"',
    'contact.seed_wall.rolling="constant"',
)


@pytest.mark.parametrize(
    "nblock, overrides",
    [(1, ()), (2, ()), (3, ()), (7, ()), (400, ()), (1, ROLLING_BED), (3, ROLLING_BED), (400, ROLLING_BED)],
)
def test_one_sweep_equals_the_two_passes(nblock, overrides):
    # the production sweep (contacts, gather, kick and drift per seed, blocks with deferred seeds)
    # against the two-pass reference: the same arithmetic in the same order, so the same bits,
    # whatever the number of blocks (threads); with rolling resistance too
    from vibroseed.engine.forces import (
        LOWER,
        WALLS,
        contacts_and_kick,
        pair_forces,
        walls_and_kick,
    )

    e = _dense_bed(steps=6000, overrides=overrides)  # walled, landed: some 350 contacts, rows of every length
    assert len(e.contact_pairs()) > 100
    assert e.rolling == bool(overrides)
    records = e._nl.records

    def arrays():
        st = e.state()
        return {
            k: st[k].copy()
            for k in (
                "pos",
                "vel",
                "omega",
                "_vel_pred",
                "_omega_pred",
                "force",
                "torque",
                "floor_fz",
                "wall_xi",
                "slot_on",
                "contact",
                "err",
            )
        }

    def args(a):
        return (
            a["pos"],
            a["vel"],
            a["omega"],
            a["_vel_pred"],
            a["_omega_pred"],
            e.radius,
            e.inv_mass,
            e.inv_inertia,
            e.up_start,
        )

    dt = e.dt
    for drift in (True, False):
        ref, got = arrays(), arrays()
        ref_flags, got_flags = e._flags.copy(), e._flags.copy()  # (rows LOWER and WALLS)
        assert ref_flags[WALLS].any() and not ref_flags[LOWER].any()  # seeds on the walls; lower flags clear
        pair_forces(
            ref["pos"],
            ref["_vel_pred"],
            ref["_omega_pred"],
            e.radius,
            e.inv_mass,
            e.inv_inertia,
            e.up_start,
            e.up_j,
            ref["slot_on"],
            ref_flags,
            ref["contact"],
            e.params,
            dt,
            ref["err"],
            records,
        )
        assert ref_flags[LOWER].any()  # the flags the gather reads
        tail = (e.params, e.tray_z, e.tray_velocity, 0.5 * dt, dt, drift, e.pos_build)
        walls_and_kick(
            *args(ref),
            ref["slot_on"],
            ref_flags,
            ref["contact"],
            e.lo_start,
            e.lo_slot,
            ref["wall_xi"],
            e.walls,
            ref["force"],
            ref["torque"],
            ref["floor_fz"],
            *tail,
            ref["err"],
            e.ext_force,
            e.ext_torque,
            records,
        )
        contacts_and_kick(
            *args(got),
            e.up_j,
            got["slot_on"],
            got_flags,
            got["contact"],
            e.lo_start,
            e.lo_slot,
            got["wall_xi"],
            e.walls,
            got["force"],
            got["torque"],
            got["floor_fz"],
            *tail,
            got["err"],
            e.ext_force,
            e.ext_torque,
            np.zeros(e.n, np.int64),
            np.zeros((2 * nblock, 6)),
            nblock,
            records,
        )
        for k in ref:
            assert np.array_equal(ref[k], got[k]), (drift, k)
        assert not ref_flags[LOWER].any() and not got_flags[LOWER].any()  # each gather clears its flag
        assert np.array_equal(ref_flags, got_flags)
        # a clear wall bit only where the spring is zero (the bit is what lets a seed off the wall skip it)
        zero = np.all(got["wall_xi"] == 0.0, axis=2)
        for w in range(got["wall_xi"].shape[0]):
            assert np.all(zero[w][(got_flags[WALLS] >> w) & 1 == 0])


@njit
def _fma_of(a, b, c):
    return fma(a, b, c)


@settings(max_examples=300, deadline=None)
@given(st.floats(-1e6, 1e6), st.floats(-1e6, 1e6), st.floats(-1e12, 1e12))
def test_fma_rounds_once(a, b, c):
    # the contact law's fused multiply-add: a * b + c computed exactly (rationals), then rounded
    # once to the nearest double (Python's float of a Fraction rounds to nearest, ties to even, as
    # IEEE 754 fma does); no tolerance: a fused multiply-add is exact up to that one rounding
    assert _fma_of(a, b, c) == float(Fraction(a) * Fraction(b) + Fraction(c))


def test_fma_differs_from_two_roundings():
    # a case where rounding the product first loses the answer: (1 + 2^-30)^2 - (1 + 2^-29) is
    # exactly 2^-60, which the unfused a * a - b rounds away to 0
    a = 1.0 + 2.0**-30
    assert a * a - (1.0 + 2.0**-29) == 0.0
    assert _fma_of(a, a, -(1.0 + 2.0**-29)) == 2.0**-60
