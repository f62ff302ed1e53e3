"""Evaluators: what a design study asks of the model, behind one interface.

An *evaluator* turns a batch of points (each a dict of scenario overrides,
``{"vibration.frequency": 11.0, "suction.vacuum": 2500.0}``) into one metrics
dict per point: ``status`` ("complete" or "failed", then ``error``), and the
metrics the model gives (``pass_index``, ``multiple_index``, ``miss_index``,
``holes_scored``, ``G0``, ``H0``, ``repose_angle_deg``, ...). ``optimize`` and
``calibrate`` talk to nothing else, so the objective is pluggable:

* :class:`DemEvaluator` (the default): every point is a case of the sweep
  machinery (``vibroseed.studies.sweep``): a folder named by a hash of the command,
  the base scenario and the point, holding the case's ``summary.json``; a
  finished folder is read back, never run again (this is what makes studies
  resumable and calibrations repeatable), the others run in parallel on a
  dask.distributed cluster (local, or the scheduler given).
* :class:`SyntheticMeter`: a cheap closed-form metering response with
  binomial noise, for tests and for trying a study's set-up in seconds. It
  is a toy with a known optimum, not physics.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from vibroseed.physics.statistics import wilson_interval
from vibroseed.scenario import GRAVITY, ScenarioError, load_scenario
from vibroseed.studies.run_registry import RUNS, run_case
from vibroseed.studies.sweep import (
    Case,
    base_fingerprint,
    case_finished,
    default_layout,
)

#: Metering indices: proportions of scored holes, pooled as counts.
INDICES = ("pass_index", "multiple_index", "miss_index")
#: Commands a DEM evaluation can run.
DEM_COMMANDS = tuple(RUNS)  # every command of the run registry: meter, simulate, repose

BatchProgress = Callable[[int, int], None]  # points done, points in the batch


class EvaluationError(ValueError):
    """A point an evaluator cannot take; the message names the key, the value and what is allowed."""


class Evaluator(Protocol):
    """Scenario overrides -> metrics, a batch at a time (evaluated in parallel where it can)."""

    name: str

    def check(self, point: dict[str, Any]) -> None:
        """Raise :class:`EvaluationError` if ``point`` is not a valid input (before anything runs)."""

    def evaluate(self, points: list[dict[str, Any]], progress: BatchProgress | None = None) -> list[dict]:
        """One metrics dict per point, in order; a failed point gives ``status = "failed"``."""

    def close(self) -> None:
        """Release workers."""


def pool(summaries: list[dict]) -> dict:
    """Pool repeated evaluations of one point (e.g. several random seeds).

    Metering indices are pooled as counts, p = sum(k_i) / sum(n_i) with
    k_i = p_i n_i, and get the Wilson interval of the pooled counts; other
    numeric metrics are averaged (``<metric>_sd`` their sample standard
    deviation when there are several). Any failed evaluation fails the pool.
    """
    bad = [s for s in summaries if s.get("status") != "complete"]
    if bad:
        return {"status": "failed", "error": bad[0].get("error", bad[0].get("status", "failed"))}
    if len(summaries) == 1:
        return dict(summaries[0])
    out: dict[str, Any] = {"status": "complete", "repeats": len(summaries)}
    n = [s.get("holes_scored") for s in summaries]
    if all(isinstance(v, (int, float)) and v for v in n):
        total = int(sum(n))
        out["holes_scored"] = total
        for name in INDICES:
            if all(s.get(name) is not None for s in summaries):
                k = int(round(sum(s[name] * s["holes_scored"] for s in summaries)))
                out[name] = k / total
                out[f"{name}_ci95"] = list(wilson_interval(k, total))
    for key in summaries[0]:
        if key in out or key.endswith("_ci95") or key in INDICES:
            continue
        vals = [s.get(key) for s in summaries]
        if all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in vals):
            out[key] = float(np.mean(vals))
            out[f"{key}_sd"] = float(np.std(vals, ddof=1))
    return out


# --------------------------------------------------------------------------- DEM


def _toml(v: Any) -> str:
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (np.floating, np.integer)):
        v = v.item()
    return repr(v)


class DemEvaluator:
    """Each point a DEM case (``command``: meter, simulate or repose) in ``cases_dir``.

    Parameters: ``scenario_path`` and ``base_overrides`` fix everything a point does
    not set; ``workers`` cases run at once on a local dask.distributed cluster with
    ``threads_per_case`` numba threads each (defaults as in ``vibroseed sweep``),
    or on the cluster at ``scheduler`` (``cases_dir`` must then be on a shared file
    system). The cluster starts at the first batch that has something to run.
    """

    def __init__(
        self,
        cases_dir: str | Path,
        command: str = "meter",
        scenario_path: str | None = None,
        base_overrides: list[str] | None = None,
        workers: int | None = None,
        threads_per_case: int | None = None,
        scheduler: str | None = None,
    ):
        if command not in DEM_COMMANDS:
            raise EvaluationError(f"--command {command!r}: allowed {', '.join(DEM_COMMANDS)}")
        if scenario_path is not None and not Path(scenario_path).is_file():
            raise EvaluationError(f"scenario file {str(scenario_path)!r} does not exist")
        self.name = f"dem-{command}"
        self.command = command
        self.scenario_path = scenario_path
        self.base = list(base_overrides or [])
        self.cases_dir = Path(cases_dir)
        self.workers, self.threads_per_case, self.scheduler = workers, threads_per_case, scheduler
        self.fingerprint = base_fingerprint(command, scenario_path, self.base)
        self._client = self._cluster = None
        self._threads = 1

    def overrides(self, point: dict[str, Any]) -> list[str]:
        return [f"{k}={_toml(v)}" for k, v in point.items()]

    def check(self, point: dict[str, Any]) -> None:
        try:
            load_scenario(self.scenario_path, [*self.base, *self.overrides(point)])
        except ScenarioError as err:
            raise EvaluationError(str(err)) from None

    def folder(self, point: dict[str, Any]) -> Path:
        """The case folder of a point (a hash of the command, base scenario and point)."""
        case = Case(
            0,
            {k: (v.item() if isinstance(v, (np.floating, np.integer)) else v) for k, v in point.items()},
            self.fingerprint,
        )
        return self.cases_dir / case.name

    def _start(self, n_todo: int) -> None:
        if self._client is not None:
            return
        from vibroseed.studies.cluster import open_cluster

        w_default, t_default = default_layout(max(n_todo, self.workers or 1))
        n_workers = self.workers or w_default
        if self.threads_per_case is not None:
            self._threads = self.threads_per_case
        elif self.scheduler is not None:
            self._threads = 1
        else:
            self._threads = t_default if self.workers is None else max(1, (os.cpu_count() or 1) // n_workers)
        self._client, self._cluster = open_cluster(self.scheduler, n_workers)

    def evaluate(self, points: list[dict[str, Any]], progress: BatchProgress | None = None) -> list[dict]:
        results: list[dict | None] = [None] * len(points)
        todo = []
        for i, p in enumerate(points):
            f = self.folder(p)
            if case_finished(f):
                results[i] = json.loads((f / "summary.json").read_text())
            else:
                todo.append(i)
        if progress is not None:
            progress(len(points) - len(todo), len(points))
        if todo:
            from distributed import as_completed

            self._start(len(todo))
            futures = {}
            for i in todo:
                f = self.folder(points[i])
                fut = self._client.submit(
                    run_case,
                    self.command,
                    self.scenario_path,
                    self.base,
                    self.overrides(points[i]),
                    str(f),
                    self._threads,
                    key=f"{f.name}-{os.getpid()}-{time.monotonic_ns()}",
                    pure=False,
                )
                futures[fut] = i
            try:
                for fut in as_completed(futures):
                    results[futures[fut]] = fut.result()
                    if progress is not None:
                        progress(sum(r is not None for r in results), len(points))
            except KeyboardInterrupt:
                self._client.cancel(list(futures))
                raise
        return [r if r is not None else {"status": "failed", "error": "not evaluated"} for r in results]

    def close(self) -> None:
        if self._client is not None:
            self._client.close()
        if self._cluster is not None:
            self._cluster.close()
        self._client = self._cluster = None


# --------------------------------------------------------------------------- synthetic


def poisson_pickup(lam: float, second: float) -> tuple[float, float, float]:
    """(pass, multiple, miss) probabilities of a toy pick-up model.

    A hole meets Poisson(lam) seeds' worth of pick-up chances; the first seed it
    catches blocks it, after which a further seed is caught with the lower rate
    ``second * lam``: miss = exp(-lam), pass = (1 - exp(-lam)) exp(-second lam),
    multiple = (1 - exp(-lam)) (1 - exp(-second lam)). The pass probability is
    largest at lam* = ln((1 + second) / second).
    """
    p_any = -math.expm1(-lam)
    p_one = math.exp(-second * lam)
    return p_any * p_one, p_any * (1.0 - p_one), math.exp(-lam)


class SyntheticMeter:
    """A cheap stand-in for the DEM metering run, with a known optimum (for tests and dry runs).

    Inputs (point keys; the others take these defaults): ``vibration.frequency``
    (10.5 Hz), ``vibration.amplitude`` (4e-3 m), ``suction.vacuum`` (3000 Pa),
    ``suction.plate_speed`` (15 r/min), ``run.random_seed`` (1), and the toy's
    own model parameters ``synthetic.strength`` (4.0), ``synthetic.second_pick``
    (0.03), ``synthetic.kv_optimum`` (1.8), ``synthetic.kv_width`` (0.8).
    With Kv = A (2 pi f)^2 / g the bed's looseness is
    L = exp(-((Kv - kv_optimum) / kv_width)^2 / 2) and the pick-up rate
    lam = strength (vacuum / 3000 Pa) sqrt(15 / plate_speed) L, the second-pick
    ratio second_pick (vacuum / 3000 Pa); probabilities from
    :func:`poisson_pickup`. With ``holes`` set, each point's counts are drawn
    from the multinomial distribution with a generator seeded by the point's
    values and ``seed`` (same point, same counts); ``holes = None`` returns the
    exact probabilities (no ``holes_scored``). Keyword arguments replace the defaults,
    ``__`` standing for the dot (``SyntheticMeter(synthetic__kv_optimum=2.5)``).
    """

    DEFAULTS = {
        "vibration.frequency": 10.5,
        "vibration.amplitude": 4e-3,
        "suction.vacuum": 3000.0,
        "suction.plate_speed": 15.0,
        "run.random_seed": 1,
        "synthetic.strength": 4.0,
        "synthetic.second_pick": 0.03,
        "synthetic.kv_optimum": 1.8,
        "synthetic.kv_width": 0.8,
    }
    POSITIVE = ("vibration.frequency", "vibration.amplitude", "suction.plate_speed", "synthetic.kv_width")
    NON_NEGATIVE = ("suction.vacuum", "synthetic.strength", "synthetic.second_pick")

    def __init__(self, holes: int | None = 250, seed: int = 0, **defaults: float):
        self.name = "synthetic"
        self.holes = holes
        self.seed = seed
        self.defaults = dict(self.DEFAULTS)
        for k, v in defaults.items():
            self.defaults[k.replace("__", ".")] = v
        self.calls = 0

    def check(self, point: dict[str, Any]) -> None:
        for k, v in point.items():
            if k not in self.DEFAULTS:
                raise EvaluationError(f"{k} = {v!r}: the synthetic evaluator takes only {', '.join(self.DEFAULTS)}")
            if not isinstance(v, (int, float)) or isinstance(v, bool):
                raise EvaluationError(f"{k} = {v!r}: must be a number")
            if k in self.POSITIVE and not v > 0:
                raise EvaluationError(f"{k} = {v!r}: must be > 0")
            if k in self.NON_NEGATIVE and not v >= 0:
                raise EvaluationError(f"{k} = {v!r}: must be >= 0")

    def probabilities(self, point: dict[str, Any]) -> tuple[float, float, float]:
        """Exact (pass, multiple, miss) probabilities at a point."""
        q = {**self.defaults, **point}
        kv = q["vibration.amplitude"] * (2 * math.pi * q["vibration.frequency"]) ** 2 / GRAVITY
        loose = math.exp(-0.5 * ((kv - q["synthetic.kv_optimum"]) / q["synthetic.kv_width"]) ** 2)
        v = q["suction.vacuum"] / 3000.0
        lam = q["synthetic.strength"] * v * math.sqrt(15.0 / q["suction.plate_speed"]) * loose
        return poisson_pickup(lam, q["synthetic.second_pick"] * v)

    def _one(self, point: dict[str, Any]) -> dict:
        self.check(point)
        self.calls += 1
        probs = self.probabilities(point)
        out: dict[str, Any] = {"status": "complete"}
        if self.holes is None:
            for name, p in zip(INDICES, probs):
                out[name] = p
            return out
        key = json.dumps({k: float(point[k]) for k in sorted(point)}) + f"|{self.seed}"
        rng = np.random.default_rng(int.from_bytes(hashlib.sha256(key.encode()).digest()[:8], "little"))
        p = np.clip(np.array(probs), 0.0, None)
        counts = rng.multinomial(self.holes, p / p.sum())
        out["holes_scored"] = self.holes
        for name, k in zip(INDICES, counts):
            out[name] = int(k) / self.holes
            out[f"{name}_ci95"] = list(wilson_interval(int(k), self.holes))
        return out

    def evaluate(self, points: list[dict[str, Any]], progress: BatchProgress | None = None) -> list[dict]:
        out = []
        for i, p in enumerate(points):
            try:
                out.append(self._one(p))
            except EvaluationError as err:
                out.append({"status": "failed", "error": str(err)})
            if progress is not None:
                progress(i + 1, len(points))
        return out

    def close(self) -> None:
        pass


def make_evaluator(
    kind: str,
    cases_dir: str | Path,
    command: str = "meter",
    scenario_path: str | None = None,
    base_overrides: list[str] | None = None,
    workers: int | None = None,
    threads_per_case: int | None = None,
    scheduler: str | None = None,
    holes: int | None = 250,
    seed: int = 0,
):
    """``"dem"`` (a :class:`DemEvaluator`) or ``"synthetic"`` (a :class:`SyntheticMeter`)."""
    if kind == "dem":
        return DemEvaluator(cases_dir, command, scenario_path, base_overrides, workers, threads_per_case, scheduler)
    if kind == "synthetic":
        if scenario_path is not None or base_overrides:
            raise EvaluationError(
                "--evaluator synthetic takes no SCENARIO and no --set (its inputs are "
                f"{', '.join(SyntheticMeter.DEFAULTS)})"
            )
        return SyntheticMeter(holes=holes, seed=seed)
    raise EvaluationError(f"--evaluator {kind!r}: allowed dem, synthetic")
