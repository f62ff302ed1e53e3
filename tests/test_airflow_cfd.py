"""The OpenFOAM bridge (``vibroseed airflow``): the hole's mesh, the committed reference run
against the suction law, and (slow, where OpenFOAM is installed) a coarse case run end to end.

The reference run is ``vibroseed airflow --resolution normal`` on the paper's scenario,
packaged in ``src/vibroseed/data/airflow/paper_hole`` (``suction.airflow_file = "builtin"``;
that folder's README gives the command that makes it again)."""

from __future__ import annotations

import csv
import json
import math
import shutil
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from vibroseed.cli import app
from vibroseed.metering import airflow as law
from vibroseed.openfoam import hole_shape, seed_place
from vibroseed.openfoam.airflow_run import fit_law, rim_gap
from vibroseed.openfoam.mesh import Layout, block_mesh_dict, open_hole, seeded_hole
from vibroseed.scenario import load_scenario

REFERENCE = Path(__file__).parents[1] / "src" / "vibroseed" / "data" / "airflow" / "paper_hole"
HAVE_OPENFOAM = shutil.which("simpleFoam") is not None and shutil.which("blockMesh") is not None


def _edge_cells(lay: Layout) -> dict[frozenset, set[int]]:
    """Cells along every block side, keyed by its two corners."""
    seen: dict[frozenset, set[int]] = {}
    for b in lay.blocks:
        p = b.corners
        for (i, j), n in (((0, 1), b.n01), ((3, 2), b.n01), ((0, 3), b.n03), ((1, 2), b.n03)):
            seen.setdefault(frozenset((p[i], p[j])), set()).add(n)
    return seen


@pytest.mark.parametrize("clearance", [None, 5e-6, 1e-4, 2e-3])
def test_blocks_that_share_a_side_have_the_same_cells_along_it(clearance):
    s = load_scenario(None)
    shape = hole_shape(s)
    size = shape.throat_radius / 12.0
    lay = open_hole(shape, size) if clearance is None else seeded_hole(shape, seed_place(s, shape, clearance), size)
    for side, counts in _edge_cells(lay).items():
        assert len(counts) == 1, f"side {sorted(side)}: cell counts {counts}"
    text = block_mesh_dict(lay)
    for patch in ("far", "vacuum", "plate", "cone", "throat", "front", "back"):
        assert f"    {patch}\n" in text
    assert ("    seed\n" in text) == (clearance is not None)
    # corners counter-clockwise in the (r, z) plane: every block has a positive area
    for b in lay.blocks:
        r, z = np.array([lay.points[p] for p in b.corners]).T
        assert 0.5 * np.sum(r * np.roll(z, -1) - np.roll(r, -1) * z) > 0.0


def test_a_seed_is_placed_at_its_rim_clearance():
    s = load_scenario(None)
    shape = hole_shape(s)
    for h in (5e-6, 1e-4, 1e-3):
        place = seed_place(s, shape, h)
        assert place.rim_clearance(shape) == pytest.approx(h, rel=1e-9)


def test_airflow_without_openfoam_names_the_package(tmp_path, monkeypatch):
    monkeypatch.setenv("PATH", str(tmp_path))
    res = CliRunner().invoke(app, ["airflow", "--out", str(tmp_path / "air")])
    assert res.exit_code == 2
    assert "OpenFOAM not found" in res.output and "apt-get install -y openfoam" in res.output
    assert not (tmp_path / "air").exists()


def test_plate_thickness_must_leave_a_throat():
    with pytest.raises(Exception, match="cone_depth .* < plate_thickness"):
        load_scenario(None, ["suction.cone_depth=2e-3", "suction.plate_thickness=1e-3"])


def _reference() -> tuple[list[dict], dict]:
    with open(REFERENCE / "law_vs_cfd.csv") as fh:
        rows = [{k: float(v) for k, v in r.items()} for r in csv.DictReader(fh)]
    return rows, json.loads((REFERENCE / "airflow.json").read_text())


def test_reference_run_the_law_beside_cfd():
    """The committed CFD rows against today's law: the law's columns are recomputed (a change
    of the law shows here), the CFD's physics is checked against what it must satisfy."""
    s = load_scenario(None)
    rim_law = load_scenario(None, ["suction.gap_measure=rim"])
    rows, summary = _reference()
    assert summary["status"] == "complete"
    shape = hole_shape(s)
    for r in rows:
        q, f = law.hole_flow(s, r["law_gap"])
        assert r["flow_law"] == pytest.approx(q, rel=1e-5)
        assert r["force_law"] == pytest.approx(-f, rel=1e-5)
        q, f = law.hole_flow(rim_law, r["rim_gap"])
        assert r["flow_law_rim"] == pytest.approx(q, rel=1e-5)
        assert r["force_law_rim"] == pytest.approx(-f, rel=1e-5)
        place = seed_place(s, shape, r["clearance"])
        assert place.centre_height == pytest.approx(r["centre_height"], rel=1e-5)
        # the seal circle is the mouth here, so the rim gap is the rim clearance
        assert rim_gap(s, place) == pytest.approx(r["clearance"], rel=1e-6)
    q = np.array([r["flow_cfd"] for r in rows])
    f = np.array([r["force_cfd"] for r in rows])
    # the flow rises with the clearance towards the open hole's; the seed is pulled towards the hole
    assert np.all(np.diff(q) > 0.0) and q[-1] < summary["field_flow"] and np.all(f < 0.0)
    # a seed at 5 um seals the mouth: the pull is dP over the area inside the rim, within 5 %
    # (the pressure on the cap falls from -dP only in the last few microns of the gap)
    sealed = rows[0]
    assert sealed["clearance"] <= 5e-6
    assert -sealed["force_cfd"] == pytest.approx(s.suction.vacuum * math.pi * shape.mouth_radius**2, rel=0.05)
    # a seated seed's leak is viscous: between 5 and 20 um the flow grows about as the
    # clearance squared (a slit's Stokes flow), not in proportion (an inviscid curtain)
    k = [i for i, r in enumerate(rows) if r["clearance"] in (5e-6, 2e-5)]
    slope = math.log(q[k[1]] / q[k[0]]) / math.log(rows[k[1]]["clearance"] / rows[k[0]]["clearance"])
    assert 1.6 < slope < 2.6
    # the open hole's discharge coefficient is that of a conical entrance (Idelchik: 0.7-0.9)
    assert 0.7 < summary["discharge_coefficient"] < 0.95


def test_reference_fit_is_reproduced_and_better_than_the_defaults():
    s = load_scenario(None)
    rows, summary = _reference()
    stored = summary["fit"]
    t = s.model_copy(
        update={"suction": s.suction.model_copy(update={"discharge_coefficient": stored["discharge_coefficient"]})}
    )
    fit = fit_law(t, rows, stored["seated_clearance"])
    assert fit["best"] == stored["best"] == "rim"  # what CFD supports: the gap from the rim
    for measure in ("centre", "rim"):
        for key in ("gap_coefficient", "leak_gap", "gap_viscous"):
            assert fit[measure][key] == pytest.approx(stored[measure][key], rel=1e-3, abs=1e-9), (measure, key)
    fitted, defaults = fit["rim"]["rms_log_error_fitted"], fit["rim"]["rms_log_error_defaults"]
    assert fitted["flow"] < defaults["flow"] and fitted["force"] < defaults["force"]


def test_viscous_gap_limits():
    """The law with a viscous gap: far from the rim the throat's orifice flow; at a narrow gap
    the Stokes flow of the slit, Q = dP pi d_seal s^2 / (kappa mu); kappa -> 0 the inviscid law."""
    s = load_scenario(None, ["suction.gap_viscous=50", "suction.gap_measure=rim"])
    sc = s.suction
    d_seal = law.seal_diameter(s)
    q_far, f_far = law.hole_flow(s, 0.05)
    assert q_far == pytest.approx(law.open_flow(s), rel=1e-3) and f_far < 1e-3 * law.holding_force(s)
    narrow = load_scenario(None, ["suction.gap_viscous=5000", "suction.leak_gap=1e-7"])
    q, f = law.hole_flow(narrow, 2e-6)
    stokes = sc.vacuum * math.pi * d_seal * (2e-6) ** 2 / (5000 * sc.air_viscosity)
    assert q == pytest.approx(stokes, rel=0.02)
    assert f == pytest.approx(sc.vacuum * math.pi * d_seal**2 / 4.0, rel=1e-3)  # the whole vacuum on the seal
    tiny = load_scenario(None, ["suction.gap_viscous=1e-9"])
    for gap in (1e-5, 1e-4, 1e-3):
        assert law.hole_flow(tiny, gap) == pytest.approx(law.hole_flow(load_scenario(None), gap), rel=1e-6)


def test_rim_gap_measure_in_the_kernel():
    """The kernel's nearest-seed gap: a seed below the hole's mouth, on its axis, at a rim
    clearance h has the gap h measured from the rim and z_c - r from the centre (read from the
    plate's active-hole buffer after one step)."""
    from vibroseed.engine import Engine, StaticTray
    from vibroseed.metering import suction_plate as K
    from vibroseed.runs.bed_setup import engine_params

    for measure in ("rim", "centre"):
        s = load_scenario(None, ["suction.plate_speed=1e-3", f"suction.gap_measure={measure}"])
        shape = hole_shape(s)
        for h in (2e-5, 3e-4):
            place = seed_place(s, shape, h)
            # the vertical disc's hole 0 is at the pick-up point, its mouth facing down
            centre = (0.5 * s.tray.length, 0.5 * s.tray.width, s.suction.clearance - place.centre_height)
            seed = (np.array([centre]), np.zeros((1, 3)), np.array([place.radius]), np.array([s.seed_mass]))
            eng = Engine(*seed, engine_params(s))
            eng.set_tray(StaticTray())
            plate = K.SuctionPlate(1, law.pack(s))
            eng.set_external(plate)
            eng.run(1)
            hole0 = plate.arrays.holes[0]  # the first active hole: hole 0, over the pick-up point
            assert hole0[K.H_ID] == 0 and abs(hole0[K.H_THETA]) < 1e-6 and hole0[K.H_SEED] == 0
            expect = h if measure == "rim" else place.centre_height - place.radius
            assert hole0[K.H_GAP] == pytest.approx(expect, rel=1e-6, abs=1e-9)


@pytest.mark.slow
@pytest.mark.skipif(not HAVE_OPENFOAM, reason="OpenFOAM is not installed (apt-get install -y openfoam)")
def test_coarse_case_runs_and_its_field_reads_back(tmp_path):
    """A coarse open hole and one seated seed, end to end (about half a minute)."""
    s = load_scenario(None)
    out = tmp_path / "air"
    res = CliRunner().invoke(
        app, ["airflow", "--out", str(out), "--resolution", "coarse", "--clearances", "5e-6"], catch_exceptions=False
    )
    assert res.exit_code == 0, res.output
    summary = json.loads((out / "airflow.json").read_text())
    assert summary["status"] == "complete"
    assert (out / "open" / "case.foam").is_file() and any((out / "seed_00").glob("log.simpleFoam.*"))
    # the field reads back through the gridded law, and gives the CSV's values at its points
    ax, rad, ua, ur = law.load_field(out / "field.csv")
    assert ua.shape == (len(ax), len(rad)) and ua[5, 0] < 0.0
    assert np.all(ua[:, -1] <= 1e-12)  # towards the plate (zero on it) at the grid's edge
    assert "suction.field_file=" in res.output and "suction.field_flow=" in res.output
    with open(out / "law_vs_cfd.csv") as fh:
        row = next(csv.DictReader(fh))
    shape = hole_shape(s)
    assert -float(row["force_cfd"]) == pytest.approx(s.suction.vacuum * math.pi * shape.mouth_radius**2, rel=0.05)
    # a second run into the same folder is refused
    again = CliRunner().invoke(app, ["airflow", "--out", str(out), "--resolution", "coarse", "--clearances", "none"])
    assert again.exit_code == 2 and "already holds a finished run" in again.output


@pytest.mark.slow
@pytest.mark.skipif(not HAVE_OPENFOAM, reason="OpenFOAM is not installed (apt-get install -y openfoam)")
def test_a_run_that_does_not_converge_is_an_error_with_its_residuals(tmp_path):
    out = tmp_path / "air"
    res = CliRunner().invoke(
        app, ["airflow", "--out", str(out), "--resolution", "coarse", "--clearances", "none", "--iterations", "100"]
    )
    assert res.exit_code == 3
    assert "did not converge" in res.output and "Residuals:" in res.output
    assert not (out / "field.csv").exists()
    assert json.loads((out / "airflow.json").read_text())["status"] == "failed"


AIR_BUILTIN = ['suction.airflow_file="builtin"']


def test_air_model_law_fitted_takes_the_fitted_coefficients():
    fit = json.loads((REFERENCE / "airflow.json").read_text())["fit"]
    s = load_scenario(None, ["suction.air_model=law_fitted", *AIR_BUILTIN])
    t = law.with_air_model(s)
    best = fit[fit["best"]]
    assert t.suction.discharge_coefficient == fit["discharge_coefficient"]
    assert t.suction.gap_measure == fit["best"] == "rim"
    assert t.suction.gap_coefficient == best["gap_coefficient"] and t.suction.leak_gap == best["leak_gap"]
    assert t.suction.gap_viscous == best["gap_viscous"] > 0.0
    assert t.suction.field_file is None
    # the law's default scenario is left as it is
    assert law.with_air_model(load_scenario(None)) == load_scenario(None)


def test_air_model_cfd_field_reads_the_builtin_field():
    summary = json.loads((REFERENCE / "airflow.json").read_text())
    t = law.with_air_model(load_scenario(None, ["suction.air_model=cfd_field", *AIR_BUILTIN]))
    assert t.suction.field_flow == summary["field_flow"]
    ax, rad, ua, ur = law.load_field(t.suction.field_file)
    assert ax[-1] == pytest.approx(t.suction.drag_reach) and rad[-1] == pytest.approx(t.suction.drag_reach)
    # the air goes into the hole: towards the plate on the axis, towards the axis off it
    assert np.all(ua[1:, 0] < 0.0) and np.all(ur[1:, 1:] <= 1e-9)


def test_builtin_open_field_is_the_laws_sink_beyond_two_millimetres():
    """Far from the mouth a hole draws like a point sink on a wall; the CFD field agrees with
    the law's regularised sink (same flow) within 15 % beyond 2 mm (11 % at worst there)."""
    from vibroseed.metering import suction_plate as K

    s = load_scenario(None)
    S = law.pack(s)
    q = json.loads((REFERENCE / "airflow.json").read_text())["field_flow"]
    ax, rad, ua, ur = law.load_field(REFERENCE / "field.csv")
    worst = 0.0
    for i, a in enumerate(ax):
        for j, r in enumerate(rad):
            if math.hypot(a, r) < 2e-3 or a < 0.5e-3:
                continue
            sink = np.array(K.sink_velocity(S, q, a, r))
            worst = max(worst, float(np.linalg.norm([ua[i, j], ur[i, j]] - sink) / np.linalg.norm(sink)))
    assert worst < 0.15


def test_air_model_errors_name_the_key():
    with pytest.raises(Exception, match="airflow_file"):
        load_scenario(None, ["suction.air_model=law_fitted"])
    with pytest.raises(Exception, match="suction.hole_diameter"):
        law.with_air_model(
            load_scenario(None, ["suction.air_model=law_fitted", "suction.hole_diameter=0.9e-3", *AIR_BUILTIN])
        )
    with pytest.raises(Exception, match="no such file"):
        law.with_air_model(load_scenario(None, ["suction.air_model=law_fitted", 'suction.airflow_file="nowhere.json"']))


def test_metering_run_with_the_cfd_field():
    from vibroseed.metering.metering_run import run_metering

    from .test_metering import SMALL

    res = run_metering(load_scenario(None, [*SMALL, "suction.air_model=cfd_field", *AIR_BUILTIN]))
    air = res.summary["air_model"]
    assert air["model"] == "cfd_field" and air["field_file"].endswith("field.csv")
    assert res.summary["status"] == "complete" and res.summary["holes_scored"] >= 8
