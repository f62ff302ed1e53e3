"""Air-suction metering: the force law's limits, holding against gravity, singulation,
the gridded field, scoring and Wilson intervals, and small metering runs."""

import csv
import json
import math

import numpy as np
import pytest
from typer.testing import CliRunner

from vibroseed.cli import app
from vibroseed.engine import Engine, StaticTray
from vibroseed.metering import airflow as su
from vibroseed.metering import suction_plate as K
from vibroseed.metering.metering_run import metering_summary, run_metering
from vibroseed.physics.statistics import wilson_interval
from vibroseed.runs.bed_setup import engine_params
from vibroseed.scenario import load_scenario

# a small, fast metering case: a 20 mm patch with a thin bed, the plate turning 2x faster
SMALL = [
    "bed.seeds=150",
    "tray.length=0.02",
    "tray.width=0.02",
    "run.transient=0.1",
    "run.settle_energy_ratio=1e-3",
    "suction.plate_speed=30",
    "suction.holes_scored=8",
    "suction.clearance=0.0102",
]


def test_force_law_limits():
    s = load_scenario(None, ["suction.leak_gap=1e-12"])
    sc = s.suction
    a_seal = math.pi * su.seal_diameter(s) ** 2 / 4
    # sealed: the whole pressure difference on the seal area (to the leak's 1e-12 m: exact)
    assert su.hole_flow(s, 0.0)[1] == pytest.approx(sc.vacuum * a_seal, rel=1e-9)
    # far away: the open orifice's flow, no pressure force (curtain area >> orifice: the
    # remaining difference is (A_o / A_g)^2 / 2 ~ 1e-5 at 10 cm)
    q, f = su.hole_flow(s, 0.1)
    assert q == pytest.approx(su.open_flow(s), rel=1e-4)
    assert f < 1e-4 * sc.vacuum * a_seal
    # and the flow grows, the force falls, monotonically in between
    gaps = np.geomspace(1e-6, 1e-2, 40)
    qs, fs = np.array([su.hole_flow(s, g) for g in gaps]).T
    assert np.all(np.diff(qs) > 0) and np.all(np.diff(fs) < 0)


def test_seal_diameter_cone():
    s = load_scenario(None, [])
    # 60 deg cone 0.2 mm deep on a 1 mm throat: mouth 1 + 2 * 0.2 tan 30 = 1.231 mm, narrower
    # than the sphere's contact circle 2 r cos 30 = 2.42 mm: the seed rests on the mouth's rim
    assert su.seal_diameter(s) == pytest.approx(1e-3 + 0.4e-3 * math.tan(math.radians(30)))
    deep = load_scenario(None, ["suction.cone_depth=5e-3", "suction.plate_thickness=6e-3"])
    assert su.seal_diameter(deep) == pytest.approx(2 * 1.4e-3 * math.cos(math.radians(30)))


def test_sink_and_drag_limits():
    S = su.pack(load_scenario(None, []))
    q = 4e-5
    ax, rad = 5e-3, 0.0  # far from the mouth (rho >> a = 0.4 mm): point sink q / (2 pi rho^2)
    ua, ur = K.sink_velocity(S, q, ax, rad)
    assert -ua == pytest.approx(q / (2 * math.pi * ax**2), rel=1e-2)
    ua0, _ = K.sink_velocity(S, q, 0.0, 0.0)
    assert -ua0 == pytest.approx(q / (math.pi * 1e-6 / 4))  # at the mouth: q / A_h
    assert K.drag_coefficient(1e-4) == pytest.approx(24 / 1e-4, rel=1e-3)  # Stokes
    # Schiller-Naumann meets the Newton plateau at Re = 1000 within 0.5 %
    assert K.drag_coefficient(999.999) == pytest.approx(K.drag_coefficient(1000.0), rel=5e-3)


def _hanging(s, extra_seeds=()):
    """One seed seated under the lowest hole of a (nearly still) vertical disc, plus others."""
    r = s.seed.radius
    x, y = 0.5 * s.tray.length, 0.5 * s.tray.width
    a = 0.5 * su.seal_diameter(s)
    pos = [[x, y, s.suction.clearance - math.sqrt(r * r - a * a)]] + [list(p) for p in extra_seeds]
    n = len(pos)
    eng = Engine(np.array(pos), np.zeros((n, 3)), np.full(n, r), np.full(n, s.seed_mass), engine_params(s))
    eng.set_tray(StaticTray())
    eng.set_external(K.SuctionPlate(n, su.pack(s)))
    return eng


def _holding_vacuum_closed_form(s) -> float:
    """The vacuum that holds a seated seed against its weight, written out here (airflow's module
    docstring): the seal circle d_seal = min(d_h + 2 depth tan(a/2), 2 r cos(a/2)); the throat
    A_o = C_d pi d_h^2 / 4 and the leak curtain A_g = C_g pi d_seal s_leak in series,
    A_eff = (A_o^-2 + A_g^-2)^(-1/2); the pressure drop across the curtain, dP (A_eff / A_g)^2,
    on the seal area pi d_seal^2 / 4 balances m g."""
    sc, r = s.suction, s.seed.radius
    half = math.radians(sc.cone_angle) / 2
    d_seal = min(sc.hole_diameter + 2 * sc.cone_depth * math.tan(half), 2 * r * math.cos(half))
    a_o = sc.discharge_coefficient * math.pi * sc.hole_diameter**2 / 4
    a_g = sc.gap_coefficient * math.pi * d_seal * sc.leak_gap
    a_eff = (a_o**-2 + a_g**-2) ** -0.5
    return s.seed_mass * 9.81 / ((a_eff / a_g) ** 2 * math.pi * d_seal**2 / 4)  # g: the paper's 9.81


@pytest.mark.parametrize("factor, held", [(1.03, True), (0.97, False)])
def test_seed_on_a_hole_is_held_exactly_when_the_pressure_force_beats_its_weight(factor, held):
    base = load_scenario(None, ["suction.plate_speed=1e-3"])
    dp = _holding_vacuum_closed_form(base)  # 166 Pa for the defaults
    assert su.holding_vacuum(base) == pytest.approx(dp, rel=1e-12)
    s = load_scenario(None, ["suction.plate_speed=1e-3", f"suction.vacuum={factor * dp}"])
    eng = _hanging(s)
    z0 = eng.pos[0, 2]
    eng.run(int(0.1 / eng.dt))
    fell = z0 - eng.pos[0, 2]
    if held:
        assert fell < 1e-6
    else:
        assert fell > 1e-3


def test_no_vacuum_holds_nothing():
    s = load_scenario(None, ["suction.plate_speed=1e-3", "suction.vacuum=0"])
    eng = _hanging(s)
    eng.run(int(0.05 / eng.dt))
    assert eng.pos[0, 2] < s.suction.clearance - 3e-3


def test_a_blocked_hole_draws_a_second_seed_much_less():
    # a second seed 1.5 mm below the hole's mouth and 3 mm aside: its pull from an open hole,
    # then from the same hole with a seed seated in it (the flow falls to the leak)
    s = load_scenario(None, ["suction.plate_speed=1e-3"])
    r = s.seed.radius
    x, y, zc = 0.5 * s.tray.length, 0.5 * s.tray.width, s.suction.clearance
    second = (x + 3e-3, y, zc - r - 1.5e-3)
    blocked = _hanging(s, [second])
    blocked.run(1)
    pull_blocked = np.linalg.norm(blocked.ext_force[1])
    lone = Engine(np.array([second]), np.zeros((1, 3)), np.array([r]), np.array([s.seed_mass]), engine_params(s))
    lone.set_tray(StaticTray())
    lone.set_external(K.SuctionPlate(1, su.pack(s)))
    lone.run(1)
    pull_open = np.linalg.norm(lone.ext_force[0])
    assert pull_open > 0.0
    assert pull_blocked < 0.1 * pull_open


def test_gridded_field_equals_the_analytic_law(tmp_path):
    s = load_scenario(None, ["suction.plate_speed=1e-3"])
    q = su.open_flow(s)
    axial = np.linspace(0.0, 6e-3, 121)
    radial = np.linspace(0.0, 6e-3, 121)
    ua, ur = su.sink_field(s, q, axial, radial)
    path = tmp_path / "field.csv"
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["axial", "radial", "u_axial", "u_radial"])
        for i, a in enumerate(axial):
            for j, rr in enumerate(radial):
                w.writerow([a, rr, ua[i, j], ur[i, j]])
    grid = su.load_field(path)
    S_an = su.pack(s)
    S_gr = su.pack(s, grid_flow=q)
    # on grid nodes the interpolation is exact; between them bilinear interpolation of a field
    # varying on the scale a = 0.4 mm, sampled every 0.05 mm, is within 2 %
    for a, rr, tol in [(axial[30], radial[12], 1e-9), (2.013e-3, 0.737e-3, 2e-2)]:
        u1 = np.array(K.sink_velocity(S_an, 0.5 * q, a, rr))
        u2 = np.array(K.grid_velocity(S_gr, 0.5 * q, a, rr, *grid))
        assert u2 == pytest.approx(u1, rel=tol)
    # and the same seed feels the same force from either law
    forces = []
    for S, g in ((S_an, None), (S_gr, grid)):
        r = s.seed.radius
        eng = Engine(
            np.array([[0.5 * s.tray.length + 2e-3, 0.5 * s.tray.width, s.suction.clearance - r - 1e-3]]),
            np.zeros((1, 3)),
            np.array([r]),
            np.array([s.seed_mass]),
            engine_params(s),
        )
        eng.set_tray(StaticTray())
        eng.set_external(K.SuctionPlate(1, S, g))
        eng.run(1)
        forces.append(eng.ext_force[0].copy())
    assert forces[1] == pytest.approx(forces[0], rel=2e-2)


def test_field_file_errors(tmp_path):
    bad = tmp_path / "bad.csv"
    bad.write_text("axial,radial,u_axial\n0,0,1\n")
    with pytest.raises(Exception, match="columns"):
        su.load_field(bad)
    with pytest.raises(Exception, match="field_flow"):
        load_scenario(None, [f'suction.field_file="{bad}"'])


def _wilson_reference(k, n, z=1.959963984540054):
    # the interval's ends are the roots in p of (k/n - p)^2 = z^2 p (1 - p) / n
    ph = k / n
    a = 1 + z * z / n
    b = -(2 * ph + z * z / n)
    c = ph * ph
    return tuple(sorted(np.roots([a, b, c]).real))


def test_scoring_and_wilson_intervals():
    rows = (
        [{"seeds_held": 1, "scored": True}] * 96
        + [{"seeds_held": 2, "scored": True}] * 3
        + [{"seeds_held": 0, "scored": True}]
        + [{"seeds_held": 5, "scored": False}] * 7
    )
    sm = metering_summary(rows)
    assert sm["holes_scored"] == 100
    assert (sm["pass_index"], sm["multiple_index"], sm["miss_index"]) == (0.96, 0.03, 0.01)
    for name, k in (("pass_index", 96), ("multiple_index", 3), ("miss_index", 1)):
        assert sm[f"{name}_ci95"] == pytest.approx(_wilson_reference(k, 100), abs=1e-12)
    assert wilson_interval(96, 100) == pytest.approx((0.9016, 0.9843), abs=1e-4)  # textbook value
    assert wilson_interval(0, 10)[0] == 0.0


def test_metering_run_without_vacuum_picks_nothing():
    res = run_metering(load_scenario(None, SMALL + ["suction.vacuum=0"]))
    sm = res.summary
    assert sm["holes_scored"] == 8 and sm["miss_index"] == 1.0
    assert any("below its weight" in w for w in sm["warnings"])


def test_cli_meter_writes_holes_and_summary(tmp_path):
    args = ["meter", "--out", str(tmp_path), *sum((["--set", x] for x in SMALL), [])]
    res = CliRunner().invoke(app, args)
    assert res.exit_code == 0, res.output
    sm = json.loads((tmp_path / "summary.json").read_text())
    for key in (
        "pass_index",
        "multiple_index",
        "miss_index",
        "pass_index_ci95",
        "holes_scored",
        "G0",
        "H0",
        "frequency",
        "amplitude",
        "vacuum",
        "plate_speed",
    ):
        assert key in sm
    assert sm["holes_scored"] == 8 and sm["status"] == "complete"
    assert sm["pass_index"] + sm["multiple_index"] + sm["miss_index"] == pytest.approx(1.0)
    with open(tmp_path / "holes.csv") as fh:
        rows = list(csv.DictReader(fh))
    scored = [int(r["seeds_held"]) for r in rows if r["scored"] == "True"]
    assert len(scored) == 8
    # the indices are the shares of scored passes with one, several and no seeds (holes.csv),
    # and each interval is the Wilson interval of its count
    for name, counted in (("pass", lambda k: k == 1), ("multiple", lambda k: k > 1), ("miss", lambda k: k == 0)):
        k = sum(map(counted, scored))
        assert sm[f"{name}_index"] == k / 8
        assert sm[f"{name}_index_ci95"] == pytest.approx(_wilson_reference(k, 8), abs=1e-12)
    assert (tmp_path / "metering.png").is_file()
    again = CliRunner().invoke(app, args)
    assert again.exit_code == 2 and "finished run" in again.output


def test_clearance_below_the_bed_is_refused():
    with pytest.raises(Exception, match="clearance"):
        run_metering(load_scenario(None, SMALL[:-1] + ["suction.clearance=0.003"]))


def test_seeds_pressed_into_the_plate_name_its_clearance():
    """An overlap beyond run.max_overlap while seeds touch the plate blames suction.clearance, not
    the stiffness; without the plate the engine's own advice stands."""
    from vibroseed.engine import SimulationError
    from vibroseed.engine.codes import ERR_CODE, ERR_OVERLAP, ERR_PARTNER, ERR_SEED

    s = load_scenario(None, ["suction.plate_speed=1e-3"])
    r = s.seed.radius
    x, y = 0.5 * s.tray.length, 0.5 * s.tray.width
    eng = _hanging(s, extra_seeds=[(x + 4 * r, y, r)])
    for touching, needle in ((True, "suction.clearance"), (False, "increase kn")):
        if not touching:
            eng.pos[0, 2] = 3 * r  # away from the plate
        eng.err[[ERR_CODE, ERR_SEED, ERR_PARTNER]] = (ERR_OVERLAP, 0, 1)
        with pytest.raises(SimulationError, match=needle):
            eng._check()


def test_hand_over_happens_within_two_steps_of_the_angle(monkeypatch):
    # the DEM's vacuum ends at the hand-over angle: a check even a degree later finds the seed
    # already falling off the mouth (this once zeroed every count after ~17 s of a run)
    import math

    from vibroseed.metering import airflow as su_mod
    from vibroseed.metering import metering_run as M

    s = load_scenario(None, SMALL)
    th_exit = su_mod.handover_angle(s)
    seen = []
    orig = M.seeds_held

    def spy(eng, S, theta, *a):
        seen.append(theta)
        return orig(eng, S, theta, *a)

    monkeypatch.setattr(M, "seeds_held", spy)
    M.run_metering(s)
    omega = 2 * math.pi * s.suction.plate_speed / 60
    assert len(seen) >= s.suction.holes_scored
    over = np.array(seen) - th_exit
    assert np.all(over > 0) and np.all(over <= 2 * omega * s.run.timestep * (1 + 1e-9))


def test_steps_until_next_hole():
    import math

    from vibroseed.metering.metering_run import _steps_until

    now = np.array([0.1, -0.5, 2.0])
    # nearest hole below 0.3 rad is at 0.1: 0.2 rad at 1 rad/s with 1 ms steps -> 200 steps
    assert _steps_until(0.3, now, 1.0, 1e-3) == 200
    assert _steps_until(0.1, np.array([0.1]), 1.0, 1e-3) == math.ceil(2 * math.pi / 1e-3)  # just passed: a turn


def test_a_hole_the_seed_fits_through_is_refused_before_the_run(tmp_path):
    # issue 27: a 5 mm hole under 2.8 mm seeds was accepted and scored a 100 % pass index
    from typer.testing import CliRunner

    from vibroseed.cli import app
    from vibroseed.scenario import ScenarioError

    big = load_scenario(None, ["suction.hole_diameter=5e-3"])
    with pytest.raises(ScenarioError, match=r"suction.hole_diameter = 0.005 m: at most 0.8 x .* 0.00224 m"):
        su.check_plate(big)
    su.check_plate(load_scenario(None, ["suction.hole_diameter=2.2e-3"]))  # 0.79 d: still seated on the mouth
    with pytest.raises(ScenarioError, match="0.0016 m"):  # the smallest seed decides
        su.check_plate(load_scenario(None, [*_table_overrides(), "suction.hole_diameter=1.7e-3"]))
    out = tmp_path / "meter"
    res = CliRunner().invoke(app, ["meter", "--out", str(out), "--set", "suction.hole_diameter=5e-3"])
    assert res.exit_code == 2 and "suction.hole_diameter = 0.005 m" in res.output
    assert not out.exists()  # refused before the folder was claimed


def _table_overrides():
    return ["seed.size_distribution.kind='table'", "seed.size_distribution.radii=[1.4e-3, 1e-3]"]
