"""Commands of single runs: ``simulate``, ``contact``, ``impact``, ``meter``, ``animate``, ``scenario``."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated

import typer

from vibroseed.cli.app import (
    BackendOpt,
    CheckpointOpt,
    DeviceOpt,
    ForceOpt,
    MaxMemoryOpt,
    MaxStepsOpt,
    OutOpt,
    ResumeOpt,
    ScenarioArg,
    SetOpt,
    ThreadsOpt,
    TrajOpt,
    VerboseOpt,
    VtkOpt,
    _check_backend,
    _fail,
    _load,
    _print_reports,
    _run_registered,
    _start_run,
    app,
    console,
    fraction_bar,
)
from vibroseed.engine import SimulationError
from vibroseed.io.files import write_json
from vibroseed.scenario import ScenarioError, dump_scenario, load_scenario


@app.command()
def simulate(
    scenario: ScenarioArg = None,
    set_: SetOpt = None,
    out: OutOpt = Path("out/simulate"),
    force: ForceOpt = False,
    threads: ThreadsOpt = None,
    plots: Annotated[bool, typer.Option(help="write figures")] = True,
    checkpoint_every: CheckpointOpt = None,
    resume: ResumeOpt = False,
    vtk_every: VtkOpt = None,
    trajectory_every: TrajOpt = None,
    max_steps: MaxStepsOpt = None,
    max_memory: MaxMemoryOpt = None,
    verbose: VerboseOpt = False,
    engine: Annotated[
        str,
        typer.Option(
            help="builtin (vibroseed's engine) or lammps (the installed LAMMPS, through the 'export-lammps' deck)"
        ),
    ] = "builtin",
    mpi: Annotated[
        int | None, typer.Option("--mpi", help="with --engine lammps: run LAMMPS on N MPI ranks (mpirun -np N)")
    ] = None,
    backend: BackendOpt = "numba",
    device: DeviceOpt = "cpu",
) -> None:
    """The bed under vibration: G(t), H(t), their means and harmonics."""

    if backend != "numba":
        _check_backend(backend, device, engine)
    if engine != "builtin" or mpi is not None:  # the LAMMPS bridge (cli_lammps.py)
        from vibroseed.cli.lammps_commands import simulate_lammps

        return simulate_lammps(
            scenario,
            set_,
            out,
            force,
            plots,
            engine,
            mpi,
            threads=threads,
            checkpoint_every=checkpoint_every,
            resume=resume,
            vtk_every=vtk_every,
            trajectory_every=trajectory_every,
        )

    s, out_dir = _start_run(
        scenario, set_, out, force, threads, resume, "simulate", checkpoint_every, max_steps, max_memory, verbose
    )
    _run_registered(
        "simulate", s, out_dir, plots, checkpoint_every, resume, vtk_every, trajectory_every, backend, device
    )


@app.command()
def contact(
    scenario: ScenarioArg = None,
    set_: SetOpt = None,
    out: OutOpt = Path("out/contact"),
    measure: Annotated[bool, typer.Option("--measure", help="also simulate one collision per pair")] = False,
    phases: Annotated[int, typer.Option(help="contact-start offsets within a step for --measure")] = 16,
) -> None:
    """Per pair: effective restitution, contact time, steps per contact, advised step."""
    s = _load(scenario, set_)
    out_dir = Path(out)
    out_dir.mkdir(parents=True, exist_ok=True)
    _print_reports(s)
    from vibroseed.runs.collision import contact_study

    try:
        study = contact_study(s, measure, phases)
    except ScenarioError as err:  # a mesh file that cannot be read
        _fail(str(err))
    for rep in study["pairs"] if measure else []:
        m = rep["measured"]
        console.print(
            f"{rep['pair']}: measured at dt = {s.run.timestep:g} s: e = {m['restitution_mean']:.4f} "
            f"(range {m['restitution_min']:.4f} to {m['restitution_max']:.4f} over {phases} contact "
            f"starts within a step) vs theory {rep['restitution']:.4f}; tc = "
            f"{m['contact_time_mean'] * 1e6:.2f} us vs {rep['contact_time'] * 1e6:.2f} us",
            highlight=False,
        )
    for m in study.get("meshes", []):
        verdict = "ok" if m["timestep_ok"] else "too large: the run refuses it"
        if m["max_timestep"] is None:
            advice = "it is at rest: any step"
        else:
            advice = f"steps up to {m['max_timestep']:.3g} s keep a seed from passing into it"
        console.print(
            f"mesh {m['mesh']} ({m['triangles']} triangles): its surface moves at up to {m['peak_speed']:.3g} m/s; "
            f"{advice} (run.timestep = {s.run.timestep:g} s: {verdict})",
            highlight=False,
        )
    write_json(out_dir / "contact.json", study)
    print(f"wrote {out_dir / 'contact.json'}")


def _range(text: str, name: str) -> list[float]:
    """``START:STOP:STEP`` (inclusive) or a comma-separated list."""
    try:
        if ":" in text:
            a, b, c = (float(x) for x in text.split(":"))
            if c <= 0 or b < a:
                raise ValueError
            return [round(a + k * c, 12) for k in range(int(math.floor((b - a) / c + 1e-9)) + 1)]
        return [float(x) for x in text.split(",") if x.strip()]
    except ValueError:
        _fail(f"{name} {text!r}: expected START:STOP:STEP with STEP > 0 and STOP >= START, or a list a,b,c")
        raise


@app.command("impact")
def impact(
    scenario: ScenarioArg = None,
    set_: SetOpt = None,
    out: OutOpt = Path("out/impact"),
    kv: Annotated[str, typer.Option(help="Kv values: START:STOP:STEP or a,b,c")] = "1.0:4.0:0.05",
    amplitude: Annotated[float | None, typer.Option(help="fixed amplitude [m]; Kv varied by frequency")] = None,
    frequency: Annotated[float | None, typer.Option(help="fixed frequency [Hz]; Kv varied by amplitude")] = None,
    restitution: Annotated[str, typer.Option(help="one or several e")] = "0.5",
    mass_ratio: Annotated[str, typer.Option(help="one or several mu = m/M")] = "0",
    methods: Annotated[
        str, typer.Option(help="any of theory,event,dem (dem: the engine at the scenario's run.timestep; slower)")
    ] = "theory,event",
    dem_periods: Annotated[int, typer.Option(help="vibration periods per DEM run")] = 60,
    sim_thresholds: Annotated[
        bool,
        typer.Option(help="also find the thresholds by simulation with the event/dem methods (closed form always)"),
    ] = True,
    bifurcation_points: Annotated[int, typer.Option(help="Kv values in the bifurcation diagram (0: none)")] = 150,
) -> None:
    """One seed on the vibrating tray: takeoff velocity and impact phase against Kv, thresholds
    against e and mu, bifurcation diagram (closed form, exact event-driven map, DEM)."""
    from vibroseed.studies.impact_study import run_impact_study

    s = _load(scenario, set_)
    if amplitude is not None and frequency is not None:
        _fail("give --amplitude or --frequency, not both")
    if amplitude is None and frequency is None:
        amplitude = s.vibration.amplitude
    meth = [m.strip() for m in methods.split(",") if m.strip()]
    bad = [m for m in meth if m not in ("theory", "event", "dem")]
    if bad or not meth:
        _fail(f"--methods {methods!r}: allowed any of theory, event, dem")
    kvs = _range(kv, "--kv")
    if not kvs or min(kvs) <= 0:
        _fail(f"--kv {kv!r}: values must be > 0")
    es = _range(restitution, "--restitution")
    mus = _range(mass_ratio, "--mass-ratio")
    if any(not 0 <= e <= 1 for e in es) or any(m < 0 for m in mus):
        _fail("--restitution values must be in [0, 1] and --mass-ratio values >= 0")
    if "dem" in meth and any(not 0 < e < 1 for e in es):
        _fail("--restitution: the DEM needs 0 < e < 1")
    if dem_periods < 20:
        _fail(f"--dem-periods {dem_periods}: at least 20 (a transient, then the impacts analysed)")
    out_dir = Path(out)
    out_dir.mkdir(parents=True, exist_ok=True)
    if "dem" in meth:
        _print_reports(s)
    with fraction_bar() as bar:
        task = bar.add_task("impact", total=1.0)

        def progress(frac: float, msg: str) -> None:
            bar.update(task, completed=frac, description=msg)

        try:
            run_impact_study(
                out_dir,
                kvs,
                es,
                mus,
                amplitude,
                frequency,
                meth,
                scenario=s,
                dem_periods=dem_periods,
                sim_thresholds=sim_thresholds,
                bifurcation_points=bifurcation_points,
                progress=progress,
            )
        except SimulationError as err:
            _fail(str(err), 3)
    print(f"wrote {out_dir}")


@app.command()
def meter(
    scenario: ScenarioArg = None,
    set_: SetOpt = None,
    out: OutOpt = Path("out/meter"),
    force: ForceOpt = False,
    threads: ThreadsOpt = None,
    plots: Annotated[bool, typer.Option(help="write figures")] = True,
    checkpoint_every: CheckpointOpt = None,
    resume: ResumeOpt = False,
    vtk_every: VtkOpt = None,
    trajectory_every: TrajOpt = None,
    max_steps: MaxStepsOpt = None,
    max_memory: MaxMemoryOpt = None,
    verbose: VerboseOpt = False,
    backend: BackendOpt = "numba",
    device: DeviceOpt = "cpu",
) -> None:
    """Air-suction metering: the plate picks seeds from the vibrating bed; pass, multiple and
    miss index with 95 % intervals."""
    if backend != "numba":
        _check_backend(backend, device, "builtin")
        _fail(f"meter --backend {backend}: the Warp engine has no suction plate yet (issue 25); use --backend numba")
    s, out_dir = _start_run(
        scenario, set_, out, force, threads, resume, "meter", checkpoint_every, max_steps, max_memory, verbose
    )
    _run_registered("meter", s, out_dir, plots, checkpoint_every, resume, vtk_every, trajectory_every)


@app.command()
def animate(
    run: Annotated[Path, typer.Argument(help="output folder of a simulate/meter run with trajectory.h5")],
    out: Annotated[
        Path | None,
        typer.Option("--out", help="animation file: .gif (default RUN/animation.gif) or .mp4 (needs ffmpeg)"),
    ] = None,
    fps: Annotated[int, typer.Option(help="frames per second")] = 20,
) -> None:
    """Side and top view of a saved trajectory: seeds coloured by speed, tray, plate, time and phase."""
    from vibroseed.io.trajectory import TRAJECTORY_NAME, read_trajectory
    from vibroseed.io.trajectory import animate as render
    from vibroseed.metering.suction_plate import PlateDescription

    if fps < 1:
        _fail(f"--fps {fps}: must be >= 1")
    scen = run / "scenario.toml"
    s = load_scenario(scen if scen.is_file() else None)
    try:
        old = (run / TRAJECTORY_NAME).is_file() and "suction" in read_trajectory(run / TRAJECTORY_NAME)
        plate = PlateDescription.from_params(read_trajectory(run / TRAJECTORY_NAME)["suction"]) if old else None
        path = render(run, out, fps, s.vibration.frequency, s.tray.length, s.tray.width, plate)
    except (FileNotFoundError, ValueError, RuntimeError) as err:
        _fail(str(err))
    print(f"wrote {path}")


@app.command("scenario")
def show_scenario(scenario: ScenarioArg = None, set_: SetOpt = None) -> None:
    """Print the resolved scenario (every key, defaults filled in) as TOML."""
    print(dump_scenario(_load(scenario, set_)), end="")
