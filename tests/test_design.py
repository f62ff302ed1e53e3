"""Design studies: optimize (synthetic optimum, constraints, resume), calibrate (recovery within the
stated uncertainty), the evaluator interface, input errors."""

import csv
import json
import math

import numpy as np
import pytest
from scipy import optimize as so
from typer.testing import CliRunner

from vibroseed.cli import app
from vibroseed.studies.calibrate import (
    CalibrationError,
    FitParam,
    Measurement,
    parse_fit,
    read_measurements,
    run_calibration,
)
from vibroseed.studies.evaluators import (
    EvaluationError,
    SyntheticMeter,
    poisson_pickup,
    pool,
)
from vibroseed.studies.optimize import (
    OptimizeError,
    Spec,
    parse_constraint,
    parse_param,
    run_optimize,
)

F, V = "vibration.frequency", "suction.vacuum"
SPACE = [f"{F}=8:16", f"{V}=1000:6000"]


def _true_optimum(ev, objective=0):
    best = None
    for x0 in ([10.5, 3000.0], [12.0, 2000.0], [9.0, 4500.0]):
        r = so.minimize(
            lambda x: -ev.probabilities({F: x[0], V: x[1]})[objective],
            x0,
            method="Nelder-Mead",
            options={"xatol": 1e-4, "fatol": 1e-9},
        )
        if best is None or r.fun < best.fun:
            best = r
    return best.x, -best.fun


def test_parse_param_and_constraint():
    assert parse_param(f"{F}=8:16") == parse_param(f" {F} = 8:16 ")
    p = parse_param("suction.holes=20:40:5")
    assert p.integer and p.step == 5
    assert not parse_param(f"{F}=8:16:0.5").integer
    assert parse_param("tray.sides=walls,periodic").choices == ("walls", "periodic")
    assert parse_param(f"{V}=100:10000:log").log
    for bad, msg in [
        (f"{F}", "expected"),
        ("frequency=1:2", "section.key"),
        (f"{F}=2:1", "HIGH > LOW"),
        (f"{F}=a:b", "not a number"),
        (f"{F}=1:2:5", "STEP"),
        (f"{F}=3", "two choices"),
        (f"{F}=0:2:log", "LOW > 0"),
    ]:
        with pytest.raises(OptimizeError, match=msg):
            parse_param(bad)
    c = parse_constraint("miss_index<=0.05")
    assert (c.metric, c.op, c.bound) == ("miss_index", "<=", 0.05)
    assert c.value({"miss_index": 0.03}) == pytest.approx(-0.02)
    assert parse_constraint("pass_index >= 0.9").value({"pass_index": 0.8}) == pytest.approx(0.1)
    with pytest.raises(OptimizeError, match="METRIC<=VALUE"):
        parse_constraint("miss_index<0.05")


def test_synthetic_model_and_pooling():
    # the toy's pass probability peaks where exp(-lam) = b / (1 + b) (its docstring's lam*)
    b = 0.03
    lam_star = math.log((1 + b) / b)
    grid = np.linspace(0.5, 8, 2001)
    assert grid[np.argmax([poisson_pickup(x, b)[0] for x in grid])] == pytest.approx(lam_star, abs=0.01)
    assert sum(poisson_pickup(2.0, b)) == pytest.approx(1.0)
    ev = SyntheticMeter(holes=200, seed=3)
    a, a2 = ev.evaluate([{F: 11.0}]), ev.evaluate([{F: 11.0}])
    assert a == a2  # same point, same counts
    assert ev.evaluate([{F: 11.0, "run.random_seed": 2}]) != a
    with pytest.raises(EvaluationError, match="synthetic evaluator takes only"):
        ev.check({"bed.seeds": 3})
    assert ev.evaluate([{F: -1.0}])[0]["status"] == "failed"
    pooled = pool(
        [
            {"status": "complete", "holes_scored": 100, "pass_index": 0.9, "G0": 1.0},
            {"status": "complete", "holes_scored": 300, "pass_index": 0.8, "G0": 3.0},
        ]
    )
    assert pooled["pass_index"] == pytest.approx((90 + 240) / 400) and pooled["holes_scored"] == 400
    assert pooled["G0"] == 2.0 and pooled["pass_index_ci95"][0] < pooled["pass_index"] < pooled["pass_index_ci95"][1]
    assert pool([{"status": "complete"}, {"status": "failed", "error": "x"}])["status"] == "failed"


def test_optimize_finds_the_known_optimum_of_a_noisy_objective(tmp_path):
    ev = SyntheticMeter(holes=400, seed=0)
    x_opt, p_max = _true_optimum(ev)
    spec = Spec([parse_param(v) for v in SPACE], evaluator="synthetic")
    rep = run_optimize(ev, spec, tmp_path, trials=40, batch=4)
    assert rep.n_complete == 40 and not rep.interrupted
    best = json.loads((tmp_path / "best.json").read_text())
    assert best["status"] == "complete" and best["objective"] == "pass_index"
    f, v = best["params"][F], best["params"][V]
    # the true (noise-free) pass index at the point found is close to the true maximum ...
    assert ev.probabilities({F: f, V: v})[0] > p_max - 0.02
    # ... the point is near the optimum, and the reported interval is the Wilson one of 400 holes
    assert abs(f - x_opt[0]) < 1.0 and abs(v - x_opt[1]) < 700
    lo, hi = best["ci95"]
    assert lo < best["value"] < hi and 0.04 < hi - lo < 0.08
    rows = list(csv.DictReader(open(tmp_path / "trials.csv")))
    assert len(rows) == 40 and {r["state"] for r in rows} == {"COMPLETE"}
    for name in (
        "pass_index_vs_frequency.png",
        "pass_index_vs_vacuum.png",
        "pass_index_map_frequency_vacuum.png",
        "importances.png",
        "study.db",
    ):
        assert (tmp_path / name).is_file(), name
    imp = json.loads((tmp_path / "importances.json").read_text())["importances"]
    assert set(imp) == {F, V}


def test_optimize_with_a_constraint(tmp_path):
    ev = SyntheticMeter(holes=400, seed=1)
    spec = Spec(
        [parse_param(v) for v in SPACE],
        objective="multiple_index",
        direction="minimize",
        constraints=[parse_constraint("miss_index<=0.05")],
        evaluator="synthetic",
    )
    rep = run_optimize(ev, spec, tmp_path, trials=40, batch=4)
    best = rep.best
    assert best["feasible"] and best["metrics"]["miss_index"] <= 0.05
    _, multiple, miss = ev.probabilities(best["params"])
    # the constraint is active at the optimum (fewer multiples need a weaker pick-up, more misses)
    assert 0.02 < miss < 0.09
    # the true constrained optimum: minimise multiple subject to miss <= 0.05 (noise-free)
    cons = {"type": "ineq", "fun": lambda x: 0.05 - ev.probabilities({F: x[0], V: x[1]})[2]}
    r = so.minimize(
        lambda x: ev.probabilities({F: x[0], V: x[1]})[1],
        [10.5, 4000],
        constraints=[cons],
        bounds=[(8, 16), (1000, 6000)],
        method="SLSQP",
    )
    assert multiple < r.fun + 0.03
    rows = list(csv.DictReader(open(tmp_path / "trials.csv")))
    assert "miss_index<=0.05" in rows[0] and "feasible" in rows[0]


class _Interrupting(SyntheticMeter):
    """Raises KeyboardInterrupt at its ``after``-th batch (as Ctrl-C would)."""

    def __init__(self, after, **kw):
        super().__init__(**kw)
        self.after, self.batches = after, 0

    def evaluate(self, points, progress=None):
        self.batches += 1
        if self.batches == self.after:
            raise KeyboardInterrupt
        return super().evaluate(points, progress)


def test_optimize_resumes_without_redoing_trials(tmp_path):
    spec = Spec([parse_param(v) for v in SPACE], evaluator="synthetic")
    ev = SyntheticMeter(holes=200)
    run_optimize(ev, spec, tmp_path, trials=8, batch=2)
    assert ev.calls == 8
    first = list(csv.DictReader(open(tmp_path / "trials.csv")))
    # a rerun asking for more trials runs only the missing ones, and keeps the old ones as they were
    ev2 = SyntheticMeter(holes=200)
    rep = run_optimize(ev2, spec, tmp_path, trials=12, batch=2)
    assert ev2.calls == 4 and rep.n_complete == 12
    again = list(csv.DictReader(open(tmp_path / "trials.csv")))
    assert again[:8] == first
    # the same command once more: nothing to do
    ev3 = SyntheticMeter(holes=200)
    run_optimize(ev3, spec, tmp_path, trials=12, batch=2)
    assert ev3.calls == 0
    # interrupted in its second batch: the asked trials are asked again on resume, with the same points
    ev4 = _Interrupting(after=2, holes=200)
    rep = run_optimize(ev4, spec, tmp_path, trials=18, batch=2)
    assert rep.interrupted and rep.n_complete == 14
    assert json.loads((tmp_path / "best.json").read_text())["status"] == "partial"
    rows = list(csv.DictReader(open(tmp_path / "trials.csv")))
    left = [r for r in rows if r["state"] == "RUNNING"]
    assert len(left) == 2
    ev5 = SyntheticMeter(holes=200)
    rep = run_optimize(ev5, spec, tmp_path, trials=18, batch=2)
    assert rep.requeued == 2 and rep.n_complete == 18 and ev5.calls == 4
    rows = list(csv.DictReader(open(tmp_path / "trials.csv")))
    assert sum(r["state"] == "COMPLETE" for r in rows) == 18
    redone = [r for r in rows if r["state"] == "COMPLETE" and int(r["number"]) >= 16][:2]
    assert [(r[F], r[V]) for r in redone] == [(r[F], r[V]) for r in left]
    # another specification in the same folder is refused; --force starts afresh
    other = Spec([parse_param(f"{F}=9:15"), parse_param(SPACE[1])], evaluator="synthetic")
    with pytest.raises(OptimizeError, match="another specification.*params"):
        run_optimize(SyntheticMeter(), other, tmp_path, trials=2)
    rep = run_optimize(SyntheticMeter(), other, tmp_path, trials=2, force=True)
    assert rep.n_complete == 2


def test_optimize_bad_space_fails_before_anything_runs(tmp_path):
    spec = Spec([parse_param(f"{F}=8:16"), parse_param("bed.seeds=10:20:1")], evaluator="synthetic")
    with pytest.raises(OptimizeError, match="bed.seeds.*synthetic evaluator takes only"):
        run_optimize(SyntheticMeter(), spec, tmp_path, trials=2)
    assert not (tmp_path / "study.db").exists()


def test_optimize_unknown_metric_is_named(tmp_path):
    spec = Spec([parse_param(SPACE[0])], objective="pass_rate", evaluator="synthetic")
    with pytest.raises(OptimizeError, match="pass_rate: the evaluations give no such metric; they give.*pass_index"):
        run_optimize(SyntheticMeter(), spec, tmp_path, trials=2)


def test_cli_optimize_synthetic(tmp_path):
    args = [
        "optimize",
        "--evaluator",
        "synthetic",
        "--vary",
        SPACE[0],
        "--vary",
        SPACE[1],
        "--trials",
        "12",
        "--objective",
        "multiple_index",
        "--minimize",
        "--constraint",
        "miss_index<=0.05",
        "--confirm",
        "3",
        "--out",
        str(tmp_path),
    ]
    res = CliRunner().invoke(app, args)
    assert res.exit_code == 0, res.output
    best = json.loads((tmp_path / "best.json").read_text())
    assert best["direction"] == "minimize" and len(best["confirm"]["seeds"]) == 3
    assert best["confirm"]["holes_scored"] == 750
    res = CliRunner().invoke(app, [*args[:-2], "--vary", "suction.plate_speed=10:30", "--out", str(tmp_path)])
    assert res.exit_code == 2 and "another specification" in res.output
    res = CliRunner().invoke(app, ["optimize", "--evaluator", "synthetic", "--vary", f"{F}=16:8"])
    assert res.exit_code == 2 and "HIGH > LOW" in res.output
    res = CliRunner().invoke(app, ["optimize", "--evaluator", "quantum", "--vary", SPACE[0]])
    assert res.exit_code == 2 and "allowed dem, synthetic" in res.output


# --------------------------------------------------------------------------- calibrate

TRUE = {"synthetic.strength": 3.0, "synthetic.second_pick": 0.05}
FIT = [FitParam("synthetic.strength", 1.0, 8.0), FitParam("synthetic.second_pick", 0.005, 0.2)]
POINTS = [(9, 2000), (10.5, 3000), (12, 3000), (13, 4000), (10.5, 5000), (11, 1500)]


def _measured(seed, holes=300):
    truth = SyntheticMeter(holes=None)
    rng = np.random.default_rng(seed)
    data = []
    for i, (f, v) in enumerate(POINTS):
        p = np.array(truth.probabilities({F: f, V: v, **TRUE}))
        k = rng.multinomial(holes, p / p.sum())
        data.append(
            Measurement(
                i + 2,
                {F: f, V: v},
                holes=holes,
                counts=dict(zip(("pass_index", "multiple_index", "miss_index"), map(int, k))),
            )
        )
    return data


def test_calibrate_recovers_parameters_within_their_stated_uncertainty(tmp_path):
    z, dev = [], []
    for seed in range(12):
        fit = run_calibration(SyntheticMeter(holes=None), _measured(seed), FIT, tmp_path / str(seed), scan=0)
        assert fit["optimizer"]["converged"] and not fit["warnings"], fit["warnings"]
        z.append([(fit["parameters"][k]["value"] - TRUE[k]) / fit["parameters"][k]["std_error"] for k in TRUE])
        dev.append(fit["deviance"] / fit["dof"])
    z = np.array(z)
    # every fit within 3 sigma, and about 95 % within 1.96 sigma: the stated uncertainty is honest
    assert np.all(np.abs(z) < 3.0)
    assert np.mean(np.abs(z) < 1.96) >= 0.8
    assert 0.5 < np.std(z) < 1.6
    # the deviance follows its chi-square: mean near the degrees of freedom (10)
    assert 0.6 < np.mean(dev) < 1.5
    fit = json.loads((tmp_path / "0" / "fit.json").read_text())
    assert fit["dof"] == 6 * 2 - 2 and fit["status"] == "complete"
    for name in ("predictions.csv", "evaluations.csv", "measured_vs_predicted.png"):
        assert (tmp_path / "0" / name).is_file()


def test_calibrate_flags_a_model_that_does_not_fit(tmp_path):
    # measured with a frequency optimum the fitted parameters cannot move: the fit must say so
    data = _measured(0)
    truth = SyntheticMeter(holes=None, synthetic__kv_optimum=3.0)
    rng = np.random.default_rng(1)
    for m in data:
        p = np.array(truth.probabilities({**m.point, **TRUE}))
        m.counts = dict(zip(("pass_index", "multiple_index", "miss_index"), map(int, rng.multinomial(300, p))))
    fit = run_calibration(SyntheticMeter(holes=None), data, FIT, tmp_path, scan=0)
    assert fit["p_value"] < 0.01 and any("does not describe" in w for w in fit["warnings"])


CSV = """# a comment line
vibration.frequency,suction.vacuum,holes,pass,multiple,miss,label
9,2000,{0},{1},{2},{3},
10.5,3000,{4},{5},{6},{7},illustrative
"""


def test_read_measurements_and_its_errors(tmp_path):
    f = tmp_path / "m.csv"
    f.write_text(CSV.format(100, 80, 15, 5, 200, 190, 6, 4))
    data = read_measurements(f)
    assert data[1].point == {F: 10.5, V: 3000} and data[1].counts["pass_index"] == 190
    assert data[1].label == "illustrative" and data[0].row == 3
    f.write_text("vibration.frequency,holes,pass_index\n10,250,0.96\n")
    assert read_measurements(f)[0].counts == {"pass_index": 240}
    f.write_text("vibration.frequency,G0,G0_sd\n10,0.004,0.0002\n")
    assert read_measurements(f)[0].values == {"G0": (0.004, 0.0002)}
    for text, msg in [
        (CSV.format(100, 80, 15, 6, 200, 190, 6, 4), "is not holes = 100"),
        (CSV.format(100, "x", 15, 5, 200, 190, 6, 4), "column 'pass': 'x' is not a number"),
        (CSV.format(100, 80.5, 15, 4.5, 200, 190, 6, 4), "whole number"),
        ("vibration.frequency,holez,pass\n10,3,1\n", "unknown column.*holez"),
        ("vibration.frequency,pass\n10,3\n", "need the number of holes"),
        ("vibration.frequency,G0\n10,0.004\n", "G0_sd"),
        ("vibration.frequency,holes,pass,miss\n10,3,1,1\n", "all three"),
        ("vibration.frequency\n10\n", "no measurement"),
    ]:
        f.write_text(text)
        with pytest.raises(CalibrationError, match=msg):
            read_measurements(f)
    with pytest.raises(CalibrationError, match="no such file"):
        read_measurements(tmp_path / "nope.csv")
    for bad in ("suction.vacuum", "suction.vacuum=1", "suction.vacuum=2:1", "vacuum=1:2"):
        with pytest.raises(CalibrationError):
            parse_fit(bad)


def test_cli_calibrate_synthetic(tmp_path):
    rows = ["vibration.frequency,suction.vacuum,holes,pass,multiple,miss,label"]
    for m in _measured(4):
        c = m.counts
        rows.append(f"{m.point[F]},{m.point[V]},{m.holes},{c['pass_index']},{c['multiple_index']},{c['miss_index']},")
    f = tmp_path / "measured.csv"
    f.write_text("\n".join(rows) + "\n")
    out = tmp_path / "cal"
    args = [
        "calibrate",
        "--evaluator",
        "synthetic",
        "--data",
        str(f),
        "--fit",
        "synthetic.strength=1:8",
        "--fit",
        "synthetic.second_pick=0.005:0.2",
        "--out",
        str(out),
    ]
    res = CliRunner().invoke(app, args)
    assert res.exit_code == 0, res.output
    fit = json.loads((out / "fit.json").read_text())
    for k in TRUE:
        p = fit["parameters"][k]
        assert abs(p["value"] - TRUE[k]) < 3 * p["std_error"]
    assert (out / "misfit_scan.png").is_file()
    res = CliRunner().invoke(app, args)  # a finished calibration is never overwritten
    assert res.exit_code == 2 and "--force" in res.output
    res = CliRunner().invoke(app, [*args[:-2], "--fit", "vibration.frequency=8:12", "--out", str(tmp_path / "x")])
    assert res.exit_code == 2 and "fitted (--fit), not measured" in res.output
