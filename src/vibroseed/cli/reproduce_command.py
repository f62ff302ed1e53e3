"""``vibroseed reproduce``: registered on the main command (see :mod:`vibroseed.studies.reproduce`)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from vibroseed.cli.app import OutOpt, ScenarioArg, SetOpt, _fail, app, case_counter, console, count_bar
from vibroseed.scenario import ScenarioError


@app.command()
def reproduce(
    scenario: ScenarioArg = None,
    set_: SetOpt = None,
    out: OutOpt = Path("out/reproduce"),
    quick: Annotated[
        bool,
        typer.Option(
            "--quick", help="the quick plan: fewer seeds, fewer holes, coarser sweeps (under 15 min on 2 cores)"
        ),
    ] = False,
    workers: Annotated[int | None, typer.Option(help="cases run at once (default: one per core)")] = None,
) -> None:
    """Every analysis of the paper (Figs. 3-9) through the sweep engine, then OUT/report.html;
    resumable: run it again to continue."""
    import os

    from vibroseed.studies.reproduce import ReproduceError, estimate_seconds
    from vibroseed.studies.reproduce import reproduce as run
    from vibroseed.studies.reproduce_plan import FULL, QUICK

    plan = QUICK if quick else FULL
    base = list(set_ or [])
    path = str(scenario) if scenario else None
    try:
        eta = estimate_seconds(plan, path, base, os.cpu_count() or 1)
    except ScenarioError as err:
        _fail(str(err))
    console.print(
        f"{plan.mode} reproduction into {out}: expected about {eta / 60:.0f} min on "
        f"{os.cpu_count()} cores (finished stages and cases are skipped)",
        highlight=False,
    )
    for n in plan.notes:
        console.print(f"  - {n}", highlight=False)
    with count_bar() as bar:
        task = bar.add_task("starting", total=None)

        def progress(stage: str, frac: float, msg: str) -> None:
            bar.update(task, description=f"{stage}: {msg}")

        def sweep_progress(stage: str, done: int, running: int, left: int, eta: float | None) -> None:
            case_counter(bar, task, f"{stage}: ")(done, running, left, eta)

        try:
            res = run(out, plan, path, base, workers, progress, sweep_progress)
        except (ReproduceError, ScenarioError) as err:
            _fail(str(err))
    if res.stages_skipped:
        console.print(f"finished before: {', '.join(res.stages_skipped)}", highlight=False)
    for f in res.failed:
        console.print(f"[red]failed:[/] {f}", highlight=False)
    import json

    for f in json.loads((Path(out) / "findings.json").read_text()):
        console.print(f"  {f['verdict']:>8}  {f['topic']}", highlight=False)
    if res.interrupted:
        console.print("[yellow]interrupted:[/] finished cases are saved; run the same command to resume")
        print(f"wrote {res.report} (partial)")
        raise typer.Exit(130)
    print(f"wrote {res.report} ({res.wall_s / 60:.1f} min)")
