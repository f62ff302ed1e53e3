"""ParaView output, read back with an independent reader (meshio)."""

import math
import xml.etree.ElementTree as ET

import numpy as np
import pytest

meshio = pytest.importorskip("meshio")

from vibroseed.engine import SineTray  # noqa: E402
from vibroseed.io.paraview import VtkSeries  # noqa: E402
from vibroseed.metering import airflow as su  # noqa: E402
from vibroseed.metering import suction_plate as K  # noqa: E402
from vibroseed.runs.bed_setup import build_bed, settle  # noqa: E402
from vibroseed.scenario import load_scenario  # noqa: E402

from .test_metering import SMALL as METER  # noqa: E402


def test_frames_read_back_exactly(tmp_path):
    s = load_scenario(None, METER)
    eng = build_bed(s)
    settle(eng, s)
    eng.set_tray(SineTray(s.vibration.amplitude, s.vibration.frequency))
    eng.set_external(K.SuctionPlate(eng.n, su.pack(s, theta0=math.radians(s.suction.vacuum_start_angle))))
    vt = VtkSeries(tmp_path, 2, s.tray.length, s.tray.width, walls=False)
    written = []
    for _ in range(5):
        eng.run(37)
        if vt.offer(eng):
            written.append((eng.time, eng.pos.copy(), eng.vel.copy(), eng.omega.copy(), eng.tray_z))
    assert len(written) == 3  # every 2nd of 5 offers: 1st, 3rd, 5th

    pvd = ET.parse(tmp_path / "vtk" / "seeds.pvd").getroot()
    sets = pvd.findall("./Collection/DataSet")
    assert [float(d.get("timestep")) for d in sets] == pytest.approx([w[0] for w in written], rel=1e-12)
    for d, (_t, pos, vel, om, _tz) in zip(sets, written):
        m = meshio.read(tmp_path / "vtk" / d.get("file"))
        assert np.array_equal(m.points, pos)
        assert np.array_equal(m.point_data["radius"].ravel(), eng.radius)
        assert np.array_equal(m.point_data["velocity"], vel)
        assert np.array_equal(m.point_data["angular_velocity"], om)
        assert np.array_equal(m.point_data["seed_id"].ravel(), np.arange(eng.n))
    tray = ET.parse(tmp_path / "vtk" / "tray.pvd").getroot().findall("./Collection/DataSet")
    for d, w in zip(tray, written):
        m = meshio.read(tmp_path / "vtk" / d.get("file"))
        assert np.all(m.points[:, 2] == w[4])  # the floor at the tray's height then
        assert m.points[:, 0].max() == pytest.approx(s.tray.length)
    plate = meshio.read(tmp_path / "vtk" / "plate.vtu")
    S = eng.external.params
    # every point of the vertical disc lies on or inside its rim circle
    rr = np.hypot(plate.points[:, 0] - S[K.S_XC], plate.points[:, 2] - (S[K.S_ZLOW] + S[K.S_RADIUS]))
    assert rr.max() == pytest.approx(S[K.S_RADIUS]) and plate.points[:, 2].min() == pytest.approx(S[K.S_ZLOW])
    holes = ET.parse(tmp_path / "vtk" / "holes.pvd").getroot().findall("./Collection/DataSet")
    m = meshio.read(tmp_path / "vtk" / holes[-1].get("file"))
    assert len(m.points) == int(S[K.S_HOLES])
    assert set(np.unique(m.point_data["vacuum"].ravel())) <= {0, 1} and m.point_data["vacuum"].ravel().sum() > 0


def test_bad_interval():
    with pytest.raises(ValueError, match=">= 1"):
        VtkSeries("/tmp", 0, 0.02, 0.02, False)


def test_resumed_series_continues_and_replaces_later_frames(tmp_path):
    from types import SimpleNamespace

    rng = np.random.default_rng(1)

    def eng(t):
        n = 40
        return SimpleNamespace(
            pos=t + 1e-3 * rng.random((n, 3)),
            vel=rng.normal(size=(n, 3)),
            omega=rng.normal(size=(n, 3)),
            radius=np.full(n, 1e-3),
            n=n,
            time=t,
            tray_z=0.0,
            external_description=None,
        )

    a = VtkSeries(tmp_path, 1, 0.02, 0.02, walls=True)
    for t in (0.1, 0.2, 0.3):
        a.offer(eng(t))
    b = VtkSeries(tmp_path, 1, 0.02, 0.02, walls=True)  # resumed from a checkpoint at t = 0.2
    b.offer(eng(0.25))
    sets = ET.parse(tmp_path / "vtk" / "seeds.pvd").getroot().findall("./Collection/DataSet")
    assert [float(d.get("timestep")) for d in sets] == [0.1, 0.2, 0.25]
    last = meshio.read(tmp_path / "vtk" / sets[-1].get("file"))
    assert np.all((last.points >= 0.25) & (last.points < 0.251))
    tray = meshio.read(tmp_path / "vtk" / "tray_000000.vtu")
    assert len(tray.cells_dict["quad"]) == 5  # floor and four walls


def test_trajectory_and_animation(tmp_path):
    from PIL import Image
    from typer.testing import CliRunner

    from vibroseed.cli import app
    from vibroseed.io.trajectory import read_trajectory

    out = tmp_path / "run"
    sets = sum((["--set", x] for x in METER), [])
    res = CliRunner().invoke(app, ["meter", "--out", str(out), "--no-plots", "--trajectory-every", "10", *sets])
    assert res.exit_code == 0, res.output
    tr = read_trajectory(out / "trajectory.h5")
    n = len(tr["t"])
    assert n >= 3 and tr["pos"].shape[1:] == (150, 3) and np.all(np.diff(tr["t"]) > 0)
    assert np.all(np.abs(tr["tray_z"]) <= 0.004 + 1e-12)  # the tray's 4 mm amplitude
    # the plate as its description gives it: the outline once, its holes at every frame
    assert tr["plate"]["kind"] == "vertical" and tr["plate_hole_pos"].shape[:1] == (n,)
    assert np.all(np.abs(tr["plate_hole_pos"][..., 1] - tr["plate"]["yc"]) < 1e-6)  # holes on the rim's mid-plane
    res = CliRunner().invoke(app, ["animate", str(out), "--fps", "10"])
    assert res.exit_code == 0, res.output
    with Image.open(out / "animation.gif") as im:
        assert im.n_frames == n and im.size[0] > 400
    bad = CliRunner().invoke(app, ["animate", str(tmp_path)])
    assert bad.exit_code != 0 and "no trajectory" in bad.output
