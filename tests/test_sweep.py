"""Sweeps: grid expansion, a real sweep on a local Dask cluster, resume, failure isolation."""

import csv
import json

import pytest
from typer.testing import CliRunner

from vibroseed.cli import app
from vibroseed.runs.simulate import run_simulation
from vibroseed.scenario import load_scenario
from vibroseed.studies.sweep import (
    SweepError,
    default_layout,
    expand,
    parse_vary,
    run_sweep,
)

TINY = [
    "bed.seeds=40",
    "tray.length=0.012",
    "tray.width=0.012",
    "run.settle_energy_ratio=1e-3",
    "run.transient=0.1",
    "run.sample=0.1",
    "run.sample_rate=500",
]


def test_parse_vary_range_and_list():
    assert parse_vary("vibration.frequency=10:12:0.5") == ("vibration.frequency", [10.0, 10.5, 11.0, 11.5, 12.0])
    assert parse_vary("bed.seeds=100:300:100") == ("bed.seeds", [100, 200, 300])
    assert parse_vary("vibration.frequency=10,10.5,11") == ("vibration.frequency", [10, 10.5, 11])
    assert parse_vary("tray.sides=walls,periodic") == ("tray.sides", ["walls", "periodic"])
    for bad in (
        "vibration.frequency",
        "frequency=1:2:1",
        "vibration.frequency=2:1:1",
        "vibration.frequency=1:2:0",
        "vibration.frequency=a:b:c",
    ):
        with pytest.raises(SweepError):
            parse_vary(bad)


def test_grid_expansion_order_and_seeds():
    cases = expand(["vibration.frequency=10,11", "vibration.amplitude=0.003,0.004"], seeds=2)
    assert len(cases) == 8
    assert cases[0].values == {"vibration.frequency": 10, "vibration.amplitude": 0.003, "run.random_seed": 1}
    assert cases[1].values["run.random_seed"] == 2
    assert cases[-1].values == {"vibration.frequency": 11, "vibration.amplitude": 0.004, "run.random_seed": 2}
    assert len({c.name for c in cases}) == 8
    # the folder depends on the values and the base, not on the position in the grid
    again = expand(["vibration.frequency=9,10,11", "vibration.amplitude=0.003,0.004"], seeds=2)
    assert {c.name for c in cases} <= {c.name for c in again}
    other_base = expand(["vibration.frequency=10,11", "vibration.amplitude=0.003,0.004"], seeds=2, base="x")
    assert not {c.name for c in cases} & {c.name for c in other_base}
    with pytest.raises(SweepError, match="twice"):
        expand(["vibration.frequency=1,2", "vibration.frequency=3"])


def test_default_layout():
    assert default_layout(10, cores=2) == (2, 1)
    assert default_layout(1, cores=2) == (1, 2)


def test_bad_case_fails_before_anything_runs(tmp_path):
    with pytest.raises(SweepError, match="vibration.frequency"):
        run_sweep("simulate", ["vibration.frequency=10,-1"], tmp_path, base_overrides=TINY)
    # 5e-5 s is above the seed-wall stability limit: refused with the case, before any runs
    with pytest.raises(SweepError, match="case 1 .*run.timestep = 5e-05 s is unstable"):
        run_sweep("simulate", ["run.timestep=1e-5,5e-5"], tmp_path, base_overrides=TINY)
    assert not (tmp_path / "results.csv").exists()


def test_sweep_on_local_dask_cluster_resumes_and_isolates_failures(tmp_path):
    # 0.1 ms is too short for the bed to settle: those cases fail while running, alone
    varies = ["vibration.frequency=10.5,12", "run.settle=1,1e-4"]
    rep = run_sweep("simulate", varies, tmp_path, base_overrides=TINY, workers=2, threads_per_case=1)
    assert rep.ran == 4 and rep.skipped == 0
    assert len(rep.failed) == 2 and all("run.settle" in f for f in rep.failed)
    with open(tmp_path / "results.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert [r["status"] for r in rows] == ["complete", "failed", "complete", "failed"]
    ok = rows[0]
    assert float(ok["vibration.frequency"]) == 10.5
    case_dir = tmp_path / ok["case"]
    case_summary = json.loads((case_dir / "summary.json").read_text())
    assert case_summary["frequency"] == 10.5
    # a case on a worker is the same run as here, bit for bit (any thread count)
    here = run_simulation(load_scenario(None, [*TINY, "vibration.frequency=10.5", "run.settle=1"])).summary
    assert (case_summary["G0"], case_summary["H0"]) == (here["G0"], here["H0"])
    assert (case_dir / "series.csv").is_file() and (case_dir / "scenario.toml").is_file()
    assert "did not settle" in (tmp_path / rows[1]["case"] / "error.txt").read_text()
    stamp = (case_dir / "summary.json").stat().st_mtime_ns
    # run again: the finished cases are skipped (only the failed ones are retried)
    again = run_sweep("simulate", varies, tmp_path, base_overrides=TINY, workers=2, threads_per_case=1)
    assert again.skipped == 2 and again.ran == 2
    assert (case_dir / "summary.json").stat().st_mtime_ns == stamp


def test_cli_sweep(tmp_path):
    args = [
        "sweep",
        "--out",
        str(tmp_path),
        "--vary",
        "vibration.amplitude=0.003,0.004",
        "--workers",
        "1",
        *sum((["--set", s] for s in TINY), []),
    ]
    res = CliRunner().invoke(app, args)
    assert res.exit_code == 0, res.output
    assert (tmp_path / "results.csv").is_file()
    assert (tmp_path / "G0_vs_amplitude.png").is_file()
    res = CliRunner().invoke(app, args)
    assert res.exit_code == 0 and "2 finished before" in res.output
    bad = CliRunner().invoke(app, ["sweep", "--out", str(tmp_path), "--vary", "vibration.amplitude"])
    assert bad.exit_code == 2 and "KEY=START:STOP:STEP" in bad.output


def test_results_csv_takes_every_column(tmp_path):
    from vibroseed.studies.sweep import write_results

    cases = expand(["vibration.frequency=10,11"])
    (tmp_path / cases[0].name).mkdir()
    (tmp_path / cases[0].name / "summary.json").write_text(
        json.dumps({"status": "complete", "pass_index": 0.5, "pass_index_ci95": [0.4, 0.6]})
    )
    write_results(tmp_path, cases)  # the second case is pending: no interval columns
    with open(tmp_path / "results.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert rows[0]["pass_index_lo"] == "0.4" and rows[1]["pass_index_lo"] == ""
    assert rows[1]["status"] == "pending"


def test_one_case_runner_serves_sweeps_and_design_studies(tmp_path):
    from vibroseed.studies import evaluators, sweep
    from vibroseed.studies.run_registry import RUNS, run_case

    assert set(sweep.COMMANDS) <= set(RUNS) and set(evaluators.DEM_COMMANDS) == set(RUNS)
    assert sweep.run_case is run_case  # the sweep's workers run the registry's case body
    rec = run_case("animate", None, [], [], str(tmp_path / "c"), 1)
    assert rec["status"] == "failed" and "allowed simulate, meter, repose" in rec["error"]
    assert (tmp_path / "c" / "error.txt").read_text().startswith("ValueError: command 'animate'")
