"""The suction plate's body as a CAD mesh (issue 24, ``suction.body``): the mesh turns with the
plate, its holes are mouths in its surface where seeds seat on the rim, and the analytic plate
equals its mesh version on the same shape."""

from __future__ import annotations

import math

import numpy as np
import pytest
import trimesh

from vibroseed.engine import Engine, StaticTray
from vibroseed.engine.external import CombinedProviders
from vibroseed.io.meshes import write_stl
from vibroseed.metering import airflow as su
from vibroseed.metering import suction_plate as K
from vibroseed.metering.metering_run import hole_angles, install_plate_body
from vibroseed.runs.bed_setup import engine_params
from vibroseed.runs.mesh_setup import mesh_walls
from vibroseed.scenario import ScenarioError, load_scenario

#: the hole mouths' height [m]: a float32 value, so that the STL file (float32) holds it exactly
CLEARANCE = float(np.float32(0.0102))


def _square_plate(path, z: float, side: float = 0.25):
    """A flat square sheet (two triangles) at height z [m] about the axis of a horizontal plate
    of radius 0.1 m over a 20 mm patch (x = 0.01, y = 0.01 + 0.1 m)."""
    cx, cy = 0.01, 0.11
    h = 0.5 * side
    v = np.array([[cx - h, cy - h, z], [cx + h, cy - h, z], [cx + h, cy + h, z], [cx - h, cy + h, z]])
    return write_stl(path, v, np.array([[0, 1, 2], [0, 2, 3]]), units="m")


def _drum(path, radius: float, width: float, centre, sections: int = 512):
    """A closed drum (a prism of ``sections`` sides about an axis along y) of circumradius
    ``radius`` [m] and ``width`` [m] along y, its axis through ``centre``."""
    m = trimesh.creation.cylinder(radius=radius, height=width, sections=sections)
    m.apply_transform(trimesh.transformations.rotation_matrix(math.pi / 2, [1, 0, 0]))
    m.apply_translation(centre)
    return write_stl(path, m.vertices, m.faces, units="m")


def _scenario(tmp_path, plate: str, body: bool, extra=()):
    keys = [
        "tray.length=0.02",
        "tray.width=0.02",
        "bed.seeds=100",
        f"suction.plate='{plate}'",
        f"suction.clearance={CLEARANCE}",
        "suction.vacuum=3000",
        *extra,
    ]
    if body:
        keys += [f"meshes.plate.file='{tmp_path / 'plate.stl'}'", "meshes.plate.units='m'", "suction.body='plate'"]
    return load_scenario(None, keys)


def _engines(s_mesh, pos, vel):
    """The same seeds under the analytic plate and under its mesh version."""
    n = len(pos)
    r = s_mesh.seed.radius

    def engine():
        e = Engine(pos.copy(), vel.copy(), np.full(n, r), np.full(n, s_mesh.seed_mass), engine_params(s_mesh))
        e.set_tray(StaticTray())
        return e

    S = su.pack(s_mesh)
    analytic = engine()
    S_analytic = S.copy()
    S_analytic[K.S_BODY] = 0.0
    analytic.set_external(K.SuctionPlate(n, S_analytic))
    meshed = engine()
    meshed.set_external(mesh_walls(s_mesh, n))
    install_plate_body(meshed, s_mesh, S)
    meshed.set_external(CombinedProviders(meshed.external, K.SuctionPlate(n, S)))
    return analytic, meshed


def test_a_flat_mesh_plate_with_mouths_moves_the_seeds_as_the_analytic_plate(tmp_path):
    """Seeds under a horizontal plate turning at 15 r/min with 3 kPa on its holes: one seated in
    a hole, some pressed against its underside away from the holes (sliding, carried by it),
    some below a hole drawn into its mouth. The analytic plate and a flat two-triangle mesh with
    the holes as mouths give the same motion, step by step, to rounding (the seeds do not touch
    each other, so nothing amplifies it)."""
    _square_plate(tmp_path / "plate.stl", CLEARANCE)
    s = _scenario(tmp_path, "horizontal", body=True, extra=["suction.holes=90"])  # 3 holes over the patch
    r = s.seed.radius
    a = 0.5 * su.seal_diameter(s)
    S = su.pack(s)
    holes = np.array([K.hole_pose(S, th)[:3] for th in hole_angles(S, 0.0)])
    x0, y0 = holes[0, 0], holes[0, 1]
    pos = np.array(
        [
            [x0, y0, CLEARANCE - math.sqrt(r * r - a * a)],  # seated in hole 0
            [x0 + 4e-3, y0 - 3e-3, CLEARANCE - r + 2e-6],  # pressed against the underside
            [x0 - 5e-3, y0 + 3e-3, CLEARANCE - r + 1e-6],
            [x0 + 1e-4, y0 + 4e-3, CLEARANCE - r - 1e-3],  # below the plate: falls free
            [holes[1, 0] + 2e-4, holes[1, 1], CLEARANCE - r - 6e-4],  # below hole 1: drawn into it
            [holes[89, 0] - 1e-4, holes[89, 1] + 1e-4, CLEARANCE - r - 3e-4],  # below hole 89 (vacuum ends: hand-over)
        ]
    )
    vel = np.array([[0, 0, 0], [0.05, 0.02, 0.3], [-0.03, 0.0, 0.2], [0, 0, 0], [0, 0, 0.1], [0, 0, 0.1]], dtype=float)
    analytic, meshed = _engines(s, pos, vel)
    seated_before = None
    for chunk in range(20):
        analytic.run(100)
        meshed.run(100)
        np.testing.assert_allclose(meshed.pos, analytic.pos, rtol=0, atol=1e-12)
        np.testing.assert_allclose(meshed.vel, analytic.vel, rtol=0, atol=1e-9)
        np.testing.assert_allclose(meshed.omega, analytic.omega, rtol=0, atol=1e-6)
        if chunk == 0:
            seated_before = meshed.pos.copy()
    # the case is not trivial: seed 4 was drawn up into its hole's mouth, the seated seed was
    # carried along the pitch circle, and the pressed ones bounced off the plate (gravity alone
    # would leave them rising at 0.1 m/s)
    ax = CLEARANCE - meshed.pos[:, 2]
    assert np.all(ax[[0, 4]] < r)
    assert np.linalg.norm(meshed.pos[0, :2] - seated_before[0, :2]) > 1e-3
    assert np.all(meshed.vel[[1, 2], 2] < 0.0)


def test_a_seed_held_by_a_mesh_drum_moves_at_the_drums_speed(tmp_path):
    """A seed seated in a hole of a vertical mesh drum (a 512-sided prism) under 3 kPa, hanging
    below it: carried round at the drum's angular speed, its centre ``R + ax`` from the axis
    moving at ``Omega (R + ax)``, to 0.1 % (until its hole's vacuum ends at the hand-over angle)."""
    s0 = _scenario(tmp_path, "vertical", body=False)
    R = s0.suction.radius
    axis, point, speed = s0.plate_rotation()
    # circumradius so that the faces' midpoints (where a hole is off a vertex) lie within 2 um of R
    _drum(tmp_path / "plate.stl", R / math.cos(math.pi / 1024), s0.suction.width, point)
    s = _scenario(tmp_path, "vertical", body=True)
    r, a = s.seed.radius, 0.5 * su.seal_diameter(s)
    S = su.pack(s)
    x, y, z = K.hole_pose(S, 0.0)[:3]
    ax = math.sqrt(r * r - a * a)
    pos = np.array([[x, y, z - ax]])
    _, meshed = _engines(s, pos, np.zeros((1, 3)))
    meshed.run(1000)  # taken up to the drum's speed on the rim
    t0, p0 = meshed.time, meshed.pos[0].copy()
    meshed.run(1500)
    rel0 = p0 - np.asarray(point)
    rel1 = meshed.pos[0] - np.asarray(point)
    turned = math.atan2(rel1[2], rel1[0]) - math.atan2(rel0[2], rel0[0])  # about -e_y: the bottom moves along +x
    assert turned == pytest.approx(speed * (meshed.time - t0), rel=1e-3)
    assert np.linalg.norm(meshed.vel[0]) == pytest.approx(speed * (R + ax), rel=1e-3)
    assert np.linalg.norm(rel1) == pytest.approx(R + ax, abs=2e-6)


def test_plate_body_errors_name_the_key(tmp_path):
    _square_plate(tmp_path / "plate.stl", CLEARANCE)
    mesh = f"meshes.plate.file='{tmp_path / 'plate.stl'}'"
    with pytest.raises(ScenarioError, match=r"suction.body = 'drum': no such mesh; allowed: .*plate"):
        load_scenario(None, [mesh, "suction.body='drum'"])
    with pytest.raises(ScenarioError, match=r"turns with the plate .* remove \[meshes.plate.motion\] \(speed\)"):
        load_scenario(None, [mesh, "suction.body='plate'", "meshes.plate.motion.speed=5"])
    with pytest.raises(ScenarioError, match=r"meshes.plate.contact = 'seed_wall'.*allowed: 'seed_plate'"):
        load_scenario(None, [mesh, "suction.body='plate'", "meshes.plate.contact='seed_wall'"])
    # a plate body 1 mm above the holes' mouths
    _square_plate(tmp_path / "plate.stl", CLEARANCE + 1e-3)
    s = _scenario(tmp_path, "horizontal", body=True)
    pos = np.array([[0.01, 0.01, 0.005]])
    with pytest.raises(ScenarioError, match=r"hole 0 of 30 .* is 1 mm off the mesh's surface; allowed 0.05 mm"):
        _engines(s, pos, np.zeros((1, 3)))
