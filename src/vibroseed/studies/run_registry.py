"""The commands that run one case: a registry from a command's name to its run and its save,
and the one case runner that sweeps and the design studies share.

``RUNS[name].run(scenario)`` returns the command's result (``.summary`` is its
``summary.json``); ``RUNS[name].save(result, scenario, folder, plots)`` writes its files,
figures included. :func:`run_case` runs one case of any of them in a folder, on a Dask worker
or here, and never raises: a failing case leaves ``error.txt`` and an error record.
"""

from __future__ import annotations

import traceback
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from vibroseed.scenario import Scenario, load_scenario


@dataclass(frozen=True)
class RunCommand:
    """One command that runs a single case: its name, its run and its save."""

    name: str
    run: Callable[[Scenario], Any]
    save: Callable[[Any, Scenario, Path, bool], None]


def _simulate(s: Scenario):
    from vibroseed.runs.simulate import run_simulation

    return run_simulation(s)


def _save_simulate(res, s: Scenario, out: Path, plots: bool) -> None:
    from vibroseed.runs.simulate import save_simulation

    save_simulation(res, s, out, plots=plots)


def _meter(s: Scenario):
    from vibroseed.metering.metering_run import run_metering

    return run_metering(s)


def _save_meter(res, s: Scenario, out: Path, plots: bool) -> None:
    from vibroseed.metering.metering_run import save_metering

    save_metering(res, s, out, plots=plots)


def _repose(s: Scenario):
    from vibroseed.runs.repose import run_repose

    return run_repose(s)


def _save_repose(res, s: Scenario, out: Path, plots: bool) -> None:
    from vibroseed.runs.repose import save_repose

    save_repose(res, s, out, plots=plots)


#: Every command a sweep case or a design-study trial can run (imports are lazy: a worker
#: loads only the command it runs).
RUNS: dict[str, RunCommand] = {
    "simulate": RunCommand("simulate", _simulate, _save_simulate),
    "meter": RunCommand("meter", _meter, _save_meter),
    "repose": RunCommand("repose", _repose, _save_repose),
}


def run_case(
    command: str,
    scenario_path: str | None,
    base_overrides: list[str],
    case_overrides: list[str],
    folder: str,
    threads: int,
) -> dict:
    """Run one case of ``command`` in ``folder`` with ``threads`` numba threads; returns its
    summary, or ``{"status": "failed", "error": ...}`` with the traceback in ``error.txt``.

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
        res = RUNS[command].run(s)
        RUNS[command].save(res, s, out, True)
        (out / "error.txt").unlink(missing_ok=True)
        return res.summary
    except Exception as err:
        text = f"{type(err).__name__}: {err}"
        (out / "error.txt").write_text(text + "\n\n" + traceback.format_exc())
        return {"status": "failed", "error": text}
