"""Triangle-mesh walls (issue 24): closest points, one contact per real contact, the analytic
plane's forces on a flat mesh, edge and vertex contacts against their closed forms, history
across triangles, moving meshes' surface velocity, and a mesh floor in the engine."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vibroseed.engine import Engine
from vibroseed.engine import params as P
from vibroseed.engine.contact_laws import linear_law
from vibroseed.engine.mesh_walls import MeshMotion, MeshWall, MeshWalls, motion_table, table_pose
from vibroseed.engine.tray import DynamicTray, SineTray
from vibroseed.engine.triangles import (
    EDGE_AB,
    FACE,
    VERTEX_A,
    MeshError,
    closest_point_on_triangle,
    mesh_topology,
    open_edges,
)
from vibroseed.engine.walls import PlaneWall

R = 1.4e-3  # seed radius [m]
MASS = 2e-5  # [kg]
KN = 1.0e4  # [N/m]


def _params(law, **kw):
    return P.pack(
        dt=1e-5,
        gravity=9.81,
        lx=0.1,
        ly=0.1,
        periodic=False,
        clamp=True,
        max_overlap=0.5,
        skin=0.3e-3,
        seed_seed=law,
        seed_wall=law,
        **kw,
    )


def _grid_square(side: float, cells: int, z: float = 0.0):
    """A flat square ``[0, side]^2`` at height z, cut into ``cells x cells`` squares of two triangles."""
    xs = np.linspace(0.0, side, cells + 1)
    gx, gy = np.meshgrid(xs, xs, indexing="ij")
    verts = np.column_stack([gx.ravel(), gy.ravel(), np.full(gx.size, z)])
    idx = lambda i, j: i * (cells + 1) + j  # noqa: E731
    faces = []
    for i in range(cells):
        for j in range(cells):
            faces.append((idx(i, j), idx(i + 1, j), idx(i + 1, j + 1)))
            faces.append((idx(i, j), idx(i + 1, j + 1), idx(i, j + 1)))
    return verts, np.array(faces)


def _cube(lo: float, hi: float):
    v = np.array([[x, y, z] for x in (lo, hi) for y in (lo, hi) for z in (lo, hi)], dtype=float)
    quads = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    faces = [f for a, b, c, d in quads for f in ((a, b, c), (a, c, d))]
    return v, np.array(faces)


def _walls(verts, faces, law, motion=None, n=1):
    return MeshWalls(n, [MeshWall("test", verts, faces, law, motion or MeshMotion())], reach=R)


def _one(walls, x, law_p, vel=(0.0, 0.0, 0.0), omega=(0.0, 0.0, 0.0), t=0.0, dt_hist=0.0):
    f, m, err = walls.evaluate(
        np.array([x]), np.array([vel]), np.array([omega]), np.array([R]), np.array([MASS]), law_p, t, dt_hist
    )
    assert err[0] == 0
    return f[0], m[0], np.count_nonzero(walls.arrays.slot_mesh[0] >= 0)


# -- closest point ------------------------------------------------------------------------------
def _closest_reference(p, a, b, c):
    """The nearest point of triangle abc: the plane's projection if inside, else the nearest of
    the three edges' clamped projections (independent of Ericson's regions)."""
    n = np.cross(b - a, c - a)
    n /= np.linalg.norm(n)
    q = p - np.dot(p - a, n) * n
    m = np.column_stack([b - a, c - a])
    uv, *_ = np.linalg.lstsq(m, q - a, rcond=None)
    if uv[0] >= 0 and uv[1] >= 0 and uv.sum() <= 1:
        return q
    best = None
    for s, e in ((a, b), (b, c), (c, a)):
        w = np.clip(np.dot(p - s, e - s) / np.dot(e - s, e - s), 0.0, 1.0)
        cand = s + w * (e - s)
        if best is None or np.linalg.norm(p - cand) < np.linalg.norm(p - best):
            best = cand
    return best


def test_closest_point_matches_an_independent_construction():
    rng = np.random.default_rng(7)
    for _ in range(3000):
        a, b, c, p = rng.normal(size=(4, 3))
        qx, qy, qz, _ = closest_point_on_triangle(*p, *a, *b, *c)
        np.testing.assert_allclose([qx, qy, qz], _closest_reference(p, a, b, c), atol=1e-12)


def test_closest_point_features():
    a, b, c = np.eye(3)[[0, 1, 2]] * 0 + np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], dtype=float)
    assert closest_point_on_triangle(0.2, 0.2, 1.0, *a, *b, *c)[3] == FACE
    assert closest_point_on_triangle(0.5, -1.0, 1.0, *a, *b, *c)[3] == EDGE_AB
    assert closest_point_on_triangle(-1.0, -1.0, 1.0, *a, *b, *c)[3] == VERTEX_A


# -- topology and bad meshes --------------------------------------------------------------------
def test_topology_of_a_cube_is_closed_and_of_a_square_open():
    v, f = _cube(0.0, 1.0)
    assert open_edges(mesh_topology(v, f)) == 0
    v, f = _grid_square(1.0, 2)
    assert open_edges(mesh_topology(v, f)) == 8


def test_degenerate_and_non_manifold_meshes_are_refused():
    v = np.array([[0, 0, 0], [1, 0, 0], [2, 0, 0]], dtype=float)
    with pytest.raises(MeshError, match="no area"):
        mesh_topology(v, np.array([[0, 1, 2]]))
    v = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1]], dtype=float)
    with pytest.raises(MeshError, match="shared by 3 triangles"):
        mesh_topology(v, np.array([[0, 1, 2], [0, 1, 3], [0, 1, 4]]))


# -- a flat mesh is the analytic plane ------------------------------------------------------------
LAW = linear_law(KN, 0.0, 0.5 * KN, 0.0, 0.5)


@pytest.mark.parametrize("cells", [1, 4, 10])
def test_flat_mesh_touches_once_with_the_plane_force_everywhere(cells):
    """Over faces, shared edges, diagonals and vertices of a tessellated square, a seed feels one
    contact with the plane's normal and overlap (the linear law: f = kn delta, exactly)."""
    side = 0.02
    verts, faces = _grid_square(side, cells)
    walls = _walls(verts, faces, LAW)
    p = _params(LAW)
    h = side / cells
    rng = np.random.default_rng(cells)
    points = [(x, y) for x in np.arange(1, cells) * h for y in np.arange(1, cells) * h]  # vertices
    points += [(x + 0.5 * h, y) for x, y in points]  # edges
    points += [(x + 0.3 * h, y + 0.3 * h) for x, y in points]  # diagonals, faces
    points += [tuple(rng.uniform(0.2 * side, 0.8 * side, 2)) for _ in range(100)]
    points += [(0.5 * side, 0.5 * side)]
    for x, y in points:
        for delta in (1e-7, 1e-5, 2e-4):
            f, m, contacts = _one(walls, (x, y, R - delta), p)
            assert contacts == 1, (x, y, delta)
            np.testing.assert_allclose(f, [0.0, 0.0, KN * delta], rtol=1e-9, atol=1e-12 * KN * R)
            np.testing.assert_allclose(m, 0.0, atol=1e-15)
            f, _, contacts = _one(walls, (x, y, -(R - delta)), p)  # from below: the mesh is two-sided
            assert contacts == 1
            np.testing.assert_allclose(f, [0.0, 0.0, -KN * delta], rtol=1e-9, atol=1e-12 * KN * R)


def test_a_seed_off_the_mesh_or_above_it_feels_nothing():
    verts, faces = _grid_square(0.02, 4)
    walls = _walls(verts, faces, LAW)
    p = _params(LAW)
    for x in ((0.01, 0.01, R + 1e-9), (0.05, 0.01, 0.0), (-0.01, -0.01, 0.0), (0.01, 0.01, 0.5)):
        f, _, contacts = _one(walls, x, p)
        assert contacts == 0 and not np.any(f)


# -- edges and vertices against their closed forms ------------------------------------------------
def test_convex_edge_contact_has_the_closed_form_normal_and_overlap():
    """A roof ridge along y at height 1 mm (two faces sloping down at 30 degrees): a seed beside
    the ridge, nearer the edge than either face, touches the edge only."""
    s = math.tan(math.radians(30.0))
    w = 0.01
    verts = np.array([[0, -w, 1e-3], [0, w, 1e-3], [w, -w, 1e-3 - s * w], [w, w, 1e-3 - s * w],
                      [-w, -w, 1e-3 - s * w], [-w, w, 1e-3 - s * w]], dtype=float)  # fmt: skip
    faces = np.array([[0, 2, 3], [0, 3, 1], [0, 1, 5], [0, 5, 4]])
    walls = _walls(verts, faces, LAW)
    p = _params(LAW)
    for ang in (0.0, 15.0, -25.0, 29.0):  # the edge's cone: +-30 deg about the vertical
        d = R - 3e-5
        u = np.array([math.sin(math.radians(ang)), 0.0, math.cos(math.radians(ang))])
        centre = np.array([0.0, 0.002, 1e-3]) + d * u
        f, _, contacts = _one(walls, centre, p)
        assert contacts == 1, ang
        np.testing.assert_allclose(f, KN * (R - d) * u, rtol=1e-9, atol=1e-12)


def test_vertex_contact_has_the_closed_form_normal_and_overlap():
    """The apex of a square pyramid: a seed above it, off the axis inside the apex's cone."""
    apex = np.array([0.0, 0.0, 2e-3])
    base = [np.array([x, y, 0.0]) for x, y in ((0.01, 0), (0, 0.01), (-0.01, 0), (0, -0.01))]
    verts = np.array([apex, *base])
    faces = np.array([[0, 1, 2], [0, 2, 3], [0, 3, 4], [0, 4, 1]])
    walls = _walls(verts, faces, LAW)
    p = _params(LAW)
    for u in (np.array([0.0, 0.0, 1.0]), np.array([0.1, 0.05, 1.0]), np.array([-0.12, 0.08, 1.0])):
        u = u / np.linalg.norm(u)
        d = R - 5e-5
        f, _, contacts = _one(walls, apex + d * u, p)
        assert contacts == 1
        np.testing.assert_allclose(f, KN * (R - d) * u, rtol=1e-9, atol=1e-12)


def test_a_seed_in_a_box_corner_touches_three_faces():
    verts, faces = _cube(0.0, 0.01)
    walls = _walls(verts, faces, LAW)
    p = _params(LAW)
    d = R - 1e-5
    f, _, contacts = _one(walls, (d, d, d), p)
    assert contacts == 3
    np.testing.assert_allclose(f, KN * 1e-5 * np.ones(3), rtol=1e-9)
    f, _, contacts = _one(walls, (0.005, d, 0.005), p)  # on a face, away from edges
    assert contacts == 1
    np.testing.assert_allclose(f, [0.0, KN * 1e-5, 0.0], rtol=1e-9, atol=1e-12)


# -- history, motion --------------------------------------------------------------------------------
def test_spring_follows_a_seed_sliding_across_triangles():
    """A seed sliding over a finely cut square grows the same tangential spring as over one
    made of two triangles, step by step, though it crosses many edges and vertices."""
    p = _params(LAW)
    dt = 1e-5
    coarse = _walls(*_grid_square(0.02, 1), LAW)
    fine = _walls(*_grid_square(0.02, 16), LAW)
    v = np.array([0.02, 0.013, 0.0])  # slides diagonally across edges and vertices
    x0 = np.array([0.004, 0.004, R - 2e-5])
    for s in range(400):
        x = x0 + v * s * dt
        f_c, _, n_c = _one(coarse, x, p, vel=v, dt_hist=dt)
        f_f, _, n_f = _one(fine, x, p, vel=v, dt_hist=dt)
        assert n_c == n_f == 1
        np.testing.assert_allclose(f_f, f_c, rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(fine.arrays.slot_xi[0, 0], coarse.arrays.slot_xi[0, 0], rtol=1e-9, atol=1e-15)
    assert abs(coarse.arrays.slot_xi[0, 0, 0]) > 0.0


def test_a_turning_mesh_drags_with_its_surface_speed():
    """A flat disc turning about z at Omega: a seed at rest on it at radius rho feels the
    tangential dashpot of the relative velocity Omega x rho (kt = 0, no Coulomb cap)."""
    ct = 0.3
    law = linear_law(KN, 0.0, 0.0, ct, 1e6)
    p = _params(law)
    spin = 5.0
    verts, faces = _grid_square(0.04, 8)
    verts = verts - np.array([0.02, 0.02, 0.0])
    walls = _walls(verts, faces, law, MeshMotion(axis=(0.0, 0.0, 1.0), spin=spin))
    t = 0.137
    x = np.array([0.01 * math.cos(0.4), 0.01 * math.sin(0.4), R - 1e-5])
    f, _, contacts = _one(walls, x, p, t=t)
    assert contacts == 1
    surface = spin * np.array([-x[1], x[0], 0.0])
    np.testing.assert_allclose(f[:2], ct * surface[:2], rtol=1e-9)


def test_a_vibrating_mesh_is_where_its_sine_puts_it():
    p = _params(LAW)
    amp, freq, phase = 1e-3, 20.0, 0.3
    verts, faces = _grid_square(0.02, 2)
    walls = _walls(verts, faces, LAW, MeshMotion(direction=(0.0, 0.0, 1.0), amplitude=amp, frequency=freq, phase=phase))
    for t in (0.0, 0.004, 0.011):
        zm = amp * math.sin(2 * math.pi * freq * t + phase)
        f, _, _ = _one(walls, (0.01, 0.01, zm + R - 1e-5), p, t=t)
        np.testing.assert_allclose(f[2], KN * 1e-5, rtol=1e-6)


# -- in the engine: a mesh floor carried by the tray is the analytic floor -------------------------
def _engine(law_p, z0):
    return Engine(np.array([[0.01, 0.01, z0]]), np.zeros((1, 3)), np.array([R]), np.array([MASS]), law_p)


@pytest.mark.parametrize("dynamic", [False, True])
def test_a_mesh_floor_on_the_tray_bounces_a_seed_as_the_analytic_floor(dynamic):
    """One seed on a tray vibrating at Gamma > 1: its orbit over 0.3 s on a mesh floor carried by
    the tray equals that on the analytic floor (the floor moved far below, fixed). On a dynamic
    tray five times the seed's mass the seed's impacts move the tray, through the mesh's
    reaction as through the floor's: the tray's motion is the same too."""
    law = linear_law(2e3, 0.02, 1e3, 0.0, 0.5)
    p = _params(law)
    a = _engine(p, 3e-3)
    b = _engine(p, 3e-3)
    tray_mass, wn = 5.0 * MASS, 2 * math.pi * 40.0  # a suspension tuned to 40 Hz, 5 % of critical damping
    tray = DynamicTray(2e-3, 15.0, tray_mass, tray_mass * wn**2, 0.1 * tray_mass * wn) if dynamic else None
    for e in (a, b):
        e.set_tray(tray if dynamic else SineTray(2e-3, 15.0))
    b.set_walls([PlaneWall((0.0, 0.0, 1.0), -1.0, "far floor", moves_with_tray=False)])
    verts, faces = _grid_square(0.02, 6)
    b.set_external(MeshWalls(1, [MeshWall("tray", verts, faces, law, MeshMotion(with_tray=True))], R))
    zs_a, zs_b, tz_a, tz_b, ts = [], [], [], [], []
    for _ in range(300):
        a.run(100)
        b.run(100)
        zs_a.append(a.pos[0, 2])
        zs_b.append(b.pos[0, 2])
        tz_a.append(a.tray_z)
        tz_b.append(b.tray_z)
        ts.append(a.time)
    zs_a, zs_b = np.array(zs_a), np.array(zs_b)
    assert zs_a.max() > R + 1e-3  # it flies
    np.testing.assert_allclose(zs_b, zs_a, rtol=0.0, atol=1e-9)
    np.testing.assert_allclose(tz_b, tz_a, rtol=0.0, atol=1e-9)
    if dynamic:  # the seed's impacts moved the tray off the empty tray's sine
        empty = 2e-3 * np.sin(2 * math.pi * 15.0 * np.array(ts))
        assert np.max(np.abs(np.array(tz_a) - empty)) > 1e-5


# -- motion tables -------------------------------------------------------------------------------
def _analytic_rows(n=401, span=1.0, spin=3.0, amp=2e-3, w=2 * math.pi * 2.0):
    t = np.linspace(0.0, span, n)
    return np.column_stack(
        [t, amp * np.sin(w * t), np.zeros(n), 1e-3 * t, np.zeros(n), np.zeros(n), spin * t]
    )  # fmt: skip


def test_a_motion_table_reproduces_the_motion_it_samples():
    """A table sampled from a sine translation and a turn about z at constant speed gives, between
    its knots, the motion itself: position, velocity, orientation and angular velocity."""
    spin, amp, w = 3.0, 2e-3, 2 * math.pi * 2.0
    tab = motion_table(_analytic_rows(spin=spin, amp=amp, w=w))
    for t in np.linspace(0.013, 0.987, 37):
        x, y, z, vx, vy, vz, qw, qx, qy, qz, wx, wy, wz = table_pose(tab, 0, len(tab), False, float(t))
        np.testing.assert_allclose([x, y, z], [amp * math.sin(w * t), 0.0, 1e-3 * t], atol=2e-9)
        np.testing.assert_allclose([vx, vy, vz], [amp * w * math.cos(w * t), 0.0, 1e-3], atol=2e-5)
        np.testing.assert_allclose([qw, qz], [math.cos(spin * t / 2), math.sin(spin * t / 2)], atol=1e-7)
        np.testing.assert_allclose([wx, wy, wz], [0.0, 0.0, spin], rtol=1e-4, atol=1e-9)


def test_a_motion_table_is_smooth_at_its_knots_and_holds_or_repeats_at_its_ends():
    tab = motion_table(_analytic_rows(n=9))
    eps = 1e-9
    for t in tab[1:-1, 0]:
        a = np.array(table_pose(tab, 0, len(tab), False, float(t - eps)))
        b = np.array(table_pose(tab, 0, len(tab), False, float(t + eps)))
        np.testing.assert_allclose(a, b, atol=1e-6)  # C1: position and rate continuous
    before = table_pose(tab, 0, len(tab), False, -0.5)
    np.testing.assert_allclose(before[:3], tab[0, 1:4], atol=1e-15)
    assert before[3:6] == (0.0, 0.0, 0.0) and before[10:] == (0.0, 0.0, 0.0)
    # a closed loop: a full turn and back to the start
    t = np.linspace(0.0, 1.0, 41)
    rows = np.column_stack([t, 1e-3 * np.sin(2 * math.pi * t), 0 * t, 0 * t, 0 * t, 0 * t, 2 * math.pi * t])
    loop = motion_table(rows, repeat=True)
    for s in (0.1, 0.37, 0.9):
        np.testing.assert_allclose(
            np.abs(table_pose(loop, 0, len(loop), True, s)),
            np.abs(table_pose(loop, 0, len(loop), True, s + 2.0)),
            atol=1e-12,
        )


def test_bad_motion_tables_are_refused():
    rows = _analytic_rows(n=5)
    with pytest.raises(ValueError, match="increase strictly"):
        motion_table(rows[::-1])
    with pytest.raises(ValueError, match="at least two"):
        motion_table(rows[:1])
    with pytest.raises(ValueError, match="must end in the pose it starts in"):
        motion_table(rows, repeat=True)
    with pytest.raises(ValueError, match="do not combine"):
        MeshMotion(spin=1.0, table=rows)


def test_a_mesh_on_a_motion_table_touches_as_the_mesh_it_samples():
    """The turning disc of the test above, once with its spin and once on a table of that
    spin: the same drag on a seed at rest on it."""
    ct = 0.3
    law = linear_law(KN, 0.0, 0.0, ct, 1e6)
    p = _params(law)
    spin = 5.0
    verts, faces = _grid_square(0.04, 8)
    verts = verts - np.array([0.02, 0.02, 0.0])
    n = 201
    t = np.linspace(0.0, 0.4, n)
    rows = np.column_stack([t, 0 * t, 0 * t, 0 * t, 0 * t, 0 * t, spin * t])
    turning = _walls(verts, faces, law, MeshMotion(axis=(0.0, 0.0, 1.0), spin=spin))
    tabled = _walls(verts, faces, law, MeshMotion(table=rows))
    x = np.array([0.01 * math.cos(0.4), 0.01 * math.sin(0.4), R - 1e-5])
    for tt in (0.05, 0.137, 0.3):
        f1, _, c1 = _one(turning, x, p, t=tt)
        f2, _, c2 = _one(tabled, x, p, t=tt)
        assert c1 == c2 == 1
        # the table's rate is second order in its knots: (spin dt)^2 / 6 = 1.7e-5 here
        np.testing.assert_allclose(f2, f1, rtol=3e-5, atol=1e-12)


def test_a_thin_mesh_at_the_fastest_allowed_speed_bats_a_seed_away_without_tunnelling():
    """A two-triangle plate, thinner than anything, swept up at the speed a run allows at most
    (half of max_overlap x r per step, ``runs.mesh_setup``) into a seed at rest, gravity off,
    an elastic contact resolved in 4.7 steps: the seed's centre never gets below the plate,
    and it leaves at twice the plate's speed (e = 1)."""
    dt, max_overlap = 1e-5, 0.1
    v_max = 0.5 * max_overlap * R / dt  # 7 m/s
    kn = MASS / (1.5 * dt) ** 2  # sqrt(m / kn) = 1.5 dt: largest overlap v sqrt(m/kn) = 0.075 r
    law = linear_law(kn, 0.0, 0.5 * kn, 0.0, 0.5)
    p = P.pack(
        dt=dt, gravity=0.0, lx=0.1, ly=0.1, periodic=False, clamp=True, max_overlap=max_overlap, skin=0.3e-3,
        seed_seed=law, seed_wall=law,
    )  # fmt: skip
    amp = 5e-3
    freq = v_max / (2 * math.pi * amp)  # z = A sin(2 pi f t): speed v_max at t = 0
    verts, faces = _grid_square(0.02, 1)
    e = Engine(np.array([[0.01, 0.01, R + 3e-4]]), np.zeros((1, 3)), np.array([R]), np.array([MASS]), p)
    e.set_walls([PlaneWall((0.0, 0.0, 1.0), -1.0, "far floor", moves_with_tray=False)])
    e.set_external(_walls(verts, faces, law, MeshMotion(direction=(0.0, 0.0, 1.0), amplitude=amp, frequency=freq)))
    gap = []
    for _ in range(40):
        e.run(1)
        gap.append(e.pos[0, 2] - amp * math.sin(2 * math.pi * freq * e.time))
    assert min(gap) > R - max_overlap * R  # never through, never deeper than the run allows
    plate_speed = v_max * math.cos(2 * math.pi * freq * e.time)
    assert e.vel[0, 2] == pytest.approx(2 * v_max, rel=0.02) and e.vel[0, 2] > plate_speed
