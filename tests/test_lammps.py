"""The LAMMPS bridge: the exported deck against a reviewed reference, the mapping measured in
LAMMPS against the closed form, the bridge end to end, and its read-back analysis against
vibroseed's own. Tests that need LAMMPS are skipped (with the reason) when it is not installed."""

import gzip
import json
import math
import os
import shutil
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from vibroseed.cli import app
from vibroseed.lammps import (
    LammpsError,
    deck_text,
    export_deck,
    find_lammps,
    lammps_command,
    make_plan,
    measure_restitution,
    normalised_deck,
    require_granular,
    summarise,
)
from vibroseed.runs.simulate import run_simulation
from vibroseed.scenario import load_scenario

DATA = Path(__file__).parent / "data" / "lammps_paper"
runner = CliRunner()
TINY = [
    "bed.seeds=80",
    "tray.length=0.012",
    "tray.width=0.012",
    "run.transient=0.1",
    "run.sample=0.2",
    "run.sample_rate=500",
]


def _lammps_or_skip() -> str:
    try:
        exe = find_lammps()
        require_granular(exe)
    except LammpsError as err:
        pytest.skip(f"LAMMPS with GRANULAR is not installed here ({err})")
    return exe


# -- the deck ---------------------------------------------------------------


def test_paper_deck_matches_reviewed_reference(tmp_path):
    """Any change of the exported deck, data file or plan for the paper scenario fails here:
    review the new deck, then replace tests/data/lammps_paper/ with the new export."""
    res = runner.invoke(app, ["export-lammps", "--out", str(tmp_path / "deck")])
    assert res.exit_code == 0, res.output
    d = tmp_path / "deck"
    assert normalised_deck((d / "in.vibroseed").read_text()) == normalised_deck((DATA / "in.vibroseed").read_text())
    ref_data = gzip.decompress((DATA / "seeds.data.gz").read_bytes()).decode()
    assert (d / "seeds.data").read_text() == ref_data
    got, ref = (json.loads(p.read_text()) for p in (d / "deck.json", DATA / "deck.json"))
    got.pop("vibroseed_version"), ref.pop("vibroseed_version")
    assert got == ref


def test_deck_maps_the_scenario(tmp_path):
    s = load_scenario(
        None,
        [
            'tray.sides="walls"',
            "contact.clamp_normal_force=true",
            "vibration.frequency=12.5",
            "vibration.amplitude=0.003",
        ],
    )
    text = deck_text(s, make_plan(s))
    kn, cn, kt, ct, mu = s.pair_parameters("seed_wall")
    wall = (
        f"hooke {kn!r} {cn!r} tangential linear_history {kt!r} {ct / cn!r} {mu!r} damping velocity "
        "rolling none twisting none limit_damping"
    )
    assert f"fix floor_vib tray wall/gran granular {wall} zplane -0.003 NULL wiggle z 0.003 0.08" in text
    assert "boundary f f fm" in text and "xplane 0.0 0.056 wiggle z" in text and "yplane 0.0 0.056" in text
    assert text.count("limit_damping") == 7  # the pair; floor, x and y walls, static and vibrating
    plan = make_plan(s)
    assert plan.quarter_steps == 2000 and plan.phase_error_rad == pytest.approx(0.0, abs=1e-12)
    # the default: unclamped, periodic
    s0 = load_scenario(None, [])
    t0 = deck_text(s0, make_plan(s0))
    assert "limit_damping" not in t0 and "boundary p p fm" in t0 and "xplane" not in t0


def test_sample_steps_are_vibroseeds():
    s = load_scenario(None, [])
    plan = make_plan(s)
    dts, dt = plan.sample_interval, plan.dt
    for k in (0, 1, 57, len(plan.sample_steps) - 1):
        assert plan.sample_steps[k] == int(math.floor(k * dts / dt + 1e-9))
    assert len(plan.sample_steps) == (plan.first_period + plan.window_periods) * plan.samples_per_period


def test_unsupported_scenarios_are_clear_errors(tmp_path):
    s = load_scenario(None, ["tray.mass=2.0"])
    with pytest.raises(LammpsError, match=r"tray\.mass = 2\.0: .*allowed: tray\.mass unset"):
        export_deck(s, tmp_path)
    s = load_scenario(None, ["contact.seed_seed.cn=0.0"])
    with pytest.raises(LammpsError, match=r"contact\.seed_seed\.ct = 0\.1927 with cn = 0"):
        export_deck(s, tmp_path)


def test_export_never_overwrites(tmp_path):
    out = str(tmp_path / "deck")
    assert runner.invoke(app, ["export-lammps", "--set", "bed.seeds=50", "--out", out]).exit_code == 0
    res = runner.invoke(app, ["export-lammps", "--set", "bed.seeds=50", "--out", out])
    assert res.exit_code == 2 and "--force" in res.output
    assert runner.invoke(app, ["export-lammps", "--set", "bed.seeds=50", "--out", out, "--force"]).exit_code == 0


def test_missing_lammps_is_a_clear_error(tmp_path, monkeypatch):
    monkeypatch.setenv("PATH", str(tmp_path))
    monkeypatch.delenv("VIBROSEED_LAMMPS", raising=False)
    with pytest.raises(LammpsError, match="LAMMPS not found: none of lmp, lmp_serial, lmp_mpi.*apt-get install"):
        find_lammps()
    res = runner.invoke(app, ["simulate", "--engine", "lammps", "--out", str(tmp_path / "o")])
    assert res.exit_code == 2 and "LAMMPS not found" in res.output
    res = runner.invoke(app, ["simulate", "--engine", "gromacs", "--out", str(tmp_path / "o")])
    assert res.exit_code == 2 and "allowed builtin, lammps" in res.output
    monkeypatch.setenv("PATH", os.environ.get("PATH", ""))


def test_lammps_without_granular_is_refused(tmp_path):
    fake = tmp_path / "lmp"
    fake.write_text(
        "#!/bin/sh\ncat <<'EOF'\n\nLarge-scale Atomic/Molecular Massively Parallel Simulator - "
        "1 Jan 2020\n\nInstalled packages:\n\nKSPACE MOLECULE\n\n* Atom styles:\n\natomic full\n\n"
        "* Pair styles:\n\nlj/cut\n\n* Fix styles\n\nnve\n\nEOF\n"
    )
    fake.chmod(0o755)
    with pytest.raises(LammpsError, match="lacks package GRANULAR, atom_style sphere, pair_style granular"):
        require_granular(str(fake))
    with pytest.raises(LammpsError, match="--mpi 0: must be >= 1"):
        lammps_command(tmp_path, 0, str(fake))


def test_summarise_reproduces_vibroseeds_analysis():
    """The read-back's analysis, fed vibroseed's own series, gives vibroseed's summary."""
    for extra in ([], ['run.transient="auto"', "run.transient_max=0.6"]):
        s = load_scenario(None, TINY + extra)
        r = run_simulation(s)
        sm = r.summary
        mine, window, _ = summarise(
            s,
            r.t,
            r.G,
            r.h_v,
            r.tray_z,
            r.floor_force,
            r.v_mean,
            np.zeros_like(r.t),
            r.h_s,
            sm["settle_time_s"],
            0,
            0,
            sm["wall_time_s"],
            80 * s.seed_mass,
        )
        assert window == r.window
        skip = {"granular_temperature", "temperature_ratio", "regime", "particle_steps_per_second", "warnings"}
        skip.add("backend")  # which of vibroseed's engines made the steps: not the read-back's to know
        for k, v in sm.items():
            if k not in skip:
                assert mine[k] == pytest.approx(v, rel=1e-12, abs=1e-15) if isinstance(v, float) else mine[k] == v, k


# -- with LAMMPS ----------------------------------------------------------------


@pytest.mark.parametrize("clamp", [False, True])
def test_lammps_restitution_is_the_closed_form(clamp):
    """The mapping, measured: one normal collision in LAMMPS at a step 100 x finer than the paper's
    (about 850 steps per contact, where the discretisation error of either integrator is below
    1e-3) gives the restitution of contact theory for both pair types, clamped or not."""
    _lammps_or_skip()
    s = load_scenario(None, ["run.timestep=1e-7", f"contact.clamp_normal_force={str(clamp).lower()}"])
    theory = {r.pair: r.restitution for r in s.contact_reports()}
    for pair in ("seed_wall", "seed_seed"):
        m = measure_restitution(s, pair, phases=2)
        assert m["restitution_mean"] == pytest.approx(theory[pair], abs=2e-3), pair


def test_hertz_mindlin_collision_maps_one_to_one():
    """Hertz–Mindlin (the bench bed's: the rapeseed preset's material on the paper's seed), one
    normal collision per pair at 0.5 m/s and 0.1 us (about 1200 steps per contact) in both codes:
    the restitution of the damped Hertz collision (scipy) and its contact time. LAMMPS gets
    ``hertz 4/3E*`` with ``damping tsuji`` at the e whose alpha(e) is vibroseed's damping, so the
    two codes integrate the same force law; the contact time as counted steps (one step of 0.1 us
    either way)."""
    _lammps_or_skip()
    from vibroseed.studies.lammps_compare import hertz_collisions

    for row in hertz_collisions(dt=1e-7, speed=0.5):
        th, v, lm = row["theory"], row["vibroseed"], row["lammps"]
        for code in (v, lm):
            assert code["restitution"] == pytest.approx(th["restitution"], abs=1e-3), row
            assert code["contact_time"] == pytest.approx(th["contact_time"], abs=2e-7 + 1e-3 * th["contact_time"]), row


def test_bridge_end_to_end(tmp_path):
    """simulate --engine lammps on a tiny bed writes the built-in engine's files, from LAMMPS' run."""
    _lammps_or_skip()
    out = tmp_path / "run"
    args = ["simulate", "--engine", "lammps", "--out", str(out)] + [a for o in TINY for a in ("--set", o)]
    if shutil.which("mpirun"):
        args += ["--mpi", "2"]
    res = runner.invoke(app, args)
    assert res.exit_code == 0, res.output
    sm = json.loads((out / "summary.json").read_text())
    assert sm["engine"] == "lammps" and sm["status"] == "complete" and sm["n_seeds"] == 80
    for k in (
        "kv",
        "h_s",
        "G0",
        "H0",
        "G_harmonics",
        "H_harmonics",
        "transient_periods",
        "wall_time_s",
        "particle_steps_per_second",
    ):
        assert k in sm
    assert (out / "series.png").is_file() and (out / "lammps" / "in.vibroseed").is_file()
    ser = np.genfromtxt(out / "series.csv", delimiter=",", names=True)
    spp = sm["samples_per_period"]
    assert len(ser) == (2 + 4) * spp  # transient 0.1 s -> 2 periods, sample 0.2 s -> 4 (whole, even)
    s = load_scenario(None, TINY)
    # series.csv holds 10 significant digits (of t too: A w x 5e-11 s)
    assert ser["tray_z"] == pytest.approx(s.vibration.amplitude * np.sin(2 * np.pi * 10.5 * ser["t"]), abs=1e-10)
    # at t = 0 the bed is the settled bed of h_s (rested a quarter period longer): H = 1
    assert ser["H"][0] == pytest.approx(1.0, abs=0.01)
    assert sm["lammps_quarter_period_rest_steps"] == 2381
    # a second run into the same folder is refused
    again = runner.invoke(app, args)
    assert again.exit_code == 2 and "--force" in again.output


def test_benchmark_deck_times_the_vibration_runs(tmp_path):
    """The benchmark's deck: a bed vibroseed settled, no settling, warm-up, then the timed runs,
    whose Loop times the benchmark reads."""
    from vibroseed.lammps import run_deck, timed_loops
    from vibroseed.runs.bed_setup import build_bed

    s = load_scenario(None, TINY)
    eng = build_bed(s)
    state = {k: getattr(eng, k) for k in ("pos", "vel", "omega", "radius", "mass")}
    plan = export_deck(s, tmp_path, "bench", 2, state=state, bench_steps=50, bench_warmup=30, settled=True)
    text = (tmp_path / "in.vibroseed").read_text()
    assert plan.settle_max_steps == 0 and "jump SELF settled" in text
    assert text.count("run 50\n") == 2 and "run 30\n" in text
    _lammps_or_skip()
    loops = timed_loops(run_deck(tmp_path))
    assert [lp["steps"] for lp in loops] == [50, 50] and all(lp["atoms"] == 80 for lp in loops)


def test_lammps_tangential_spring_and_dashpot_are_vibroseeds():
    """The tangential mapping (kt, ct as ct/cn of the normal damping), measured: a seed resting
    on the floor under gravity, pushed sideways so gently that it sticks (spring force ~3e-5 N
    against a friction limit of 6e-5 N), rocks on the contact's damped tangential spring and
    ends rolling at 5/7 of its push. Both codes follow the same motion: at a 0.1 us step the
    discretisations differ by ~1e-4 of it (measured), the tolerance is 1e-3."""
    from vibroseed.engine import Engine
    from vibroseed.engine import params as P
    from vibroseed.lammps import single_seed

    _lammps_or_skip()
    s = load_scenario(None, [])
    r, m, pp = s.seed.radius, s.seed_mass, s.pair_parameters("seed_wall")
    dt, v0, steps = 1e-7, 1e-4, 1500
    z0 = r - m * 9.81 / pp[0]
    p = P.pack(
        dt=dt,
        gravity=9.81,
        lx=0.05,
        ly=0.05,
        periodic=True,
        clamp=False,
        max_overlap=0.5,
        skin=1e-4,
        seed_seed=pp,
        seed_wall=pp,
    )
    eng = Engine(np.array([[0.025, 0.025, z0]]), np.array([[v0, 0.0, 0.0]]), np.array([r]), np.array([m]), p)
    eng.run(steps)
    vel, om = single_seed(pp, r, m, dt, z0, (v0, 0.0, 0.0), steps, gravity=9.81)
    assert vel[0] == pytest.approx(eng.vel[0, 0], rel=1e-3)
    assert om[1] == pytest.approx(eng.omega[0, 1], rel=1e-3)
    assert abs(eng.vel[0, 0] - v0) > 0.1 * v0  # the contact did act: the seed is far from its push
    # with the tangential dashpot dropped, the motion differs by far more than the tolerance
    vel0, _ = single_seed((pp[0], pp[1], pp[2], 0.0, pp[4]), r, m, dt, z0, (v0, 0.0, 0.0), steps, gravity=9.81)
    assert abs(vel0[0] - eng.vel[0, 0]) > 1e-2 * abs(eng.vel[0, 0])


def test_log_reader():
    from vibroseed.lammps import parse_log

    log = (
        'print "VIBROSEED vibration start step ${v0}"\nVIBROSEED vibration start step 100\n'
        "   Step c_mean[1] \n       100 0.5 \nWARNING: something (src/x.cpp:1)\n       101 0.25 \n"
        "Loop time of 1.5 on 2 procs for 1 steps with 80 atoms\n\n       7 junk\n"
    )
    p = parse_log(log)
    assert p["markers"] == [(0, "vibration start step 100")]
    assert p["blocks"][0]["rows"] == [[100.0, 0.5], [101.0, 0.25]]
    assert p["loops"] == [{"seconds": 1.5, "procs": 2, "steps": 1, "atoms": 80, "after_block": 1}]
