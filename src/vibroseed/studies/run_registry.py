"""The commands that run one case: a registry from a command's name to its run, its save and
its summary line, and the one case runner that sweeps and the design studies share.

``RUNS[name].run(scenario, progress=None, **options)`` returns the command's result (a
:class:`vibroseed.runs.driver.RunResult`: ``.summary`` is its ``summary.json``; the options of
runs with ``checkpoints`` are those of :func:`vibroseed.runs.driver.drive`);
``RUNS[name].save(result, scenario, folder, plots)`` writes its files, figures included;
``check_case(name, scenario, limits)`` refuses a case before anything is allocated (the
command's own ``check`` and its cost, :mod:`vibroseed.runs.budget`);
``RUNS[name].headline(result)`` is the line the command prints (None: nothing to print) and
``RUNS[name].interrupted(result)`` what an interrupted run wrote. The CLI's ``simulate``,
``meter`` and ``repose`` go through it, and so does :func:`run_case`, which runs one case of any
of them in a folder, on a Dask worker or here, and never raises: a failing case leaves
``error.txt`` and an error record.
"""

from __future__ import annotations

import traceback
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from vibroseed.runs.budget import Budget, Limits, check_budget
from vibroseed.scenario import Scenario, ScenarioError, load_scenario


@dataclass(frozen=True)
class RunCommand:
    """One command that runs a single case: its name, run, save and printed lines; ``checkpoints``:
    whether it takes the checkpoint, resume and frame-writer options."""

    name: str
    run: Callable[..., Any]
    save: Callable[[Any, Scenario, Path, bool], None]
    headline: Callable[[Any], str | None]
    interrupted: Callable[[Any], str]
    checkpoints: bool = False
    check: Callable[[Scenario], None] | None = None  # refuses a scenario the run cannot do (ScenarioError)
    budget: Callable[[Scenario], Budget] | None = None  # its estimated steps and memory (runs.budget)
    backends: tuple[str, ...] = ("numba",)  # the engines that can make its steps (runs.simulate.BACKENDS)


def _simulate(s: Scenario, progress=None, **options):
    from vibroseed.runs.simulate import run_simulation

    return run_simulation(s, progress, **options)


def _save_simulate(res, s: Scenario, out: Path, plots: bool) -> None:
    from vibroseed.runs.simulate import save_simulation

    save_simulation(res, s, out, plots=plots)


def _simulate_line(res) -> str | None:
    sm = res.summary
    if res.status == "interrupted":
        return None
    n = sm["transient_periods"]
    periodic = f"periodic after {n} periods" if n is not None else "no periodic state detected"
    return (
        f"Kv {sm['kv']:.3f}  h_s {sm['h_s']:.3f}  G0 {sm['G0'] * 1e3:.3f} mm  H0 {sm['H0']:.3f}  "
        f"{periodic}  {sm['particle_steps_per_second']:.3g} particle-steps/s"
    )


def _check_meter(s: Scenario) -> None:
    from vibroseed.metering.airflow import check_plate

    check_plate(s)


def _simulate_budget(s: Scenario) -> Budget:
    from vibroseed.runs.budget import simulate_budget

    return simulate_budget(s)


def _meter_budget(s: Scenario) -> Budget:
    from vibroseed.metering.metering_run import meter_budget

    return meter_budget(s)


def _repose_budget(s: Scenario) -> Budget:
    from vibroseed.runs.budget import repose_budget

    return repose_budget(s)


def _drop_budget(s: Scenario) -> Budget:
    from vibroseed.runs.budget import drop_budget

    return drop_budget(s)


def _slide_budget(s: Scenario) -> Budget:
    from vibroseed.runs.budget import slide_budget

    return slide_budget(s)


def _meter(s: Scenario, progress=None, **options):
    from vibroseed.metering.metering_run import run_metering

    return run_metering(s, progress, **options)


def _save_meter(res, s: Scenario, out: Path, plots: bool) -> None:
    from vibroseed.metering.metering_run import save_metering

    save_metering(res, s, out, plots=plots)


def _meter_line(res) -> str | None:
    sm = res.summary
    if not sm["holes_scored"]:
        return None
    lo, hi = sm["pass_index_ci95"]
    return (
        f"pass index {100 * sm['pass_index']:.1f} % (95 % CI {100 * lo:.1f}–{100 * hi:.1f})  "
        f"multiple {100 * sm['multiple_index']:.1f} %  miss {100 * sm['miss_index']:.1f} %  "
        f"over {sm['holes_scored']} holes  (G0 {sm['G0'] * 1e3:.2f} mm, H0 {sm['H0']:.3f}; "
        f"{sm['wall_time_s']:.0f} s)"
    )


def _repose(s: Scenario, progress=None, **options):
    from vibroseed.runs.repose import run_repose

    return run_repose(s, progress)


def _save_repose(res, s: Scenario, out: Path, plots: bool) -> None:
    from vibroseed.runs.repose import save_repose

    save_repose(res, s, out, plots=plots)


def _repose_line(res) -> str | None:
    sm = res.summary
    if res.status == "interrupted":
        return None
    return (
        f"angle of repose {sm['repose_angle_deg']:.1f}° ± {sm['repose_angle_se_deg']:.1f}° "
        f"(heap of {sm['n_seeds']} seeds, height {1e3 * sm['heap_height']:.1f} mm, "
        f"{sm['wall_time_s']:.0f} s)"
    )


def _drop(s: Scenario, progress=None, **options):
    from vibroseed.runs.bench_tests import run_drop

    return run_drop(s, progress)


def _slide(s: Scenario, progress=None, **options):
    from vibroseed.runs.bench_tests import run_slide

    return run_slide(s, progress)


def _save_drop(res, s: Scenario, out: Path, plots: bool) -> None:
    from vibroseed.runs.bench_tests import save_bench

    save_bench(res, s, out, plots, column="gap")


def _save_slide(res, s: Scenario, out: Path, plots: bool) -> None:
    from vibroseed.runs.bench_tests import save_bench

    save_bench(res, s, out, plots, column="downhill_speed")


def _drop_line(res) -> str | None:
    sm = res.summary
    if sm["drop_restitution"] is None:
        return None
    return (
        f"restitution {sm['drop_restitution']:.4f} from the rebound ({1e3 * sm['rebound_height']:.2f} mm of "
        f"{1e3 * sm['drop_height']:.0f} mm onto {sm['plate_material']}; the contact's own "
        f"{sm['contact_restitution']:.4f}), contact {1e6 * sm['contact_time']:.1f} us at {sm['impact_speed']:.3g} m/s"
    )


def _slide_line(res) -> str | None:
    sm = res.summary
    if sm["slide_angle_deg"] is None:
        return None
    return (
        f"slides at {sm['slide_angle_deg']:.2f} deg on {sm['plate_material']} (atan of the friction "
        f"{sm['friction']:.3g}: {sm['friction_angle_deg']:.2f} deg; tilted at {sm['tilt_rate_deg_per_s']:g} deg/s)"
    )


#: Every command a sweep case or a design-study trial can run (imports are lazy: a worker
#: loads only the command it runs).
RUNS: dict[str, RunCommand] = {
    "simulate": RunCommand(
        "simulate",
        _simulate,
        _save_simulate,
        _simulate_line,
        lambda res: f"the {len(res.t)} samples computed so far",
        checkpoints=True,
        budget=_simulate_budget,
        backends=("numba", "warp"),
    ),
    "meter": RunCommand(
        "meter",
        _meter,
        _save_meter,
        _meter_line,
        lambda res: f"the {res.summary['holes_scored']} holes scored so far",
        checkpoints=True,
        check=_check_meter,
        budget=_meter_budget,
    ),
    "repose": RunCommand(
        "repose",
        _repose,
        _save_repose,
        _repose_line,
        lambda res: f"the seeds as they were during {res.summary['stage_reached']}",
        budget=_repose_budget,
    ),
    "drop": RunCommand(
        "drop", _drop, _save_drop, _drop_line, lambda res: "the seed's track so far", budget=_drop_budget
    ),
    "slide": RunCommand(
        "slide", _slide, _save_slide, _slide_line, lambda res: "the seed's track so far", budget=_slide_budget
    ),
}


def check_case(command: str, s: Scenario, limits: Limits | None = None) -> None:
    """Refuse a case the run cannot do (its command's ``check``) or that would exceed ``limits``
    (:mod:`vibroseed.runs.budget`): a :class:`~vibroseed.scenario.ScenarioError` naming the key,
    raised before anything is allocated."""
    from vibroseed.engine import SimulationError
    from vibroseed.runs.bed_setup import check_timestep

    cmd = RUNS[command]
    try:
        check_timestep(s)  # the step and the static overlap, which every run's bed needs
    except SimulationError as err:
        raise ScenarioError(str(err)) from None
    if cmd.check is not None:
        cmd.check(s)
    if cmd.budget is not None:
        check_budget(cmd.budget(s), limits)


def check_backend(command: str, backend: str) -> None:
    """A ``ValueError`` unless ``command`` can make its steps on ``backend``; the message names the
    command's backends."""
    allowed = RUNS[command].backends if command in RUNS else ("numba",)
    if backend not in allowed:
        raise ValueError(f"--backend {backend!r} with {command}: allowed are {', '.join(allowed)}")


def run_case(
    command: str,
    scenario_path: str | None,
    base_overrides: list[str],
    case_overrides: list[str],
    folder: str,
    threads: int,
    limits: Limits | None = None,
    backend: str = "numba",
    device: str = "cpu",
) -> dict:
    """Run one case of ``command`` in ``folder`` with ``threads`` numba threads (its steps made by
    ``backend`` on ``device``, :func:`check_backend`); returns its summary, or
    ``{"status": "failed", "error": ...}`` with the traceback in ``error.txt``.

    Never raises: a failing case is recorded and the others go on.
    """
    out = Path(folder)
    out.mkdir(parents=True, exist_ok=True)
    try:
        import numba

        if command not in RUNS:
            raise ValueError(f"command {command!r}: allowed {', '.join(RUNS)}")
        numba.set_num_threads(max(1, min(threads, numba.config.NUMBA_NUM_THREADS)))
        s = load_scenario(scenario_path, [*base_overrides, *case_overrides])
        check_case(command, s, limits)
        check_backend(command, backend)
        res = RUNS[command].run(s) if backend == "numba" else RUNS[command].run(s, backend=backend, device=device)
        RUNS[command].save(res, s, out, True)
        (out / "error.txt").unlink(missing_ok=True)
        return res.summary
    except Exception as err:
        text = f"{type(err).__name__}: {err}"
        (out / "error.txt").write_text(text + "\n\n" + traceback.format_exc())
        return {"status": "failed", "error": text}
