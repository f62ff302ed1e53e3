"""Single seed on the vibrating tray: closed forms and the exact event-driven map."""

import csv
import math
import time

import numpy as np
import pytest
from typer.testing import CliRunner

from vibroseed.cli import app
from vibroseed.physics import impact_oscillator as I

F = 10.5


def test_threshold_and_flip_closed_forms():
    assert I.threshold_kv(1.0) == pytest.approx(0.0)  # elastic seed: any Kv
    assert I.threshold_kv(0.5) == pytest.approx(math.pi / 3)
    # the flip lies above the existence threshold, and both fall as e rises (paper Fig. 5)
    es = np.linspace(0.1, 0.9, 9)
    th = [I.threshold_kv(e) for e in es]
    assert np.all(np.diff(th) < 0)
    assert all(I.flip_kv(e) > I.threshold_kv(e) for e in es)
    # linear in the mass ratio (paper Fig. 6): equal steps
    mus = np.linspace(0, 0.5, 6)
    assert np.allclose(np.diff([I.threshold_kv(0.5, mu) for mu in mus]), 2 * math.pi * 0.1 / 1.5)
    # a finite tray acts as a heavy one with e_eff: same threshold
    ee = I.effective_restitution(0.5, 0.2)
    assert I.threshold_kv(0.5, 0.2) == pytest.approx(I.threshold_kv(ee))


def test_impact_phase_limits():
    e = 0.5
    assert I.impact_phase(I.threshold_kv(e), e) == pytest.approx(0.0, abs=1e-6)  # delta = 0 at onset
    assert math.isnan(I.impact_phase(0.9 * I.threshold_kv(e), e))
    assert I.impact_phase(1e6, e) == pytest.approx(math.pi / 2, abs=1e-5)  # -> 90 deg (paper Fig. 4)
    assert I.inelastic_takeoff_phase(2.0) == pytest.approx(math.pi / 6)


@pytest.mark.parametrize("kv", [1.15, 1.3, 1.45])
def test_event_map_matches_closed_form_in_period_one_window(kv):
    label, v, ph, _ = I.event_orbit(kv, F, 0.5)
    assert label == "1"
    # exact map against the exact orbit: root finding to 1e-13 leaves errors of 1e-13 to 1e-12
    # (measured: at most 9e-13 over these three Kv); 1e-10 fails on any real discrepancy
    assert v == pytest.approx(I.takeoff_velocity(F), rel=1e-10)
    assert math.radians(ph) == pytest.approx(I.impact_phase(kv, 0.5), rel=1e-10)


def test_event_map_with_mass_ratio():
    kv, e, mu = 1.4, 0.6, 0.1
    assert I.threshold_kv(e, mu) < kv < I.flip_kv(e, mu)
    label, v, ph, _ = I.event_orbit(kv, F, e, mu)
    assert label == "1"
    assert math.radians(ph) == pytest.approx(I.impact_phase(kv, e, mu), rel=1e-10)  # measured 6e-13
    assert v == pytest.approx(I.takeoff_velocity(F), rel=1e-10)


def test_period_two_just_above_the_flip():
    kv = I.flip_kv(0.5) * 1.03
    label, *_ = I.event_orbit(kv, F, 0.5)
    assert label == "2"


def test_below_threshold_sticks_without_hanging():
    t0 = time.perf_counter()
    for kv in (0.5, 0.99, 1.02):  # no toss at all, and tossed but no periodic orbit
        label, *_ = I.event_orbit(kv, F, 0.5, transient=300)
        assert label == "sticking"
    assert time.perf_counter() - t0 < 20  # chattering is cut off, not followed forever


def test_chattering_accumulates_then_sticks():
    seed = I.BouncingSeed(amplitude=1e-3, frequency=F, restitution=0.3)  # Kv = 0.44: never tossed
    seq = seed.run(0.0, 0.05, 200)  # dropped onto a tray that cannot toss it
    assert seq.stuck[-1]
    assert np.all(np.diff(seq.t[:5]) > 0)
    # the flights between impacts shrink (by about e each in the flat-tray limit): chattering
    d = np.diff(seq.t[:6])
    assert np.all(d[1:] < d[:-1])


def test_cli_impact_writes_tables_and_figures(tmp_path):

    res = CliRunner().invoke(
        app,
        [
            "impact",
            "--out",
            str(tmp_path),
            "--kv",
            "1.2:1.6:0.2",
            "--restitution",
            "0.5,0.7",
            "--bifurcation-points",
            "4",
        ],
    )
    assert res.exit_code == 0, res.output
    rows = list(csv.DictReader(open(tmp_path / "impact.csv")))
    assert len(rows) == 3 * 2
    r = next(r for r in rows if float(r["kv"]) == 1.2 and float(r["restitution"]) == 0.5)
    assert r["period_theory"] == "1" and r["period_event"] == "1"
    assert float(r["phase_event_deg"]) == pytest.approx(float(r["phase_theory_deg"]), rel=1e-9)
    # fixed amplitude: Kv is varied by frequency
    assert float(r["amplitude"]) == 4e-3
    assert float(r["frequency"]) == pytest.approx(math.sqrt(1.2 * 9.81 / 4e-3) / (2 * math.pi))
    for name in (
        "threshold_vs_restitution.csv",
        "threshold_vs_mass_ratio.csv",
        "fig3_velocity_vs_kv.png",
        "fig4_phase_vs_kv.png",
        "fig5_6_thresholds.png",
        "bifurcation.png",
    ):
        assert (tmp_path / name).stat().st_size > 0
    bad = CliRunner().invoke(app, ["impact", "--out", str(tmp_path), "--methods", "theory,lammps"])
    assert bad.exit_code == 2 and "allowed any of theory, event, dem" in bad.output


def test_cli_impact_dem_column(tmp_path):
    res = CliRunner().invoke(
        app,
        [
            "impact",
            "--out",
            str(tmp_path),
            "--kv",
            "0.8,1.3",
            "--methods",
            "theory,dem",
            "--dem-periods",
            "25",
            "--no-sim-thresholds",
            "--bifurcation-points",
            "0",
        ],
    )
    assert res.exit_code == 0, res.output
    with open(tmp_path / "impact.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert [r["period_dem"] for r in rows][0] == "sticking"  # below the threshold 1.047
    # at the paper's 10 us the orbit is a noisy period 1: the median takeoff speed is
    # still within the spread (step noise up to 17 %) of g T / 2
    r = rows[1]
    assert float(r["v_after_dem"]) == pytest.approx(float(r["v_after_theory"]), rel=0.17)
    assert float(r["timestep_dem"]) == 1e-5
