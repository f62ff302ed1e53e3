"""Design studies on the DEM itself: the angle of repose rises with friction, DEM evaluations are
case folders that are never run twice, and the design-study example runs (a tiny smoke version)."""

import json
import os
import subprocess
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from vibroseed.cli import app
from vibroseed.runs.repose import (
    cone_radius,
    fit_flank,
    floor_layer,
    heap_surface,
    run_repose,
)
from vibroseed.scenario import load_scenario
from vibroseed.studies.evaluators import DemEvaluator

from .test_examples import METERING_TINY

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "design_study" / "design_study.sh"
HEAP = ["bed.seeds=400", "run.settle_energy_ratio=1e-3"]


def test_surface_fit_recovers_a_known_cone():
    # seeds on the surface of a 25 degree cone: the fitted flank angle is 25 degrees
    rng = np.random.default_rng(0)
    rho = rng.uniform(0, 0.03, 4000)
    phi = rng.uniform(-np.pi, np.pi, 4000)
    r = np.full(4000, 1.4e-3)
    h_top = np.tan(np.radians(25)) * (0.03 - rho)
    pos = np.column_stack([rho * np.cos(phi), rho * np.sin(phi), h_top - r])
    centres, top = heap_surface(pos, r, 0.0, 2.8e-3)
    angle, se, *_ = fit_flank(centres, top)
    assert angle == pytest.approx(25.0, abs=1.0) and se < 1.0
    assert cone_radius(np.pi / 3 * 0.03**3 * np.tan(np.radians(25)), 25) == pytest.approx(0.03)
    xy = floor_layer(0.02, 1.4e-3, rng)
    d = np.hypot(*(xy[:, None, :] - xy[None, :, :]).transpose(2, 0, 1))
    assert d[~np.eye(len(xy), dtype=bool)].min() > 2 * 1.4e-3  # the floor layer's seeds never touch


def test_repose_angle_rises_with_friction(tmp_path):
    import numba

    threads = numba.get_num_threads()
    try:
        # the high-friction heap through the command line (writes summary.json, profile.csv, heap.png)
        res = CliRunner().invoke(
            app,
            [
                "repose",
                "--out",
                str(tmp_path),
                "--threads",
                "1",
                *sum((["--set", x] for x in [*HEAP, "contact.seed_seed.friction=0.5"]), []),
            ],
        )
        low = run_repose(load_scenario(None, [*HEAP, "contact.seed_seed.friction=0"])).summary
    finally:
        numba.set_num_threads(threads)
    assert res.exit_code == 0, res.output
    high = json.loads((tmp_path / "summary.json").read_text())
    assert high["status"] == "complete" and high["heap_at_rest"]
    for name in ("profile.csv", "heap.csv", "heap.png", "scenario.toml"):
        assert (tmp_path / name).is_file()
    se = np.hypot(low["repose_angle_se_deg"], high["repose_angle_se_deg"])
    assert high["repose_angle_deg"] > low["repose_angle_deg"] + 3 * se, (low, high)
    assert high["heap_height"] > low["heap_height"]
    res = CliRunner().invoke(app, ["repose", "--out", str(tmp_path), "--set", "bed.seeds=300"])
    assert res.exit_code == 2 and "--force" in res.output  # a finished heap is never overwritten


def test_dem_evaluator_runs_a_case_once(tmp_path):
    ev = DemEvaluator(tmp_path, "meter", base_overrides=METERING_TINY, workers=1, threads_per_case=1)
    point = {"vibration.frequency": 11.0}
    try:
        first = ev.evaluate([point])[0]
    finally:
        ev.close()
    assert first["status"] == "complete" and first["holes_scored"] == 2
    folder = ev.folder(point)
    assert (folder / "summary.json").is_file()
    mtime = (folder / "summary.json").stat().st_mtime_ns
    again = DemEvaluator(tmp_path, "meter", base_overrides=METERING_TINY, workers=1)
    assert again.evaluate([point])[0] == first
    assert again._client is None  # nothing was run: no cluster was started
    assert (folder / "summary.json").stat().st_mtime_ns == mtime
    # another base scenario is another case
    assert DemEvaluator(tmp_path, "meter", base_overrides=METERING_TINY[:-1]).folder(point) != folder


def test_design_study_example_runs(tmp_path):
    data = tmp_path / "measured.csv"
    # the example's table is read as in the study (it must parse); the smoke run fits one point of
    # it on the tiny bed's plate speed
    from vibroseed.studies.calibrate import read_measurements

    assert read_measurements(EXAMPLE.parent / "measured.csv")[0].point["vibration.frequency"] == 10.5
    data.write_text("vibration.frequency,holes,pass,label\n10.5,250,240,paper's optimum (illustrative)\n")
    env = {
        **os.environ,
        "OUT": str(tmp_path / "study"),
        "DATA": str(data),
        "TRIALS": "2",
        "CONFIRM": "0",
        "CAL_ARGS": "--grid 1 --max-evals 2 --scan 0",
        "OPT_ARGS": "--startup 2",
        "VARY1": "vibration.frequency=10:12",
        "VARY2": "suction.vacuum=2500:3500",
    }
    extra = sum((["--set", s] for s in METERING_TINY), []) + ["--workers", "1", "--threads-per-case", "1"]
    res = subprocess.run(["bash", str(EXAMPLE), *extra], env=env, capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stderr[-3000:]
    fit = json.loads((tmp_path / "study" / "calibrate" / "fit.json").read_text())
    assert "suction.discharge_coefficient" in fit["parameters"]
    best = json.loads((tmp_path / "study" / "optimize" / "best.json").read_text())
    assert best["status"] == "complete" and best["n_trials_complete"] + best["n_trials_failed"] == 2
    assert (tmp_path / "study" / "optimize" / "trials.csv").is_file()
