"""``vibroseed reproduce``: every analysis of the paper with the built-in scenario, then one report.

Orchestration order (written once, here):

1. **plan**: the stages and their settings (:data:`FULL` or :data:`QUICK`) are
   written to ``OUT/reproduce.json``; a folder that holds another plan is
   refused, so two plans never mix their results;
2. **contact** (``OUT/contact/contact.json``): the contact report of every
   pair and the engine's measured collisions at the scenario's step;
3. **impact** (``OUT/impact/``, paper Figs. 3–6): one seed on the tray by
   closed form and the exact event-driven map (the full plan adds the DEM);
4. **sweeps**, each through the sweep engine (:func:`vibroseed.studies.sweep.run_sweep`,
   so each is resumable case by case and runs on dask.distributed):
   ``transient`` (Figs. 7–8: the paper scenario from rest), ``frequency``
   (G0, H0 and harmonics against the vibration frequency), ``layers`` (the
   same against the number of seeds, the paper's layer-thickness remark) and
   ``metering`` (Fig. 9: pass, multiple and miss index against frequency);
5. **findings**: each statement the paper makes, beside what this run found
   (:func:`findings`), written to ``OUT/findings.json``;
6. **report**: ``OUT/report.html``, self-contained (:mod:`vibroseed.studies.report`).

A stage whose outputs are complete is skipped when the command is run again
(the sweeps skip their finished cases), so an interrupted reproduction
resumes where it stopped; the report is rebuilt from what is on disk.
"""

from __future__ import annotations

import csv
import json
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from vibroseed.scenario import Scenario, load_scenario, n_seeds
from vibroseed.studies.findings import findings
from vibroseed.studies.reproduce_plan import QUICK, Plan

#: Throughput assumed for the time estimate, particle-steps per second per core: from
#: ``vibroseed bench`` and the paper runs on the 2-core development machine (simulate:
#: 1.2e7 for one thread on a 1000-1600 seed bed; meter: the plate's suction kernel and
#: its checks roughly halve it). Only the stated estimate uses them.
RATE_SIMULATE_PER_CORE = 1.2e7
RATE_METER_PER_CORE = 6.0e6
#: Start-up of one sweep (cluster, worker imports, kernels from numba's cache) [s].
SWEEP_OVERHEAD_S = 15.0


class ReproduceError(ValueError):
    """A bad reproduction request; the message says what to change."""


# ---------------------------------------------------------------- time estimate


def _case_seconds(s: Scenario, command: str) -> float:
    """Simulated time of one case [s]: settling plus vibration (metering: until the holes are scored)."""
    transient = 0.8 if s.run.transient == "auto" else float(s.run.transient)
    if command == "simulate":
        return s.run.settle + transient + s.run.sample
    sc = s.suction
    rev_per_s = sc.plate_speed / 60.0
    first = (sc.count_angle - sc.vacuum_start_angle) / 360.0 / rev_per_s
    return s.run.settle + transient + first + sc.holes_scored / (sc.holes * rev_per_s)


def stage_cases(plan: Plan, scenario_path: str | None = None, base: list[str] | None = None):
    """Every sweep case of the plan as (stage, resolved scenario): validates them all, so a bad
    plan or scenario fails before anything runs (the error names the stage and the case)."""
    from vibroseed.scenario import ScenarioError
    from vibroseed.studies.sweep import expand

    out = []
    for st in plan.sweeps:
        for c in expand(list(st.vary), st.seeds):
            try:
                out.append((st, load_scenario(scenario_path, [*(base or []), *st.set, *c.overrides])))
            except ScenarioError as err:
                raise ReproduceError(f"stage {st.name}, case {', '.join(c.overrides) or '(base)'}: {err}") from None
    return out


def estimate_seconds(
    plan: Plan, scenario_path: str | None = None, base: list[str] | None = None, cores: int = 2
) -> float:
    """Wall time the plan is expected to take [s]: every case's particle-steps over the assumed
    per-core throughput (:data:`RATE_SIMULATE_PER_CORE`, :data:`RATE_METER_PER_CORE`), the
    cases shared out over ``cores``, plus a start-up per sweep and about 30 s for the single-seed
    stages (several minutes with the DEM)."""
    total = 30.0 + (240.0 if "dem" in plan.impact_methods else 0.0)
    per_stage: dict[str, list[float]] = {}
    for st, s in stage_cases(plan, scenario_path, base):
        steps = n_seeds(s) * _case_seconds(s, st.command) / s.run.timestep
        rate = RATE_SIMULATE_PER_CORE if st.command == "simulate" else RATE_METER_PER_CORE
        per_stage.setdefault(st.name, []).append(steps / rate)
    for core_s in per_stage.values():
        total += SWEEP_OVERHEAD_S + sum(core_s) / max(1, min(cores, len(core_s)))
    return total


# ---------------------------------------------------------------- stages

Progress = Callable[[str, float, str], None]  # stage, fraction done, message


def _write_json(path: Path, data) -> None:
    from vibroseed.io.files import write_json

    write_json(path, data)


def stage_done(out: Path, name: str) -> bool:
    """Whether a stage's outputs are complete (a sweep: every case complete)."""
    if name == "contact":
        return (out / "contact" / "contact.json").is_file()
    if name == "impact":
        return (out / "impact" / "done.json").is_file()
    res = out / name / "results.csv"
    if not res.is_file():
        return False
    with open(res) as fh:
        rows = list(csv.DictReader(fh))
    return bool(rows) and all(r["status"] == "complete" for r in rows)


def run_contact(out: Path, s: Scenario, plan: Plan) -> None:
    from vibroseed.runs.collision import contact_study

    (out / "contact").mkdir(parents=True, exist_ok=True)
    _write_json(out / "contact" / "contact.json", contact_study(s, True, plan.contact_phases))


def run_impact(out: Path, s: Scenario, plan: Plan, progress=None) -> None:
    from vibroseed.studies.impact_study import run_impact_study

    a, b, c = plan.impact_kv
    kvs = [round(a + k * c, 12) for k in range(int(math.floor((b - a) / c + 1e-9)) + 1)]
    run_impact_study(
        out / "impact",
        kvs,
        [0.5],
        [0.0],
        amplitude=s.vibration.amplitude,
        methods=plan.impact_methods,
        scenario=s,
        dem_periods=plan.impact_dem_periods,
        progress=progress,
    )
    _write_json(
        out / "impact" / "done.json",
        {"status": "complete", "kv": list(plan.impact_kv), "methods": list(plan.impact_methods)},
    )


@dataclass
class ReproduceResult:
    out: Path
    plan: Plan
    stages_run: list[str] = field(default_factory=list)
    stages_skipped: list[str] = field(default_factory=list)
    failed: list[str] = field(default_factory=list)
    interrupted: bool = False
    report: Path | None = None
    wall_s: float = 0.0


def _check_plan(out: Path, plan: Plan, scenario_path: str | None, base: list[str]) -> None:
    spec = {
        "plan": json.loads(json.dumps(plan.as_dict())),
        "scenario": Path(scenario_path).read_text() if scenario_path else None,
        "set": list(base),
    }
    f = out / "reproduce.json"
    if f.is_file():
        old = json.loads(f.read_text())
        if {k: old.get(k) for k in spec} != spec:
            raise ReproduceError(
                f"{out} holds a reproduction with another plan or scenario ({old.get('plan', {}).get('mode')}); "
                "give another --out (finished results are never overwritten)"
            )
        return
    out.mkdir(parents=True, exist_ok=True)
    _write_json(f, {**spec, "started": time.strftime("%Y-%m-%d %H:%M:%S")})


def reproduce(
    out: str | Path,
    plan: Plan = QUICK,
    scenario_path: str | None = None,
    base_overrides: list[str] | None = None,
    workers: int | None = None,
    progress: Progress | None = None,
    sweep_progress=None,
) -> ReproduceResult:
    """Run the plan into ``out`` (the orchestration above); returns what ran and the report path.

    ``sweep_progress(stage, done, running, left, eta)`` follows the sweeps' cases."""
    from vibroseed.studies.sweep import run_sweep

    wall0 = time.perf_counter()
    out = Path(out)
    base = list(base_overrides or [])
    if scenario_path is not None and not Path(scenario_path).is_file():
        raise ReproduceError(f"scenario file {scenario_path!r} does not exist")
    s = load_scenario(scenario_path, base)
    stage_cases(plan, scenario_path, base)  # every case must be a valid scenario before anything runs
    _check_plan(out, plan, scenario_path, base)
    res = ReproduceResult(out, plan)
    timing_file = out / "timing.json"
    timing = json.loads(timing_file.read_text()) if timing_file.is_file() else {}

    def note(name: str, t0: float) -> None:
        timing[name] = timing.get(name, 0.0) + time.perf_counter() - t0
        _write_json(timing_file, timing)

    try:
        for name in ("contact", "impact"):
            if stage_done(out, name):
                res.stages_skipped.append(name)
                continue
            if progress is not None:
                progress(name, 0.0, "running")
            t0 = time.perf_counter()
            if name == "contact":
                run_contact(out, s, plan)
            else:
                run_impact(out, s, plan, (lambda fr, msg: progress("impact", fr, msg)) if progress else None)
            note(name, t0)
            res.stages_run.append(name)
        for st in plan.sweeps:
            if stage_done(out, st.name):
                res.stages_skipped.append(st.name)
                continue
            if progress is not None:
                progress(st.name, 0.0, st.title)
            t0 = time.perf_counter()
            cb = (lambda d, r, lft, eta, _n=st.name: sweep_progress(_n, d, r, lft, eta)) if sweep_progress else None
            rep = run_sweep(
                st.command,
                list(st.vary),
                out / st.name,
                scenario_path,
                [*base, *st.set],
                st.seeds,
                workers=workers,
                progress=cb,
            )
            note(st.name, t0)
            res.stages_run.append(st.name)
            res.failed += [f"{st.name}/{f}" for f in rep.failed]
            if rep.interrupted:
                res.interrupted = True
                break
            from vibroseed.studies.sweep import plot_results

            plot_results(out / st.name)
    except KeyboardInterrupt:  # the stage under way is incomplete and runs again next time
        res.interrupted = True
    from vibroseed.studies.report import write_report

    fnd = findings(out, plan)
    _write_json(out / "findings.json", [f.as_dict() for f in fnd])
    res.wall_s = time.perf_counter() - wall0
    res.report = write_report(out, plan, fnd, s, timing)
    return res
