"""CAD meshes in a scenario (issue 24): files read with trimesh in their units and placement,
every bad input refused by name before anything runs, and a bed held by a mesh lid."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vibroseed.engine import SimulationError
from vibroseed.engine.triangles import mesh_topology, open_edges
from vibroseed.io.meshes import MeshFileError, load_mesh, write_stl
from vibroseed.runs.bed_setup import build_bed
from vibroseed.scenario import ScenarioError, load_scenario


def _square(side: float, z: float = 0.0, cells: int = 2):
    xs = np.linspace(0.0, side, cells + 1)
    gx, gy = np.meshgrid(xs, xs, indexing="ij")
    verts = np.column_stack([gx.ravel(), gy.ravel(), np.full(gx.size, z)])
    faces = []
    for i in range(cells):
        for j in range(cells):
            a, b, c, d = (
                i * (cells + 1) + j,
                (i + 1) * (cells + 1) + j,
                (i + 1) * (cells + 1) + j + 1,
                i * (cells + 1) + j + 1,
            )
            faces += [(a, b, c), (a, c, d)]
    return verts, np.array(faces)


def _cube(side: float):
    v = np.array([[x, y, z] for x in (0, side) for y in (0, side) for z in (0, side)], dtype=float)
    quads = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    return v, np.array([f for a, b, c, d in quads for f in ((a, b, c), (a, c, d))])


def test_an_stl_in_mm_is_read_in_metres_placed_and_merged(tmp_path):
    v, f = _cube(0.01)
    path = write_stl(tmp_path / "cube.stl", v, f, units="mm")
    verts, faces = load_mesh(path, "cube", units="mm", rotate_axis=(0, 0, 1), rotate_angle=90.0, translate=(0.1, 0, 0))
    assert len(verts) == 8 and len(faces) == 12  # the STL's repeated vertices merged: edges shared
    assert open_edges(mesh_topology(verts, faces)) == 0
    np.testing.assert_allclose(verts.min(axis=0), [0.09, 0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(verts.max(axis=0), [0.1, 0.01, 0.01], atol=1e-12)


def test_obj_files_read_too(tmp_path):
    v, f = _square(20.0)
    lines = [f"v {x} {y} {z}" for x, y, z in v] + [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in f]
    (tmp_path / "sq.obj").write_text("\n".join(lines) + "\n")
    verts, faces = load_mesh(tmp_path / "sq.obj", "sq", units="mm")
    assert len(faces) == 8
    np.testing.assert_allclose(np.ptp(verts, axis=0), [0.02, 0.02, 0.0], atol=1e-12)


def test_bad_mesh_files_are_refused_by_name(tmp_path):
    with pytest.raises(MeshFileError, match=r"meshes\.tray\.file = .*no such file"):
        load_mesh(tmp_path / "missing.stl", "tray")
    (tmp_path / "junk.stl").write_bytes(b"\x00\x01garbage")
    with pytest.raises(MeshFileError, match=r"meshes\.tray\.file"):
        load_mesh(tmp_path / "junk.stl", "tray")
    (tmp_path / "tray.step").write_text("ISO-10303-21;")
    with pytest.raises(MeshFileError, match=r"allowed STL \(\.stl\) or OBJ"):
        load_mesh(tmp_path / "tray.step", "tray")
    v, f = _square(56.0)  # a 56 mm tray drawn in mm, read as metres
    path = write_stl(tmp_path / "tray.stl", v, f, units="m")
    with pytest.raises(MeshFileError, match=r"56 m across in units = 'm'.*units = 'mm'"):
        load_mesh(path, "tray", units="m")
    with pytest.raises(MeshFileError, match=r"8 open edges, but closed = true"):
        load_mesh(write_stl(tmp_path / "sq.stl", *_square(0.02)), "sq", units="mm", closed=True)
    with pytest.raises(MeshFileError, match=r"across .* allowed 0.0028 to"):
        load_mesh(write_stl(tmp_path / "tiny.stl", *_square(0.001), units="m"), "tiny", units="mm", min_extent=2.8e-3)


def _scenario(tmp_path, mesh_toml: str, extra: str = ""):
    text = "[tray]\nsides = 'walls'\nlength = 0.03\nwidth = 0.03\n[bed]\nseeds = 60\n" + extra + "\n" + mesh_toml
    (tmp_path / "s.toml").write_text(text)
    return load_scenario(tmp_path / "s.toml")


def test_a_mesh_file_is_found_beside_the_scenario_and_keys_are_checked(tmp_path):
    write_stl(tmp_path / "lid.stl", *_square(0.03, 0.012), units="mm")
    s = _scenario(tmp_path, "[meshes.lid]\nfile = 'lid.stl'\n")
    assert s.meshes["lid"].file == str((tmp_path / "lid.stl").resolve())
    with pytest.raises(ScenarioError, match=r"meshes.*lid.*colour"):
        _scenario(tmp_path, "[meshes.lid]\nfile = 'lid.stl'\ncolour = 'red'\n")
    with pytest.raises(ScenarioError, match=r"direction.*zero vector"):
        _scenario(tmp_path, "[meshes.lid]\nfile = 'lid.stl'\n[meshes.lid.motion]\ndirection = [0, 0, 0]\n")
    with pytest.raises(ScenarioError, match=r"meshes\.lid\.material = 'unobtainium': no such material"):
        _scenario(
            tmp_path,
            "[meshes.lid]\nfile = 'lid.stl'\nmaterial = 'unobtainium'\n",
            "[seed]\npreset = 'rapeseed'\n",
        )


def test_seeds_inserted_into_a_mesh_and_a_mesh_too_fast_for_the_step_are_refused(tmp_path):
    write_stl(tmp_path / "low.stl", *_square(0.03, 0.002), units="mm")  # through the lattice's first layer
    s = _scenario(tmp_path, "[meshes.low]\nfile = 'low.stl'\n")
    with pytest.raises(SimulationError, match=r"seeds start inside or touching the mesh low"):
        build_bed(s)
    write_stl(tmp_path / "lid.stl", *_square(0.03, 0.012), units="mm")
    s = _scenario(tmp_path, "[meshes.lid]\nfile = 'lid.stl'\n[meshes.lid.motion]\naxis = [0, 1, 0]\nspeed = 3000\n")
    with pytest.raises(SimulationError, match=r"meshes\.lid: its surface moves at up to .* use run\.timestep <="):
        build_bed(s)


def test_meter_with_a_mesh_no_seed_touches_scores_the_same_holes(tmp_path):
    """The suction plate and a mesh wall together (``CombinedProviders``): a small mesh below the
    floor, which no seed reaches, changes no bit of a metering run; and the combined state
    resumes."""
    from vibroseed.engine import Engine
    from vibroseed.engine.external import CombinedProviders
    from vibroseed.metering.metering_run import run_metering

    small = [
        "bed.seeds=150",
        "tray.length=0.02",
        "tray.width=0.02",
        "run.transient=0.1",
        "run.settle_energy_ratio=1e-3",
        "suction.plate_speed=30",
        "suction.holes_scored=4",
        "suction.clearance=0.0102",
    ]
    write_stl(tmp_path / "below.stl", *_square(0.004, -0.01), units="mm")
    plain = run_metering(load_scenario(None, small))
    meshed_s = load_scenario(None, [*small, f"meshes.below.file='{tmp_path / 'below.stl'}'"])
    meshed = run_metering(meshed_s)
    assert meshed.holes == plain.holes
    assert meshed.summary["pass_index"] == plain.summary["pass_index"]
    # the combined providers' state carries both
    from vibroseed.metering.metering_run import MeteringRun

    eng = MeteringRun(meshed_s).prepare(None)
    assert isinstance(eng.external, CombinedProviders)
    eng.run(200)
    copy = Engine.from_state(eng.state())
    assert isinstance(copy.external, CombinedProviders)
    for e in (eng, copy):
        e.run(300)
    assert np.array_equal(copy.pos, eng.pos)


def test_a_mesh_lid_holds_the_bed_down(tmp_path):
    """A bed shaken hard under a fixed mesh lid 8 mm above the floor: seeds hit the lid and none
    ever gets through it."""
    write_stl(tmp_path / "lid.stl", *_square(0.03, 0.008, cells=6), units="mm")
    s = _scenario(
        tmp_path,
        "[meshes.lid]\nfile = 'lid.stl'\n",
        "[vibration]\nfrequency = 20.0\namplitude = 3e-3\n[run]\nsettle = 0.5\nsettle_energy_ratio = 1e-2\n",
    )
    eng = build_bed(s)
    from vibroseed.runs.bed_setup import settle, vibrating_tray

    settle(eng, s)
    eng.set_tray(vibrating_tray(s))
    touched = 0
    top = 0.0
    for _ in range(40):
        eng.run(250)
        touched += int(np.count_nonzero(np.any(eng.external.arrays.slot_mesh >= 0, axis=1)))
        top = max(top, float(np.max(eng.pos[:, 2])))
    assert touched > 0
    assert top < 0.008 - 0.8 * 1.4e-3  # the centres stay a radius (less the overlap) below the lid (17.9 mm without it)


def _lid_bed(tmp_path):
    from vibroseed.runs.bed_setup import settle, vibrating_tray

    write_stl(tmp_path / "lid.stl", *_square(0.03, 0.008, cells=6), units="mm")
    s = _scenario(
        tmp_path,
        "[meshes.lid]\nfile = 'lid.stl'\n"
        "[meshes.lid.motion]\naxis = [0, 0, 1]\npoint = [0.015, 0.015, 0]\nspeed = 30\n",
        "[vibration]\nfrequency = 20.0\namplitude = 3e-3\n[run]\nsettle = 0.5\nsettle_energy_ratio = 1e-2\n",
    )
    eng = build_bed(s)
    settle(eng, s)
    eng.set_tray(vibrating_tray(s))
    return eng


def test_a_mesh_bed_resumes_from_its_state_bit_for_bit(tmp_path):
    from vibroseed.engine import Engine

    eng = _lid_bed(tmp_path)
    eng.run(500)
    copy = Engine.from_state(eng.state())
    for e in (eng, copy):
        e.run(1500)
    assert np.array_equal(copy.pos, eng.pos) and np.array_equal(copy.vel, eng.vel)
    assert np.array_equal(copy.external.arrays.slot_xi, eng.external.arrays.slot_xi)


def test_paraview_frames_draw_the_meshes_at_their_pose(tmp_path):
    import meshio

    from vibroseed.io.paraview import VtkSeries

    eng = _lid_bed(tmp_path)
    series = VtkSeries(tmp_path / "out", 1, 0.03, 0.03, walls=True)
    series.write(eng)
    eng.run(1000)
    series.write(eng)
    assert (tmp_path / "out" / "vtk" / "meshes.pvd").is_file()
    grid = meshio.read(tmp_path / "out" / "vtk" / "meshes_000001.vtu")
    assert len(grid.cells_dict["triangle"]) == 72
    np.testing.assert_allclose(grid.points[:, 2], 0.008, atol=1e-12)
    # turned about the vertical through the centre by 30 r/min for the time elapsed
    angle = 30 * 2 * np.pi / 60 * eng.time
    corner = np.array([0.0, 0.0]) - 0.015
    turned = 0.015 + np.array(
        [np.cos(angle) * corner[0] - np.sin(angle) * corner[1], np.sin(angle) * corner[0] + np.cos(angle) * corner[1]]
    )
    assert np.min(np.linalg.norm(grid.points[:, :2] - turned, axis=1)) < 1e-12


def _open_box(side: float, height: float, hole: bool = False):
    """A tray as a mesh: a square floor of side ``side`` [m] and four walls ``height`` high (10
    triangles; ``hole``: one floor triangle left out)."""
    s, h = side, height
    v = np.array([[0, 0, 0], [s, 0, 0], [s, s, 0], [0, s, 0], [0, 0, h], [s, 0, h], [s, s, h], [0, s, h]], dtype=float)
    floor = [(0, 1, 2)] + ([] if hole else [(0, 2, 3)])
    walls = [(0, 1, 5), (0, 5, 4), (1, 2, 6), (1, 6, 5), (2, 3, 7), (2, 7, 6), (3, 0, 4), (3, 4, 7)]
    return v, np.array(floor + walls)


_MESH_TRAY = "[meshes.tray]\nfile = 'tray.stl'\n[meshes.tray.motion]\nwith_tray = true\n"
_SHAKE = "[vibration]\nfrequency = 20.0\namplitude = 1.5e-3\n[run]\nsettle = 0.5\nsettle_energy_ratio = 1e-2\n"


def _mesh_tray_scenario(tmp_path, hole: bool = False, tray_mesh: str = _MESH_TRAY):
    write_stl(tmp_path / "tray.stl", *_open_box(0.03, 0.02, hole), units="mm")
    text = "[tray]\nsides = 'mesh'\nlength = 0.03\nwidth = 0.03\n[bed]\nseeds = 60\n" + _SHAKE + tray_mesh
    (tmp_path / "s.toml").write_text(text)
    return load_scenario(tmp_path / "s.toml")


def test_a_mesh_tray_holds_and_shakes_the_bed_in_place_of_the_analytic_one(tmp_path):
    from vibroseed.runs.bed_setup import settle, vibrating_tray

    s = _mesh_tray_scenario(tmp_path)
    eng = build_bed(s)
    assert eng.wall_names == ["no analytic floor (the tray is a mesh)"]
    settle(eng, s)
    r = s.seed.radius
    assert np.all(eng.pos[:, 2] > 0.9 * r) and np.all(eng.pos[:, 2] < 0.012)
    eng.set_tray(vibrating_tray(s))
    lo, hi = np.inf, -np.inf
    for _ in range(20):
        eng.run(500)
        lo, hi = min(lo, eng.pos[:, :2].min()), max(hi, eng.pos[:, :2].max())
    assert lo > 0.9 * r and hi < 0.03 - 0.9 * r  # the mesh walls keep every seed in


def test_a_seed_falling_through_a_hole_in_the_mesh_tray_stops_the_run(tmp_path):
    from vibroseed.runs.bed_setup import settle

    s = _mesh_tray_scenario(tmp_path, hole=True)
    eng = build_bed(s)
    with pytest.raises(SimulationError, match=r"fell through the mesh tray.*closed = true"):
        settle(eng, s)


def test_a_mesh_tray_needs_a_mesh_carried_by_the_tray(tmp_path):
    with pytest.raises(ScenarioError, match=r"tray.sides = 'mesh'.*with_tray = true"):
        _mesh_tray_scenario(tmp_path, tray_mesh="[meshes.tray]\nfile = 'tray.stl'\n")


def test_a_motion_table_file_drives_a_mesh_and_bad_ones_are_refused(tmp_path):
    from vibroseed.io.meshes import load_motion_table

    write_stl(tmp_path / "lid.stl", *_square(0.03, 0.012), units="mm")
    t = np.linspace(0.0, 1.0, 11)
    rows = np.column_stack([t, 0 * t, 0 * t, 1e-3 * t, 0 * t, 0 * t, 36.0 * t])  # 36 deg/s about z
    header = "t,x,y,z,rx,ry,rz"
    np.savetxt(tmp_path / "lid.csv", rows, delimiter=",", header=header, comments="")
    mesh = "[meshes.lid]\nfile = 'lid.stl'\n[meshes.lid.motion]\ntable = 'lid.csv'\npoint = [0.015, 0.015, 0]\n"
    s = _scenario(tmp_path, mesh)
    assert s.meshes["lid"].motion.table == str((tmp_path / "lid.csv").resolve())
    eng = build_bed(s)
    eng.run(2000)
    ((_, verts, _),) = eng.external_description.posed(eng.time)
    np.testing.assert_allclose(verts[:, 2], 0.012 + 1e-3 * eng.time, atol=1e-12)  # lifted by the table
    loaded = load_motion_table(tmp_path / "lid.csv", "k")
    np.testing.assert_allclose(loaded[:, 6], np.radians(rows[:, 6]))
    np.savetxt(tmp_path / "bad.csv", rows[:, :4], delimiter=",", header="t,x,y,z", comments="")
    with pytest.raises(MeshFileError, match=r"k = .*expected the columns t,x,y,z,rx,ry,rz"):
        load_motion_table(tmp_path / "bad.csv", "k")
    with pytest.raises(ScenarioError, match=r"motion table and a rotation speed do not combine"):
        _scenario(tmp_path, mesh + "speed = 10\n")


@pytest.mark.validation
def test_a_closed_box_mesh_tray_gives_the_walled_trays_bed(tmp_path):
    """300 seeds on a 30 mm tray at the paper's 10.5 Hz and 4 mm, random seeds 1-3: the open box
    drawn as a mesh (floor and four walls, 10 triangles, carried by the tray) against the analytic
    walled tray. G0 and H0 agree within 2 spreads (both sets' standard deviations over the seeds
    combined; the LAMMPS comparison's criterion). Measured when written: G0 4.677 +- 0.024 mm
    (walls) against 4.686 +- 0.011 (mesh), H0 0.972 +- 0.018 against 0.976 +- 0.013."""
    from vibroseed.runs.simulate import run_simulation

    write_stl(tmp_path / "box.stl", *_open_box(0.03, 0.02), units="mm")
    common = ["tray.length=0.03", "tray.width=0.03", "bed.seeds=300", "run.transient=0.5", "run.sample=0.5"]
    mesh = ["tray.sides='mesh'", f"meshes.box.file='{tmp_path / 'box.stl'}'", "meshes.box.motion.with_tray=true"]
    results = {"walls": [], "mesh": []}
    for k in (1, 2, 3):
        for name, extra in (("walls", ["tray.sides='walls'"]), ("mesh", mesh)):
            summary = run_simulation(load_scenario(None, [*common, *extra, f"run.random_seed={k}"])).summary
            results[name].append((summary["G0"], summary["H0"]))
    walls, meshed = np.array(results["walls"]), np.array(results["mesh"])
    for col, key in enumerate(("G0", "H0")):
        spread = math.hypot(walls[:, col].std(ddof=1), meshed[:, col].std(ddof=1))
        spread = max(spread, 1e-3 * abs(walls[:, col].mean()))
        assert abs(meshed[:, col].mean() - walls[:, col].mean()) < 2.0 * spread, (key, walls[:, col], meshed[:, col])


def test_the_trajectory_keeps_the_meshes_at_their_pose_and_the_animation_draws_them(tmp_path):
    from vibroseed.io.trajectory import TrajectoryWriter, animate, read_trajectory

    eng = _lid_bed(tmp_path)
    writer = TrajectoryWriter(tmp_path / "run", 1)
    (tmp_path / "run").mkdir()
    for _ in range(3):
        writer.write(eng)
        eng.run(400)
    tr = read_trajectory(tmp_path / "run" / "trajectory.h5")
    assert tr["mesh_verts"].shape == (3, 49, 3) and tr["mesh_faces"].shape == (72, 3)
    ((_, verts, _),) = eng.external_description.posed(tr["t"][-1], 0.0)
    np.testing.assert_allclose(tr["mesh_verts"][-1], verts, atol=1e-6)  # float32 positions
    assert not np.allclose(tr["mesh_verts"][0], tr["mesh_verts"][-1])  # the lid turned
    gif = animate(tmp_path / "run", fps=5, lx=0.03, ly=0.03)
    assert gif.is_file() and gif.stat().st_size > 0


def test_vibroseed_contact_gives_the_step_a_moving_mesh_allows(tmp_path):
    import json

    from typer.testing import CliRunner

    from vibroseed.cli import app

    write_stl(tmp_path / "lid.stl", *_square(0.03, 0.012), units="mm")
    s = _scenario(tmp_path, "[meshes.lid]\nfile = 'lid.stl'\n[meshes.lid.motion]\naxis = [0, 0, 1]\nspeed = 600\n")
    res = CliRunner().invoke(app, ["contact", str(tmp_path / "s.toml"), "--out", str(tmp_path / "c")])
    assert res.exit_code == 0, res.output
    assert "mesh lid (8 triangles): its surface moves at up to" in res.output
    (m,) = json.loads((tmp_path / "c" / "contact.json").read_text())["meshes"]
    # 600 r/min about the lid's corner: the far corner, 30 sqrt(2) mm out, at 2.67 m/s
    assert m["peak_speed"] == pytest.approx(600 * 2 * math.pi / 60 * 0.03 * math.sqrt(2), rel=1e-12)
    assert m["max_timestep"] == pytest.approx(0.5 * 0.1 * s.seed.radius / m["peak_speed"], rel=1e-12)
    assert m["timestep_ok"] == (s.run.timestep <= m["max_timestep"])


def test_mesh_errors_reach_the_command_line_as_one_message(tmp_path):
    """A missing mesh file, found when the run reads it: one message, no traceback."""
    from typer.testing import CliRunner

    from vibroseed.cli import app

    walled = "[tray]\nsides = 'walls'\nlength = 0.03\nwidth = 0.03\n"
    (tmp_path / "s.toml").write_text(walled + "[bed]\nseeds = 60\n[meshes.lid]\nfile = 'nope.stl'\n")
    res = CliRunner().invoke(app, ["simulate", str(tmp_path / "s.toml"), "--out", str(tmp_path / "o"), "--no-plots"])
    assert res.exit_code == 2, res.output
    assert "meshes.lid.file" in res.output and "no such file" in res.output and "Traceback" not in res.output
