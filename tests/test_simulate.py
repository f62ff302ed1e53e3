"""The simulate protocol end to end on a small bed, and the command line."""

import json

import numpy as np
import pytest
from typer.testing import CliRunner

from vibroseed.cli import app
from vibroseed.engine import SimulationError
from vibroseed.runs.simulate import run_simulation
from vibroseed.scenario import load_scenario

SMALL = [
    "bed.seeds=150",
    "tray.length=0.02",
    "tray.width=0.02",
    "run.transient=0.2",
    "run.sample=0.2",
    "run.sample_rate=500",
]

REQUIRED = (
    "kv",
    "h_s",
    "G0",
    "H0",
    "G_harmonics",
    "H_harmonics",
    "transient_periods",
    "n_seeds",
    "wall_time_s",
    "particle_steps_per_second",
)


@pytest.fixture(scope="module")
def small_result():
    return run_simulation(load_scenario(None, SMALL))


def test_summary_has_contract_keys(small_result):
    sm = small_result.summary
    for k in REQUIRED:
        assert k in sm
    assert sm["status"] == "complete" and sm["n_seeds"] == 150
    assert sm["kv"] == pytest.approx(1.7747, rel=1e-4)
    assert {h["label"] for h in sm["G_harmonics"]} == {"f/2", "f", "2f", "3f"}


def test_series_and_window(small_result):
    r = small_result
    spp = r.samples_per_period
    assert spp == round(500 / 10.5)
    s0, s1 = r.window
    assert s0 % spp == 0 and (s1 - s0) % (2 * spp) == 0  # whole, even number of periods
    assert (s1 - s0) / spp >= 0.2 * 10.5  # at least the requested duration
    assert np.allclose(np.diff(r.t), 1 / (10.5 * spp))
    assert np.allclose(r.tray_z, 4e-3 * np.sin(2 * np.pi * 10.5 * r.t))
    assert r.h_s >= 1.0
    # G0 is the window mean of G; H = h_v / h_s
    assert r.summary["G0"] == pytest.approx(np.mean(r.G[s0:s1]))
    assert np.allclose(r.H, r.h_v / r.h_s)


def test_same_seed_same_result(small_result):
    again = run_simulation(load_scenario(None, SMALL))
    assert np.array_equal(again.G, small_result.G)
    other = run_simulation(load_scenario(None, SMALL + ["run.random_seed=2"]))
    assert not np.array_equal(other.G, small_result.G)


def test_unstable_step_refused():
    from vibroseed.engine import SimulationError

    with pytest.raises(SimulationError, match="unstable"):
        run_simulation(load_scenario(None, SMALL + ["run.timestep=5e-5"]))


runner = CliRunner()


def test_cli_simulate_writes_outputs_and_protects_them(tmp_path):
    out = tmp_path / "run"
    args = ["simulate", "--out", str(out), "--no-plots", *sum((["--set", s] for s in SMALL), [])]
    res = runner.invoke(app, args)
    assert res.exit_code == 0, res.output
    assert (out / "series.csv").is_file() and (out / "scenario.toml").is_file()
    header = (out / "series.csv").read_text().splitlines()[0]
    assert header.startswith("t,G,H,tray_z")
    sm = json.loads((out / "summary.json").read_text())
    assert sm["status"] == "complete"
    # the resolved scenario reproduces the run
    assert load_scenario(out / "scenario.toml").bed.seeds == 150
    again = runner.invoke(app, args)
    assert again.exit_code != 0 and "already holds a finished run" in again.output


def test_cli_simulate_writes_figures(tmp_path):
    out = tmp_path / "fig"
    res = runner.invoke(app, ["simulate", "--out", str(out), *sum((["--set", s] for s in SMALL), [])])
    assert res.exit_code == 0, res.output
    assert (out / "series.png").stat().st_size > 1000 and (out / "spectra.png").stat().st_size > 1000


def test_cli_bad_key_is_a_clear_error(tmp_path):
    res = runner.invoke(app, ["simulate", "--out", str(tmp_path), "--set", "vibration.frequncy=3"])
    assert res.exit_code == 2
    assert "vibration.frequncy" in res.output and "allowed here" in res.output
    assert "Traceback" not in res.output


def test_cli_contact_json(tmp_path):
    res = runner.invoke(app, ["contact", "--out", str(tmp_path)])
    assert res.exit_code == 0, res.output
    data = json.loads((tmp_path / "contact.json").read_text())
    pairs = {p["pair"]: p for p in data["pairs"]}
    assert pairs["seed_seed"]["restitution"] == pytest.approx(0.366, abs=1e-3)
    assert pairs["seed_seed"]["restitution_whole_seed_mass"] == pytest.approx(0.5, abs=1e-3)
    assert pairs["seed_wall"]["steps_per_contact"] == pytest.approx(8.3, abs=0.05)


def test_cli_contact_measure(tmp_path):
    res = runner.invoke(
        app, ["contact", "--measure", "--phases", "4", "--out", str(tmp_path), "--set", "run.timestep=1e-6"]
    )
    assert res.exit_code == 0, res.output
    pairs = {p["pair"]: p for p in json.loads((tmp_path / "contact.json").read_text())["pairs"]}
    for p in pairs.values():
        # ~85 steps per contact: measured within 1 % of theory (see test_collisions for 0.5 %)
        assert p["measured"]["restitution_mean"] == pytest.approx(p["restitution"], rel=1e-2)


def test_cli_bench_json():
    res = runner.invoke(
        app, ["bench", "--cases", "tray-1k", "--threads", "1", "--steps", "50", "--repeats", "2", "--json"]
    )
    assert res.exit_code == 0, res.output
    data = json.loads(res.stdout[res.stdout.index("{") :])
    case = data["cases"][0]
    assert case["seeds"] == 1000 and case["threads"] == 1 and case["steps"] == 50 and case["repeats"] == 2
    # the rates are the seeds' steps over the median and the best wall time of the repeats
    assert case["particle_steps_per_second"] == pytest.approx(1000 * 50 / case["wall_s"], rel=1e-12)
    assert case["best_particle_steps_per_second"] >= case["particle_steps_per_second"]
    assert case["ns_per_particle_step"] * case["particle_steps_per_second"] == pytest.approx(1e9, rel=1e-12)


def test_interleaved_ratio_times_whole_periods_of_both_beds():
    """The alternating scaling measurement runs the small bed one whole period after each piece of
    the large bed's periods, and refuses beds of different periods (bookkeeping only: no timing
    asserted)."""
    from vibroseed.runs.bed_setup import build_bed
    from vibroseed.studies.bench import bench_scenario, interleaved_ratio

    eng = build_bed(bench_scenario(300))
    st = eng.state()
    q = interleaved_ratio((300, st, 40), (300, st, 40), threads=1, periods=2, chunks=4)
    assert q["large_steps"] == 2 * 40 and q["small_steps"] == 2 * 4 * 40
    with pytest.raises(ValueError, match="periods differ"):
        interleaved_ratio((300, st, 40), (300, st, 41), threads=1)


def test_cli_scenario_prints_resolved_toml():
    res = runner.invoke(app, ["scenario", "--set", "bed.seeds=77"])
    assert res.exit_code == 0 and "seeds = 77" in res.stdout and "kn = 15000.0" in res.stdout


def test_auto_transient_starts_window_after_detected_periodic_state():
    s = load_scenario(None, [*SMALL[:3], 'run.transient="auto"', "run.sample=0.2", "run.sample_rate=500"])
    r = run_simulation(s)
    sm = r.summary
    assert sm["periodic_state_reached"]
    k = sm["transient_periods"]
    spp = r.samples_per_period
    # detection needs run.periodic_confirm matching periods after the onset; the window
    # then starts at the next whole period
    assert r.window[0] == (k + s.run.periodic_confirm) * spp
    assert not any("sampling began" in w for w in sm["warnings"])


def test_whole_bed_on_a_dynamic_tray():
    # A tray 100x heavier than the bed moves almost as the prescribed one: the
    # seeds' mean force (their weight ~ 3 % of M g here) and their impacts perturb the
    # fundamental by about the mass ratio (1 %), so 3 % bounds it. A tray as light as
    # the bed, driven above its suspension's resonance (mass-controlled), is slowed:
    # were the bed riding it rigidly, the amplitude would halve; the bed is tossed, so
    # less, but at least 10 %.
    heavy = run_simulation(load_scenario(None, SMALL + ["tray.mass=0.3"]))
    sm = heavy.summary
    assert sm["mass_ratio"] == pytest.approx(150 * 2e-5 / 0.3)
    assert sm["tray_amplitude"] == pytest.approx(4e-3, rel=0.03)
    light = run_simulation(load_scenario(None, SMALL + ["tray.mass=0.003", "tray.suspension_frequency=3"]))
    # The light tray, against the closed form of the same tray with its load as pure mass: the
    # drive F0 = A |k - M w^2 + i c w| gives the empty tray A; the bed riding it rigidly (mass
    # M + m, no dissipation) would give F0 / |k - (M + m) w^2 + i c w| = 0.496 A. A tossed bed
    # adds less mass on average but dissipates in its inelastic impacts, which the rigid load
    # does not: measured 0.35 A, below the rigid value (an earlier comment here guessed the
    # reduction would be smaller than the rigid bed's; it is larger). What holds for any
    # passive load on this mass-controlled drive (10.5 Hz above the 3 Hz suspension): the
    # amplitude falls below A, here by far more than the heavy tray's 1 %.
    w, M, m = 2 * np.pi * 10.5, 0.003, 150 * 2e-5
    k = M * (2 * np.pi * 3) ** 2
    c = 2 * 0.5 * np.sqrt(k * M)
    rigid = 4e-3 * abs(k - M * w**2 + 1j * c * w) / abs(k - (M + m) * w**2 + 1j * c * w)
    assert rigid == pytest.approx(0.496 * 4e-3, rel=1e-2)
    assert light.summary["tray_amplitude"] < 0.9 * 4e-3
    # the series' tray height is the engine's, not the prescribed sine
    assert not np.allclose(light.tray_z, 4e-3 * np.sin(2 * np.pi * 10.5 * light.t), atol=1e-4)


def test_dynamic_tray_step_check():
    with pytest.raises(SimulationError, match="suspension"):
        run_simulation(load_scenario(None, SMALL + ["tray.mass=0.3", "tray.suspension_frequency=5000"]))


def test_population_collision_in_summary(small_result):
    sm = small_result.summary
    assert sm["regime"] in ("bouncing", "boiling")  # Kv 1.775: the bed leaves the tray each period
    assert sm["bed_flights"] >= 3
    assert 0.0 < sm["bed_flight_fraction"] < 1.0
    assert sm["inelastic_takeoff_phase_deg"] == pytest.approx(np.degrees(np.arcsin(1 / sm["kv"])))
