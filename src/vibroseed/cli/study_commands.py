"""Commands of many runs: ``sweep`` and ``bench``."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import typer

from vibroseed.cli.app import (
    BackendOpt,
    DeviceOpt,
    MaxMemoryOpt,
    MaxStepsOpt,
    OutOpt,
    ScenarioArg,
    SetOpt,
    _check_backend,
    _fail,
    app,
    case_counter,
    console,
    count_bar,
)


@app.command()
def bench(
    cases: Annotated[
        str, typer.Option(help="comma-separated: tray-1k,tray-8k,tray-32k, or any tray-N / tray-Nk")
    ] = "tray-1k,tray-8k,tray-32k",
    threads: Annotated[str, typer.Option(help="comma-separated thread counts")] = "1,2",
    steps: Annotated[int | None, typer.Option(help="timed steps per repeat (default: one vibration period)")] = None,
    repeats: Annotated[int, typer.Option(help="timed repeats per case; the median is reported")] = 3,
    as_json: Annotated[bool, typer.Option("--json", help="print one JSON object")] = False,
) -> None:
    """Engine throughput in particle-steps per second."""
    from vibroseed.studies.bench import run_bench

    try:
        recs = run_bench(
            [c.strip() for c in cases.split(",") if c.strip()],
            [int(t) for t in threads.split(",") if t.strip()],
            steps,
            log=(lambda m: console.print(m, highlight=False)),
            repeats=repeats,
        )
    except ValueError as err:
        _fail(str(err))
    if as_json:
        print(json.dumps({"cases": recs}, indent=2))
    else:
        for r in recs:
            print(
                f"{r['case']:9s} seeds {r['seeds']:6d} threads {r['threads']} "
                f"{r['particle_steps_per_second']:.3e} particle-steps/s"
            )


@app.command()
def sweep(
    scenario: ScenarioArg = None,
    set_: SetOpt = None,
    out: OutOpt = Path("out/sweep"),
    vary: Annotated[
        list[str] | None, typer.Option("--vary", help="KEY=START:STOP:STEP or KEY=a,b,c; repeat for a grid")
    ] = None,
    command: Annotated[str, typer.Option(help="what each case runs")] = "simulate",
    seeds: Annotated[int, typer.Option(help="random seeds per point (run.random_seed = 1..N)")] = 1,
    scheduler: Annotated[
        str | None, typer.Option(help="address of a running Dask scheduler (default: a local cluster)")
    ] = None,
    workers: Annotated[
        int | None, typer.Option(help="local cluster: cases run at once (default: one per core)")
    ] = None,
    threads_per_case: Annotated[int | None, typer.Option(help="numba threads per case")] = None,
    max_steps: MaxStepsOpt = None,
    max_memory: MaxMemoryOpt = None,
    backend: BackendOpt = "numba",
    device: DeviceOpt = "cpu",
) -> None:
    """Many cases of one command on a Dask cluster; resumable (finished cases are skipped).
    Exits with 1 when a case failed, 130 when interrupted."""
    if backend != "numba":
        _check_backend(backend, device, "builtin")
    from vibroseed.runs.budget import BudgetError, Limits
    from vibroseed.studies.sweep import SweepError, case_finished, plot_results, run_sweep

    if not vary:
        _fail("--vary KEY=START:STOP:STEP (or KEY=a,b,c) is required")
    try:
        limits = Limits.from_options(max_steps, max_memory)
    except BudgetError as err:
        _fail(str(err))
    with count_bar() as bar:
        task = bar.add_task("starting the cluster", total=None)
        progress = case_counter(bar, task, "cases: ")

        try:
            rep = run_sweep(
                command,
                vary,
                out,
                str(scenario) if scenario else None,
                set_ or [],
                seeds,
                scheduler,
                workers,
                threads_per_case,
                progress,
                limits,
                backend,
                device,
            )
        except SweepError as err:
            _fail(str(err))
    if rep.interrupted:
        kept = sum(1 for c in rep.cases if case_finished(out / c.name))
        _fail(
            f"interrupted: {kept} of {len(rep.cases)} cases are finished and kept in {out} (results.csv); "
            "run the same command to resume",
            130,
        )
    files = plot_results(out)
    console.print(
        f"{len(rep.cases)} cases: {rep.skipped} finished before, {rep.ran} run now, {len(rep.failed)} failed",
        highlight=False,
    )
    for f in rep.failed:
        console.print(f"[red]failed:[/] {f}", highlight=False)
    print(f"wrote {rep.results}" + (f" and {len(files)} figures" if files else ""))
    if rep.failed:
        console.print(
            f"[bold red]error:[/] {len(rep.failed)} of {len(rep.cases)} cases failed (each folder's error.txt "
            "says why); run the same command to retry them",
            highlight=False,
        )
        raise typer.Exit(1)
