"""Every example runs (as a smoke test: one tiny case of the same sweep)."""

import csv
import os
import subprocess
from pathlib import Path

import pytest

from .test_metering import SMALL as SMALL_METERING
from .test_sweep import TINY

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
ONE_POINT = {  # the same keys as the full study, one tiny value each
    "frequency_study.sh": {"VARY": "vibration.frequency=10.5"},
    "amplitude_study.sh": {"VARY": "vibration.amplitude=0.004"},
    "layer_study.sh": {"VARY": "bed.seeds=40"},
    "kv_grid_study.sh": {"VARY": "vibration.frequency=10.5", "VARY2": "vibration.amplitude=0.004"},
    "metering_frequency_study.sh": {"VARY": "vibration.frequency=10.5"},
    "metering_vacuum_study.sh": {"VARY": "suction.vacuum=3000"},
    "metering_speed_study.sh": {"VARY": "suction.plate_speed=30"},
}
METERING_TINY = [*SMALL_METERING[:-2], "suction.holes_scored=2", "suction.clearance=0.0102"]


def test_every_example_is_covered():
    assert {p.name for p in EXAMPLES.glob("*.sh")} == set(ONE_POINT)


@pytest.mark.parametrize("script", sorted(ONE_POINT))
def test_example_runs(script, tmp_path):
    env = {**os.environ, "OUT": str(tmp_path), "SEEDS": "1", **ONE_POINT[script]}
    tiny = METERING_TINY if script.startswith("metering") else TINY
    if script == "metering_speed_study.sh":
        tiny = [t for t in tiny if not t.startswith("suction.plate_speed")]
    extra = sum((["--set", s] for s in tiny), []) + ["--workers", "1"]
    res = subprocess.run(["bash", str(EXAMPLES / script), *extra], env=env, capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stderr[-2000:]
    with open(tmp_path / "results.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert [r["status"] for r in rows] == ["complete"]
    metric = "pass_index" if script.startswith("metering") else "G0"
    assert (tmp_path / f"{metric}_vs_{ONE_POINT[script]['VARY'].split('=')[0].split('.')[-1]}.png").is_file()


def test_the_suction_drum_device_runs_through_simulate_and_meter(tmp_path):
    """examples/suction_drum: its meshes made by its script, the bed shaken in the mesh tray, seeds
    metered by the mesh drum, the device drawn; a tiny case (one layer, two holes scored)."""
    tiny = [
        "bed.layers=1.0",
        "run.settle_energy_ratio=1e-3",
        "run.transient=0.1",
        "run.sample=0.1",
        "suction.holes_scored=2",
        "suction.plate_speed=30",
    ]
    env = {**os.environ, "OUT": str(tmp_path), "EVERY": "20"}
    script = EXAMPLES / "suction_drum" / "run.sh"
    args = ["bash", str(script), *sum((["--set", s] for s in tiny), [])]
    res = subprocess.run(args, env=env, capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stderr[-2000:]
    for name in ("tray.stl", "drum.stl", "simulate/summary.json", "simulate/series.png", "meter/holes.csv"):
        assert (tmp_path / name).is_file(), name
    for name in ("meter/metering.png", "device.png"):
        assert (tmp_path / name).stat().st_size > 10_000, name
    import json

    summary = json.loads((tmp_path / "meter" / "summary.json").read_text())
    assert summary["holes_scored"] == 2
