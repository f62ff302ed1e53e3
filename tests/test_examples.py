"""Every example runs (as a smoke test: one tiny case of the same sweep)."""

import csv
import os
import subprocess
from pathlib import Path

import pytest

from .test_sweep import TINY

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
ONE_POINT = {  # the same keys as the full study, one tiny value each
    "frequency_study.sh": {"VARY": "vibration.frequency=10.5"},
    "amplitude_study.sh": {"VARY": "vibration.amplitude=0.004"},
    "layer_study.sh": {"VARY": "bed.seeds=40"},
    "kv_grid_study.sh": {"VARY": "vibration.frequency=10.5", "VARY2": "vibration.amplitude=0.004"},
}


def test_every_example_is_covered():
    assert {p.name for p in EXAMPLES.glob("*.sh")} == set(ONE_POINT)


@pytest.mark.parametrize("script", sorted(ONE_POINT))
def test_example_runs(script, tmp_path):
    env = {**os.environ, "OUT": str(tmp_path), "SEEDS": "1", **ONE_POINT[script]}
    extra = sum((["--set", s] for s in TINY), []) + ["--workers", "1"]
    res = subprocess.run(["bash", str(EXAMPLES / script), *extra], env=env, capture_output=True, text=True,
                         timeout=600)
    assert res.returncode == 0, res.stderr[-2000:]
    with open(tmp_path / "results.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert [r["status"] for r in rows] == ["complete"]
    assert (tmp_path / "G0_vs_" f"{ONE_POINT[script]['VARY'].split('=')[0].split('.')[-1]}.png").is_file()
