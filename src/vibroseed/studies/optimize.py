"""Optimisation: the operating point that maximises (or minimises) a metering metric.

Orchestration order (written once, here):

1. parse the search space (``--vary KEY=LOW:HIGH``, ``LOW:HIGH:STEP``,
   ``a,b,c``), the objective and the constraints (``miss_index<=0.05``), and
   check a corner of the space with the evaluator before anything runs;
2. open (or create) the optuna study in ``OUT/study.db`` (SQLite). A stored
   study must have the same specification (``study.json``) or the command
   refuses; trials left running by an interruption are marked failed and
   their points queued again, so nothing is lost and a DEM case that had
   finished is read back from its folder, not run again;
3. ask the sampler (TPE, seeded; constant liar, so a batch of asked trials
   spreads out) for ``batch`` trials at a time, evaluate them together
   (in parallel on the Dask cluster for the DEM evaluator), each with
   ``repeats`` random seeds pooled as counts, and tell the study the metric
   (failed evaluations are told as failed trials, with their error);
4. after every batch rewrite ``trials.csv``; at the end write ``best.json``
   (the best feasible trial with the Wilson interval of its pooled counts),
   the response figures and the parameter importances (PED-ANOVA, optuna).

Each evaluation is noisy: the best of many noisy trials over-states its own
metric (the winner's curse). ``confirm`` re-evaluates the best point with
fresh random seeds and reports that estimate beside it.
"""

from __future__ import annotations

import json
import math
import re
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from vibroseed.io.files import write_json, write_rows
from vibroseed.physics.statistics import wilson_interval
from vibroseed.studies.evaluators import INDICES, EvaluationError, pool


class OptimizeError(ValueError):
    """A bad study specification; the message names the option, the value and what is allowed."""


STUDY_DB = "study.db"
STUDY_NAME = "vibroseed"
#: Seeds of the ``confirm`` re-evaluation start here (far from the trials' seeds).
CONFIRM_SEED0 = 1001


@dataclass(frozen=True)
class Param:
    """One searched scenario key: a float range (optionally stepped), an integer range, or choices."""

    key: str
    low: float | None = None
    high: float | None = None
    step: float | None = None
    integer: bool = False
    log: bool = False
    choices: tuple | None = None

    @property
    def numeric(self) -> bool:
        return self.choices is None or all(
            isinstance(c, (int, float)) and not isinstance(c, bool) for c in self.choices
        )

    def suggest(self, trial) -> Any:
        if self.choices is not None:
            return trial.suggest_categorical(self.key, list(self.choices))
        if self.integer:
            return trial.suggest_int(self.key, int(self.low), int(self.high), step=int(self.step or 1))
        return trial.suggest_float(self.key, self.low, self.high, step=self.step, log=self.log)

    def corners(self) -> list[Any]:
        if self.choices is not None:
            return list(self.choices)
        lo, hi = (int(self.low), int(self.high)) if self.integer else (self.low, self.high)
        return [lo, hi]


def _number(text: str, what: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise OptimizeError(f"{what}: {text!r} is not a number") from None


def parse_param(text: str) -> Param:
    """``KEY=LOW:HIGH`` (floats), ``KEY=LOW:HIGH:STEP`` (stepped; integers when all three are
    written as integers), ``KEY=LOW:HIGH:log`` (log-uniform) or ``KEY=a,b,c`` (choices)."""
    from vibroseed.scenario import parse_override

    if "=" not in text:
        raise OptimizeError(f"--vary {text!r}: expected KEY=LOW:HIGH, KEY=LOW:HIGH:STEP or KEY=a,b,c")
    key, raw = (x.strip() for x in text.split("=", 1))
    if len(key.split(".")) < 2 or not all(key.split(".")):
        raise OptimizeError(f"--vary {text!r}: key {key!r} must be section.key (e.g. vibration.frequency)")
    if ":" in raw:
        parts = [p.strip() for p in raw.split(":")]
        if len(parts) not in (2, 3):
            raise OptimizeError(f"--vary {text!r}: expected LOW:HIGH or LOW:HIGH:STEP")
        lo, hi = (_number(p, f"--vary {text!r}") for p in parts[:2])
        if not hi > lo:
            raise OptimizeError(f"--vary {text!r}: need HIGH > LOW (got {lo:g} and {hi:g})")
        if len(parts) == 3 and parts[2] == "log":
            if not lo > 0:
                raise OptimizeError(f"--vary {text!r}: a log range needs LOW > 0")
            return Param(key, lo, hi, log=True)
        step = _number(parts[2], f"--vary {text!r}") if len(parts) == 3 else None
        if step is not None and not 0 < step <= hi - lo:
            raise OptimizeError(f"--vary {text!r}: need 0 < STEP <= HIGH - LOW")
        integer = step is not None and all(re.fullmatch(r"[+-]?\d+", p) for p in parts)
        return Param(key, lo, hi, step, integer)
    choices = tuple(parse_override(f"{key}={c.strip()}")[1] for c in raw.split(",") if c.strip())
    if len(choices) < 2:
        raise OptimizeError(f"--vary {text!r}: give a range LOW:HIGH or at least two choices a,b")
    return Param(key, choices=choices)


@dataclass(frozen=True)
class Constraint:
    """``metric <= bound`` or ``metric >= bound``; optuna's form c <= 0 means feasible."""

    metric: str
    op: str
    bound: float

    def value(self, metrics: dict) -> float:
        """c = metric - bound for ``<=``, bound - metric for ``>=`` (feasible when c <= 0)."""
        m = metrics.get(self.metric)
        if m is None:
            return math.inf
        return float(m) - self.bound if self.op == "<=" else self.bound - float(m)

    def __str__(self) -> str:
        return f"{self.metric}{self.op}{self.bound:g}"


def parse_constraint(text: str) -> Constraint:
    """``METRIC<=VALUE`` or ``METRIC>=VALUE`` (e.g. ``miss_index<=0.05``)."""
    m = re.fullmatch(r"\s*([A-Za-z_][A-Za-z0-9_]*)\s*(<=|>=)\s*(\S+)\s*", text)
    if not m:
        raise OptimizeError(f"--constraint {text!r}: expected METRIC<=VALUE or METRIC>=VALUE (e.g. miss_index<=0.05)")
    return Constraint(m.group(1), m.group(2), _number(m.group(3), f"--constraint {text!r}"))


@dataclass
class Spec:
    """Everything that defines a study (stored as study.json; a resumed study must match)."""

    params: list[Param]
    objective: str = "pass_index"
    direction: str = "maximize"
    constraints: list[Constraint] = field(default_factory=list)
    repeats: int = 1
    seed: int = 0
    evaluator: str = "dem"
    extra: dict = field(default_factory=dict)  # command, scenario, --set: what the evaluator fixes

    def to_json(self) -> dict:
        return {
            "params": [{k: v for k, v in p.__dict__.items() if v not in (None, False)} for p in self.params],
            "objective": self.objective,
            "direction": self.direction,
            "constraints": [str(c) for c in self.constraints],
            "repeats": self.repeats,
            "seed": self.seed,
            "evaluator": self.evaluator,
            **self.extra,
        }


@dataclass
class OptimizeReport:
    out: Path
    n_complete: int = 0
    n_failed: int = 0
    ran: int = 0
    requeued: int = 0
    interrupted: bool = False
    best: dict | None = None
    files: list[Path] = field(default_factory=list)


Progress = Callable[[int, int, str], None]  # trials done, trials wanted, message


def _quiet_optuna():
    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    warnings.filterwarnings("ignore", category=optuna.exceptions.ExperimentalWarning)
    return optuna


def open_study(out: Path, spec: Spec, force: bool = False):
    """The study in ``out/study.db``: created, or loaded when its study.json matches ``spec``."""
    optuna = _quiet_optuna()
    db = out / STUDY_DB
    meta = out / "study.json"
    if force:
        for name in (STUDY_DB, "study.json", "trials.csv", "best.json"):
            (out / name).unlink(missing_ok=True)
    if db.is_file():
        stored = json.loads(meta.read_text()) if meta.is_file() else None
        if stored != spec.to_json():
            diff = sorted(
                k for k in set(stored or {}) | set(spec.to_json()) if (stored or {}).get(k) != spec.to_json().get(k)
            )
            raise OptimizeError(
                f"{out} holds a study with another specification (differs in: {', '.join(diff)}); "
                "choose another --out, or pass --force to start a new study there"
            )
    out.mkdir(parents=True, exist_ok=True)
    write_json(meta, spec.to_json())
    storage = f"sqlite:///{db.resolve()}"
    return optuna.create_study(storage=storage, study_name=STUDY_NAME, direction=spec.direction, load_if_exists=True)


def _counted(study) -> tuple[int, int]:
    """(complete trials, trials failed by their evaluation); interrupted trials are not counted."""
    from optuna.trial import TrialState

    trials = study.get_trials(deepcopy=False)
    done = sum(t.state == TrialState.COMPLETE for t in trials)
    failed = sum(t.state == TrialState.FAIL and "error" in t.user_attrs for t in trials)
    return done, failed


def _sampler(spec: Spec, n_existing: int, startup: int):
    """TPE, seeded. A resumed study draws fresh random numbers (seed + trials so far), so its
    start-up points do not repeat the ones already tried. Constraints reach it through each
    trial's ``set_constraint`` values (c <= 0 feasible)."""
    optuna = _quiet_optuna()
    return optuna.samplers.TPESampler(
        seed=spec.seed + n_existing, n_startup_trials=startup, multivariate=True, constant_liar=True
    )


def trial_points(spec: Spec, params: dict) -> list[dict]:
    """The evaluator points of one trial: its parameters, with ``repeats`` random seeds."""
    if spec.repeats == 1:
        return [dict(params)]
    return [{**params, "run.random_seed": r} for r in range(1, spec.repeats + 1)]


def run_optimize(
    evaluator,
    spec: Spec,
    out: str | Path,
    trials: int,
    batch: int = 1,
    startup: int | None = None,
    confirm: int = 0,
    force: bool = False,
    progress: Progress | None = None,
) -> OptimizeReport:
    """Run (or continue) the study until it holds ``trials`` counted trials; see the module docstring."""
    from optuna.trial import TrialState

    if trials < 1:
        raise OptimizeError(f"--trials {trials}: must be >= 1")
    if batch < 1:
        raise OptimizeError(f"--batch {batch}: must be >= 1")
    if spec.repeats < 1:
        raise OptimizeError(f"--repeats {spec.repeats}: must be >= 1")
    if spec.repeats > 1 and any(p.key == "run.random_seed" for p in spec.params):
        raise OptimizeError("--repeats and --vary run.random_seed=...: give one of them")
    if len({p.key for p in spec.params}) != len(spec.params):
        raise OptimizeError(f"--vary: a key is given twice ({[p.key for p in spec.params]})")
    if not spec.params:
        raise OptimizeError("--vary KEY=LOW:HIGH is required (at least one)")
    if spec.direction not in ("maximize", "minimize"):
        raise OptimizeError(f"direction {spec.direction!r}: allowed maximize, minimize")
    # every corner of the space must be a valid input (a typo fails now, not after an hour)
    for p in spec.params:
        for v in p.corners():
            point = {q.key: q.corners()[0] for q in spec.params}
            point[p.key] = v
            try:
                evaluator.check(point)
            except EvaluationError as err:
                raise OptimizeError(f"--vary {p.key}: {err}") from None
    out = Path(out)
    study = open_study(out, spec, force)
    rep = OptimizeReport(out)
    # trials an interruption left running: failed, and their points asked again
    for t in study.get_trials(deepcopy=False, states=(TrialState.RUNNING, TrialState.WAITING)):
        if t.state == TrialState.RUNNING:
            study.tell(t.number, state=TrialState.FAIL)
        if t.params:
            study.enqueue_trial(t.params, user_attrs={"requeued_from": t.number})
            rep.requeued += 1
    done, failed = _counted(study)
    startup = startup if startup is not None else max(2 * len(spec.params), min(10, trials // 3))
    study.sampler = _sampler(spec, len(study.trials), startup)
    try:
        while done + failed < trials:
            if progress is not None:
                progress(done + failed, trials, f"trials: {done} complete, {failed} failed")
            n = min(batch, trials - done - failed)
            asked = [study.ask() for _ in range(n)]
            params = [{p.key: p.suggest(t) for p in spec.params} for t in asked]
            points = [pt for ps in params for pt in trial_points(spec, ps)]
            for t in asked:
                t.set_user_attr("repeats", spec.repeats)

            def batch_progress(k: int, total: int, done: int = done, failed: int = failed) -> None:
                if progress is not None:
                    progress(
                        done + failed,
                        trials,
                        f"trials: {done} complete, {failed} failed; batch: {k}/{total} evaluations",
                    )

            results = evaluator.evaluate(points, batch_progress)
            for j, t in enumerate(asked):
                m = pool(results[j * spec.repeats : (j + 1) * spec.repeats])
                rep.ran += 1
                value = m.get(spec.objective)
                missing = [name for name in (spec.objective, *(c.metric for c in spec.constraints)) if name not in m]
                if m.get("status") == "complete" and missing:
                    numeric = sorted(k for k, v in m.items() if isinstance(v, (int, float)) and not isinstance(v, bool))
                    raise OptimizeError(
                        f"--objective/--constraint {', '.join(missing)}: the evaluations give "
                        f"no such metric; they give {', '.join(numeric)}"
                    )
                if m.get("status") == "complete" and value is None:
                    m = {
                        "status": "failed",
                        "error": f"the evaluation gave no value of {spec.objective} (e.g. no hole scored)",
                    }
                _store_metrics(t, m)
                if m.get("status") != "complete":
                    t.set_user_attr("error", str(m.get("error", m.get("status")))[:500])
                    study.tell(t, state=TrialState.FAIL)
                    failed += 1
                    continue
                cons = [c.value(m) for c in spec.constraints]
                t.set_user_attr("constraints", cons)
                for c, v in zip(spec.constraints, cons):
                    t.set_constraint(str(c), v)
                study.tell(t, float(value))
                done += 1
            write_trials_csv(study, spec, out / "trials.csv")
    except KeyboardInterrupt:
        rep.interrupted = True
    rep.n_complete, rep.n_failed = done, failed
    write_trials_csv(study, spec, out / "trials.csv")
    rep.best = best_trial_summary(study, spec)
    if rep.best is not None and confirm > 0 and not rep.interrupted:
        try:
            rep.best["confirm"] = confirm_best(evaluator, spec, rep.best["params"], confirm, out)
        except KeyboardInterrupt:
            rep.interrupted = True
    if rep.best is not None:
        rep.best["status"] = "complete" if done + failed >= trials and not rep.interrupted else "partial"
        rep.best["n_trials_complete"], rep.best["n_trials_failed"] = done, failed
        write_json(out / "best.json", rep.best)
    rep.files = plot_study(study, spec, out) + write_importances(study, spec, out)
    return rep


def _store_metrics(trial, m: dict) -> None:
    keep = {k: v for k, v in m.items() if isinstance(v, (int, float, str, list)) and not isinstance(v, bool)}
    trial.set_user_attr("metrics", {k: v for k, v in keep.items() if k != "warnings"})


def confirm_best(evaluator, spec: Spec, params: dict, n: int, out: Path) -> dict:
    """Re-evaluate the best point with ``n`` fresh random seeds (``CONFIRM_SEED0`` on): an
    estimate free of the selection bias of picking the best of many noisy trials."""
    points = [{**params, "run.random_seed": CONFIRM_SEED0 + r} for r in range(n)]
    m = pool(evaluator.evaluate(points))
    res = {
        "seeds": [p["run.random_seed"] for p in points],
        "status": m.get("status"),
        spec.objective: m.get(spec.objective),
    }
    if f"{spec.objective}_ci95" in m:
        res["ci95"] = m[f"{spec.objective}_ci95"]
    for name in INDICES:
        if name in m:
            res[name] = m[name]
    if "holes_scored" in m:
        res["holes_scored"] = m["holes_scored"]
    if m.get("status") != "complete":
        res["error"] = m.get("error")
    return res


def _feasible(t) -> bool:
    return all(c <= 0 for c in t.user_attrs.get("constraints", []))


def best_trial_summary(study, spec: Spec) -> dict | None:
    """The best complete trial that meets every constraint (or, if none does, the one that
    violates them least, flagged ``feasible: false``), with the Wilson interval of its metric."""
    from optuna.trial import TrialState

    trials = [t for t in study.get_trials(deepcopy=False, states=(TrialState.COMPLETE,))]
    if not trials:
        return None
    sign = 1.0 if spec.direction == "maximize" else -1.0
    feasible = [t for t in trials if _feasible(t)]
    if feasible:
        best = max(feasible, key=lambda t: (sign * t.value, -t.number))
    else:
        best = min(trials, key=lambda t: (sum(max(0.0, c) for c in t.user_attrs.get("constraints", [])), t.number))
    m = best.user_attrs.get("metrics", {})
    out = {
        "trial": best.number,
        "params": best.params,
        "objective": spec.objective,
        "direction": spec.direction,
        "value": best.value,
        "feasible": bool(feasible),
        "constraints": {str(c): v for c, v in zip(spec.constraints, best.user_attrs.get("constraints", []))},
        "metrics": {
            k: v
            for k, v in m.items()
            if k in (*INDICES, "holes_scored", "G0", "H0", "kv", "repose_angle_deg", "repeats")
        },
    }
    ci = m.get(f"{spec.objective}_ci95")
    if ci is None and spec.objective in INDICES and m.get("holes_scored"):
        n = int(m["holes_scored"])
        ci = list(wilson_interval(int(round(best.value * n)), n))
    if ci is not None:
        out["ci95"] = ci
        out["ci95_method"] = "Wilson score interval of the trial's pooled hole counts"
    out["note"] = (
        "the best of many noisy trials over-states its own metric (selection bias); "
        "see 'confirm' (fresh random seeds) where present"
    )
    return out


def trial_rows(study, spec: Spec) -> list[dict]:
    rows = []
    for t in study.get_trials(deepcopy=False):
        m = t.user_attrs.get("metrics", {})
        row: dict[str, Any] = {"number": t.number, "state": t.state.name}
        for p in spec.params:
            row[p.key] = t.params.get(p.key)
        row["value"] = t.value
        for name in (*INDICES, "holes_scored", "G0", "H0", "kv", "repose_angle_deg"):
            if name in m:
                row[name] = m[name]
        for name in INDICES:
            ci = m.get(f"{name}_ci95")
            if ci:
                row[f"{name}_lo"], row[f"{name}_hi"] = ci
        if spec.objective not in row and spec.objective in m:
            row[spec.objective] = m[spec.objective]
        for c, v in zip(spec.constraints, t.user_attrs.get("constraints", [])):
            row[str(c)] = v
        if spec.constraints and t.state.name == "COMPLETE":
            row["feasible"] = _feasible(t)
        row["error"] = t.user_attrs.get("error", "")
        rows.append(row)
    return rows


def write_trials_csv(study, spec: Spec, path: Path) -> Path:
    """``trials.csv`` (atomically): one row per trial, its parameters, state, value, metrics."""
    return write_rows(path, trial_rows(study, spec), empty_fields=("number",))


def write_importances(study, spec: Spec, out: Path) -> list[Path]:
    """Parameter importances (PED-ANOVA, optuna.importance; needs two parameters and enough
    complete trials) to ``importances.json`` and ``importances.png``."""
    from optuna.trial import TrialState

    complete = study.get_trials(deepcopy=False, states=(TrialState.COMPLETE,))
    if len(spec.params) < 2 or len(complete) < 4:
        return []
    from optuna.importance import PedAnovaImportanceEvaluator, get_param_importances

    try:
        imp = get_param_importances(study, evaluator=PedAnovaImportanceEvaluator())
    except (ValueError, RuntimeError, ZeroDivisionError) as err:
        write_json(out / "importances.json", {"error": str(err)})
        return [out / "importances.json"]
    write_json(
        out / "importances.json",
        {
            "method": "PED-ANOVA (optuna.importance.PedAnovaImportanceEvaluator)",
            "objective": spec.objective,
            "importances": imp,
        },
    )
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 0.5 + 0.45 * len(imp)))
    keys = list(imp)[::-1]
    ax.barh(keys, [imp[k] for k in keys], color="C0")
    ax.set_xlabel(f"importance for {spec.objective} (PED-ANOVA, normalised)")
    ax.grid(alpha=0.3, axis="x")
    fig.tight_layout()
    path = out / "importances.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return [out / "importances.json", path]


def plot_study(study, spec: Spec, out: Path) -> list[Path]:
    """The response: the metric of every complete trial against each numeric parameter
    (Wilson intervals; constraint violators hollow; the best a star), and for each pair of
    numeric parameters a 2-D map (trials coloured by the metric over a triangulated contour)."""
    from optuna.trial import TrialState

    trials = study.get_trials(deepcopy=False, states=(TrialState.COMPLETE,))
    if not trials:
        return []
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    best = best_trial_summary(study, spec)
    y = np.array([t.value for t in trials])
    feas = np.array([_feasible(t) for t in trials])
    lo = np.array([t.user_attrs.get("metrics", {}).get(f"{spec.objective}_ci95", [v, v])[0] for t, v in zip(trials, y)])
    hi = np.array([t.user_attrs.get("metrics", {}).get(f"{spec.objective}_ci95", [v, v])[1] for t, v in zip(trials, y)])
    num = [p for p in spec.params if p.numeric]
    files = []
    for p in num:
        x = np.array([float(t.params[p.key]) for t in trials])
        fig, ax = plt.subplots(figsize=(6.5, 4.2))
        ax.errorbar(
            x,
            y,
            yerr=np.vstack([np.maximum(0, y - lo), np.maximum(0, hi - y)]),
            fmt="none",
            ecolor="0.7",
            lw=0.8,
            capsize=2,
        )
        ax.scatter(
            x[feas],
            y[feas],
            c=[t.number for t, f in zip(trials, feas) if f],
            cmap="viridis",
            s=22,
            label="trial (colour: order)",
            zorder=3,
        )
        if (~feas).any():
            ax.scatter(
                x[~feas],
                y[~feas],
                facecolors="none",
                edgecolors="C3",
                s=22,
                label="violates " + ", ".join(map(str, spec.constraints)),
                zorder=3,
            )
        if best is not None:
            ax.plot(
                float(best["params"][p.key]),
                best["value"],
                "*",
                color="C1",
                ms=14,
                mec="k",
                label=f"best (trial {best['trial']})",
                zorder=4,
            )
        ax.set_xlabel(p.key)
        ax.set_ylabel(spec.objective)
        ax.set_title(f"{spec.objective} of each trial against {p.key} (95 % Wilson intervals)", fontsize=9)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
        fig.tight_layout()
        path = out / f"{spec.objective}_vs_{p.key.split('.')[-1]}.png"
        fig.savefig(path, dpi=110)
        plt.close(fig)
        files.append(path)
    for i, a in enumerate(num):
        for b in num[i + 1 :]:
            xa = np.array([float(t.params[a.key]) for t in trials])
            xb = np.array([float(t.params[b.key]) for t in trials])
            fig, ax = plt.subplots(figsize=(6.2, 5))
            if len(trials) >= 6 and np.ptp(xa) > 0 and np.ptp(xb) > 0:
                try:
                    import matplotlib.tri as mtri

                    tri = mtri.Triangulation((xa - xa.min()) / np.ptp(xa), (xb - xb.min()) / np.ptp(xb))
                    tri = mtri.Triangulation(xa, xb, tri.triangles)
                    cs = ax.tricontourf(tri, y, levels=12, cmap="viridis", alpha=0.6)
                    fig.colorbar(cs, ax=ax, label=f"{spec.objective} (interpolated between trials)")
                except (ValueError, RuntimeError):
                    pass
            sc = ax.scatter(xa, xb, c=y, cmap="viridis", edgecolors=np.where(feas, "k", "C3"), s=30, zorder=3)
            if len(trials) < 6:
                fig.colorbar(sc, ax=ax, label=spec.objective)
            if best is not None:
                ax.plot(
                    float(best["params"][a.key]),
                    float(best["params"][b.key]),
                    "*",
                    color="C1",
                    ms=16,
                    mec="k",
                    zorder=4,
                )
            ax.set_xlabel(a.key)
            ax.set_ylabel(b.key)
            ax.set_title(f"{spec.objective}: trials (dots; red edge: violates a constraint), best (star)", fontsize=8)
            fig.tight_layout()
            path = out / f"{spec.objective}_map_{a.key.split('.')[-1]}_{b.key.split('.')[-1]}.png"
            fig.savefig(path, dpi=110)
            plt.close(fig)
            files.append(path)
    return files
