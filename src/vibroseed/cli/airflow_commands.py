"""``vibroseed airflow``: the suction hole's air flow from OpenFOAM (the OpenFOAM bridge)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from vibroseed.cli.app import ForceOpt, ScenarioArg, SetOpt, _fail, _load, app, console
from vibroseed.io.files import OutputError, prepare_out_dir, write_json
from vibroseed.scenario import dump_scenario


def _clearances(text: str | None) -> tuple[float, ...] | None:
    if text is None:
        return None
    if text.strip().lower() == "none":
        return ()
    try:
        values = tuple(float(v) for v in text.split(",") if v.strip())
    except ValueError:
        _fail(f"--clearances {text!r}: expected rim clearances in metres, comma-separated (e.g. 2e-5,1e-4,1e-3)")
        raise
    bad = [v for v in values if not v > 0.0]
    if bad:
        _fail(f"--clearances {text!r}: every clearance must be > 0 m (a seated seed leaks through a small one)")
    return values


@app.command()
def airflow(
    scenario: ScenarioArg = None,
    set_: SetOpt = None,
    out: Annotated[Path, typer.Option("--out", help="output folder")] = Path("out/airflow"),
    force: ForceOpt = False,
    resolution: Annotated[
        str, typer.Option("--resolution", help="mesh: coarse (a check), normal or fine (cells at the mouth)")
    ] = "normal",
    clearances: Annotated[
        str | None,
        typer.Option(
            "--clearances",
            help="seed cases: rim clearances [m], comma-separated, or 'none' (default: 5 um, seated, to 1 mm, 7 cases)",
        ),
    ] = None,
    iterations: Annotated[int, typer.Option("--iterations", help="most solver iterations per case")] = 4000,
    seated_clearance: Annotated[
        float,
        typer.Option(
            "--seated-clearance",
            help="rim clearance of a seated seed [m], its out-of-roundness: the fit uses the cases from it out",
        ),
    ] = 2.0e-5,
) -> None:
    """The scenario's suction hole in OpenFOAM: the open hole's air field (OUT/field.csv, for
    suction.field_file) and flow (OUT/airflow.json, for suction.field_flow); with a seed on the
    axis at several rim clearances, the flow and the force on it beside the suction law's
    (OUT/law_vs_cfd.csv), and the law's coefficients fitted to them. Each case folder is kept."""
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

    from vibroseed.openfoam import DEFAULT_CLEARANCES, SUMMARY_NAME, OpenFoamError, find_openfoam, run_airflow

    s = _load(scenario, set_)
    if not seated_clearance > 0.0:
        _fail(f"--seated-clearance {seated_clearance}: must be > 0 m")
    if iterations < 100:
        _fail(f"--iterations {iterations}: at least 100 (the convergence test looks at the last 100)")
    chosen = _clearances(clearances)
    chosen = DEFAULT_CLEARANCES if chosen is None else chosen
    try:
        find_openfoam()
        out_dir = prepare_out_dir(out, SUMMARY_NAME, force, traces=("open", "field.csv"))
    except (OpenFoamError, OutputError) as err:
        _fail(str(err))
    (out_dir / "scenario.toml").write_text(dump_scenario(s))
    try:
        with Progress(
            TextColumn("{task.description}"), BarColumn(), TimeElapsedColumn(), console=console, transient=True
        ) as bar:
            task = bar.add_task("air flow", total=1.0)
            res = run_airflow(
                s,
                out_dir,
                resolution,
                chosen,
                iterations,
                seated_clearance=seated_clearance,
                progress=lambda frac, name: bar.update(task, completed=frac, description=f"air flow: {name}"),
            )
    except KeyboardInterrupt:
        write_json(out_dir / SUMMARY_NAME, {"status": "interrupted"})
        _fail(f"interrupted; the cases so far are in {out_dir}", 130)
    except OpenFoamError as err:
        write_json(out_dir / SUMMARY_NAME, {"status": "failed", "error": str(err)})
        _fail(str(err), 3)
    write_json(out_dir / SUMMARY_NAME, res.summary)
    console.print(
        f"open hole: Q = {res.open_flow:.4g} m^3/s, C_d = {res.discharge_coefficient:.3f}; use it with "
        f"--set suction.field_file={res.field_file} --set suction.field_flow={res.open_flow:.6g}",
        highlight=False,
    )
    if res.fit.get("best") is not None:
        for measure in ("centre", "rim"):
            f = res.fit[measure]
            fitted, defaults = f["rms_log_error_fitted"], f["rms_log_error_defaults"]
            console.print(
                f"gap from the {measure}: fitted to {res.fit['rows_fitted']} seed cases, gap_coefficient "
                f"{f['gap_coefficient']:.3f}, leak_gap {f['leak_gap']:.3g} m, gap_viscous {f['gap_viscous']:.3g}; "
                "rms of ln(law/CFD) for Q, F fitted "
                f"{fitted['flow']:.3f}, {fitted['force']:.3f} (the scenario's coefficients: {defaults['flow']:.3f}, "
                f"{defaults['force']:.3f})",
                highlight=False,
            )
        console.print(f"best: suction.gap_measure = {res.fit['best']!r}", highlight=False)
    print(f"wrote {out_dir / SUMMARY_NAME}")
