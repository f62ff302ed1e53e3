"""The ``vibroseed`` command: thin wrappers around the Python API."""

from __future__ import annotations

import json
import math
import sys
import tomllib
from pathlib import Path
from typing import Annotated, Optional

import typer
from rich.console import Console
from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn
from rich.table import Table

from .engine import SimulationError
from .output import OutputError, prepare_out_dir, write_json
from .scenario import Scenario, ScenarioError, dump_scenario, load_scenario, scenario_from_dict

app = typer.Typer(add_completion=False, no_args_is_help=True,
                  help="Simulate and design vibrating air-suction seed-metering devices.")
console = Console(stderr=True, soft_wrap=True)

ScenarioArg = Annotated[Optional[Path], typer.Argument(help="scenario TOML (default: the paper's)")]
SetOpt = Annotated[Optional[list[str]], typer.Option("--set", help="override section.key=value")]
OutOpt = Annotated[Path, typer.Option("--out", help="output folder")]
ForceOpt = Annotated[bool, typer.Option("--force", help="overwrite a finished run in --out")]
ThreadsOpt = Annotated[Optional[int], typer.Option("--threads", help="numba threads (default: all cores)")]
CheckpointOpt = Annotated[Optional[float], typer.Option(
    "--checkpoint-every", help="save the full state to OUT/checkpoint.h5 every this many seconds of simulated "
    "time (atomic writes; the first after settling)")]
VtkOpt = Annotated[Optional[int], typer.Option(
    "--vtk-every", help="write ParaView files (OUT/vtk/*.pvd) every N-th sample (simulate) or plate check (meter)")]
TrajOpt = Annotated[Optional[int], typer.Option(
    "--trajectory-every", help="save positions and velocities to OUT/trajectory.h5 every N-th sample (simulate) "
    "or plate check (meter), for 'vibroseed animate'")]
ResumeOpt = Annotated[bool, typer.Option("--resume", help="continue the run in --out from its checkpoint.h5 "
                                         "(with the scenario stored there)")]


def _fail(msg: str, code: int = 2) -> None:
    console.print(f"[bold red]error:[/] {msg}", highlight=False)
    raise typer.Exit(code)


def _load(scenario: Optional[Path], overrides: Optional[list[str]]) -> Scenario:
    try:
        return load_scenario(scenario, overrides or [])
    except ScenarioError as err:
        _fail(str(err))
        raise  # unreachable


def _threads(n: Optional[int]) -> None:
    if n is not None:
        import numba

        if not 1 <= n <= numba.config.NUMBA_NUM_THREADS:
            _fail(f"--threads {n}: allowed 1 to {numba.config.NUMBA_NUM_THREADS}")
        numba.set_num_threads(n)


def _print_reports(s: Scenario) -> None:
    table = Table(title="contact pairs (what the parameters really give)")
    for col in ("pair", "mass used", "e", "e if M = m", "tc [us]", "steps/contact", "advised dt [us]"):
        table.add_column(col)
    for r in s.contact_reports():
        table.add_row(r.pair, r.mass_convention, f"{r.restitution:.3f}", f"{r.restitution_whole_seed_mass:.3f}",
                      f"{r.contact_time * 1e6:.1f}", f"{r.steps_per_contact:.1f}", f"{r.advised_timestep * 1e6:.2f}")
    console.print(table)
    for r in s.contact_reports():
        for w in r.warnings:
            console.print(f"[yellow]warning:[/] {w}", highlight=False)


def _start_run(scenario: Optional[Path], set_: Optional[list[str]], out: Path, force: bool,
               threads: Optional[int], resume: bool = False, kind: str = "simulate",
               checkpoint_every: Optional[float] = None) -> tuple[Scenario, Path]:
    """Load the scenario (``resume``: the one in the folder's checkpoint), set threads, claim
    the output folder (never over a finished run), write the resolved scenario and print the
    contact report."""
    from .checkpoint import CHECKPOINT_NAME, CheckpointError, load_checkpoint

    if checkpoint_every is not None and not checkpoint_every > 0:
        _fail(f"--checkpoint-every {checkpoint_every}: must be > 0 seconds of simulated time")
    if resume:
        if scenario is not None or set_:
            _fail("--resume continues the scenario stored in the checkpoint: drop SCENARIO and --set")
        try:
            text = load_checkpoint(out / CHECKPOINT_NAME, kind)[0]
        except CheckpointError as err:
            _fail(str(err))
        s = scenario_from_dict(tomllib.loads(text))
    else:
        s = _load(scenario, set_)
    _threads(threads)
    try:
        out_dir = prepare_out_dir(out, "summary.json", force)
    except OutputError as err:
        _fail(str(err))
    (out_dir / "scenario.toml").write_text(dump_scenario(s))
    _print_reports(s)
    return s, out_dir


class _Frames:
    """Several frame writers offered the engine together."""

    def __init__(self, writers):
        self.writers = writers

    def offer(self, eng) -> None:
        for w in self.writers:
            w.offer(eng)


def _run_options(run, s: Scenario, out_dir: Path, checkpoint_every: Optional[float], resume: bool,
                 vtk_every: Optional[int], trajectory_every: Optional[int] = None):
    """``run`` with the checkpoint, ParaView and trajectory options of ``simulate``/``meter``."""
    import functools

    from .checkpoint import CHECKPOINT_NAME
    from .trajectory import TrajectoryWriter
    from .vtk_output import VtkSeries

    writers = []
    try:
        if vtk_every is not None:
            writers.append(VtkSeries(out_dir, vtk_every, s.tray.length, s.tray.width, s.tray.sides == "walls"))
        if trajectory_every is not None:
            writers.append(TrajectoryWriter(out_dir, trajectory_every))
    except ValueError as err:  # the interval, named with its option
        _fail(str(err))
    frames = _Frames(writers) if writers else None
    ck = out_dir / CHECKPOINT_NAME
    return functools.partial(run, checkpoint=ck if checkpoint_every is not None else None,
                             checkpoint_every=checkpoint_every, resume_from=ck if resume else None,
                             frames=frames)


def _with_progress(run, s: Scenario):
    """``run(s, progress)`` under a progress bar with ETA; numerical trouble and an interruption
    before anything was computed end the command with a message."""
    with Progress(TextColumn("{task.description}"), BarColumn(), TextColumn("{task.percentage:>5.1f}%"),
                  TimeElapsedColumn(), TimeRemainingColumn(), console=console) as bar:
        task = bar.add_task("starting", total=1.0)

        def progress(frac: float, msg: str) -> None:
            bar.update(task, completed=frac, description=msg)

        try:
            return run(s, progress)
        except SimulationError as err:
            _fail(str(err), 3)
        except KeyboardInterrupt:
            _fail("interrupted before vibration started (while settling): nothing to write", 130)


def _print_new_warnings(s: Scenario, warnings: list[str]) -> None:
    """The run's warnings not already shown with the contact report."""
    printed = {w for r in s.contact_reports() for w in r.warnings}
    for w in warnings:
        if w not in printed:
            console.print(f"[yellow]warning:[/] {w}", highlight=False)


@app.command()
def simulate(scenario: ScenarioArg = None, set_: SetOpt = None, out: OutOpt = Path("out/simulate"),
             force: ForceOpt = False, threads: ThreadsOpt = None,
             plots: Annotated[bool, typer.Option(help="write figures")] = True,
             checkpoint_every: CheckpointOpt = None, resume: ResumeOpt = False,
             vtk_every: VtkOpt = None, trajectory_every: TrajOpt = None,
             engine: Annotated[str, typer.Option(help="builtin (vibroseed's engine) or lammps (the installed "
                                                      "LAMMPS, through the 'export-lammps' deck)")] = "builtin",
             mpi: Annotated[Optional[int], typer.Option("--mpi", help="with --engine lammps: run LAMMPS on N MPI "
                                                        "ranks (mpirun -np N)")] = None) -> None:
    """The bed under vibration: G(t), H(t), their means and harmonics."""
    from .simulate import run_simulation, save_simulation

    if engine != "builtin" or mpi is not None:  # the LAMMPS bridge (cli_lammps.py)
        from .cli_lammps import simulate_lammps

        return simulate_lammps(scenario, set_, out, force, plots, engine, mpi, threads=threads,
                               checkpoint_every=checkpoint_every, resume=resume, vtk_every=vtk_every,
                               trajectory_every=trajectory_every)

    s, out_dir = _start_run(scenario, set_, out, force, threads, resume, "simulate", checkpoint_every)
    res = _with_progress(_run_options(run_simulation, s, out_dir, checkpoint_every, resume, vtk_every,
                                      trajectory_every), s)
    save_simulation(res, s, out_dir, plots)
    sm = res.summary
    if res.status == "interrupted":
        console.print(f"[yellow]interrupted:[/] wrote the {len(res.t)} samples computed so far to {out_dir}")
    else:
        G0 = sm["G0"]
        console.print(
            f"Kv {sm['kv']:.3f}  h_s {sm['h_s']:.3f}  G0 {G0 * 1e3:.3f} mm  H0 {sm['H0']:.3f}  "
            f"periodic after {sm['transient_periods']} periods  "
            f"{sm['particle_steps_per_second']:.3g} particle-steps/s", highlight=False)
    _print_new_warnings(s, sm["warnings"])
    print(f"wrote {out_dir}")
    if res.status == "interrupted":
        raise typer.Exit(130)


@app.command()
def contact(scenario: ScenarioArg = None, set_: SetOpt = None, out: OutOpt = Path("out/contact"),
            measure: Annotated[bool, typer.Option("--measure", help="also simulate one collision per pair")] = False,
            phases: Annotated[int, typer.Option(help="contact-start offsets within a step for --measure")] = 16) -> None:
    """Per pair: effective restitution, contact time, steps per contact, advised step."""
    s = _load(scenario, set_)
    out_dir = Path(out)
    out_dir.mkdir(parents=True, exist_ok=True)
    _print_reports(s)
    from .collision import contact_study

    study = contact_study(s, measure, phases)
    for rep in study["pairs"] if measure else []:
        m = rep["measured"]
        console.print(
            f"{rep['pair']}: measured at dt = {s.run.timestep:g} s: e = {m['restitution_mean']:.4f} "
            f"(range {m['restitution_min']:.4f} to {m['restitution_max']:.4f} over {phases} contact "
            f"starts within a step) vs theory {rep['restitution']:.4f}; tc = "
            f"{m['contact_time_mean'] * 1e6:.2f} us vs {rep['contact_time'] * 1e6:.2f} us", highlight=False)
    write_json(out_dir / "contact.json", study)
    print(f"wrote {out_dir / 'contact.json'}")


@app.command()
def bench(cases: Annotated[str, typer.Option(help="comma-separated: tray-1k,tray-8k,tray-32k, or any tray-N / tray-Nk")] = "tray-1k,tray-8k,tray-32k",
          threads: Annotated[str, typer.Option(help="comma-separated thread counts")] = "1,2",
          steps: Annotated[Optional[int], typer.Option(help="timed steps per repeat (default: one vibration period)")] = None,
          repeats: Annotated[int, typer.Option(help="timed repeats per case; the median is reported")] = 3,
          as_json: Annotated[bool, typer.Option("--json", help="print one JSON object")] = False) -> None:
    """Engine throughput in particle-steps per second."""
    from .bench import run_bench

    try:
        recs = run_bench([c.strip() for c in cases.split(",") if c.strip()],
                         [int(t) for t in threads.split(",") if t.strip()], steps,
                         log=(lambda m: console.print(m, highlight=False)), repeats=repeats)
    except ValueError as err:
        _fail(str(err))
    if as_json:
        print(json.dumps({"cases": recs}, indent=2))
    else:
        for r in recs:
            print(f"{r['case']:9s} seeds {r['seeds']:6d} threads {r['threads']} "
                  f"{r['particle_steps_per_second']:.3e} particle-steps/s")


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
def impact(scenario: ScenarioArg = None, set_: SetOpt = None,
           out: OutOpt = Path("out/impact"),
           kv: Annotated[str, typer.Option(help="Kv values: START:STOP:STEP or a,b,c")] = "1.0:4.0:0.05",
           amplitude: Annotated[Optional[float], typer.Option(help="fixed amplitude [m]; Kv varied by frequency")] = None,
           frequency: Annotated[Optional[float], typer.Option(help="fixed frequency [Hz]; Kv varied by amplitude")] = None,
           restitution: Annotated[str, typer.Option(help="one or several e")] = "0.5",
           mass_ratio: Annotated[str, typer.Option(help="one or several mu = m/M")] = "0",
           methods: Annotated[str, typer.Option(help="any of theory,event,dem (dem: the engine at the "
                                                     "scenario's run.timestep; slower)")] = "theory,event",
           dem_periods: Annotated[int, typer.Option(help="vibration periods per DEM run")] = 60,
           sim_thresholds: Annotated[bool, typer.Option(help="also find the thresholds by simulation with the "
                                                             "event/dem methods (closed form always)")] = True,
           bifurcation_points: Annotated[int, typer.Option(help="Kv values in the bifurcation diagram (0: none)")] = 150) -> None:
    """One seed on the vibrating tray: takeoff velocity and impact phase against Kv, thresholds
    against e and mu, bifurcation diagram (closed form, exact event-driven map, DEM)."""
    from .impact_study import run_impact_study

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
    with Progress(TextColumn("{task.description}"), BarColumn(), TextColumn("{task.percentage:>5.1f}%"),
                  TimeElapsedColumn(), TimeRemainingColumn(), console=console) as bar:
        task = bar.add_task("impact", total=1.0)

        def progress(frac: float, msg: str) -> None:
            bar.update(task, completed=frac, description=msg)

        try:
            run_impact_study(out_dir, kvs, es, mus, amplitude, frequency, meth, scenario=s, dem_periods=dem_periods,
                             sim_thresholds=sim_thresholds, bifurcation_points=bifurcation_points,
                             progress=progress)
        except SimulationError as err:
            _fail(str(err), 3)
    print(f"wrote {out_dir}")


@app.command()
def meter(scenario: ScenarioArg = None, set_: SetOpt = None, out: OutOpt = Path("out/meter"),
          force: ForceOpt = False, threads: ThreadsOpt = None,
          plots: Annotated[bool, typer.Option(help="write figures")] = True,
          checkpoint_every: CheckpointOpt = None, resume: ResumeOpt = False,
          vtk_every: VtkOpt = None, trajectory_every: TrajOpt = None) -> None:
    """Air-suction metering: the plate picks seeds from the vibrating bed; pass, multiple and
    miss index with 95 % intervals."""
    from .metering import run_metering, save_metering

    s, out_dir = _start_run(scenario, set_, out, force, threads, resume, "meter", checkpoint_every)
    res = _with_progress(_run_options(run_metering, s, out_dir, checkpoint_every, resume, vtk_every,
                                      trajectory_every), s)
    save_metering(res, s, out_dir, plots)
    sm = res.summary
    if sm["holes_scored"]:
        lo, hi = sm["pass_index_ci95"]
        console.print(f"pass index {100 * sm['pass_index']:.1f} % (95 % CI {100 * lo:.1f}–{100 * hi:.1f})  "
                      f"multiple {100 * sm['multiple_index']:.1f} %  miss {100 * sm['miss_index']:.1f} %  "
                      f"over {sm['holes_scored']} holes  (G0 {sm['G0'] * 1e3:.2f} mm, H0 {sm['H0']:.3f}; "
                      f"{sm['wall_time_s']:.0f} s)", highlight=False)
    _print_new_warnings(s, sm["warnings"])
    if res.summary["status"] == "interrupted":
        console.print(f"[yellow]interrupted:[/] wrote the {sm['holes_scored']} holes scored so far to {out_dir}")
    print(f"wrote {out_dir}")
    if res.summary["status"] == "interrupted":
        raise typer.Exit(130)


@app.command()
def sweep(scenario: ScenarioArg = None, set_: SetOpt = None, out: OutOpt = Path("out/sweep"),
          vary: Annotated[Optional[list[str]], typer.Option("--vary", help="KEY=START:STOP:STEP or KEY=a,b,c; "
                                                           "repeat for a grid")] = None,
          command: Annotated[str, typer.Option(help="what each case runs")] = "simulate",
          seeds: Annotated[int, typer.Option(help="random seeds per point (run.random_seed = 1..N)")] = 1,
          scheduler: Annotated[Optional[str], typer.Option(help="address of a running Dask scheduler "
                                                                "(default: a local cluster)")] = None,
          workers: Annotated[Optional[int], typer.Option(help="local cluster: cases run at once "
                                                              "(default: one per core)")] = None,
          threads_per_case: Annotated[Optional[int], typer.Option(help="numba threads per case")] = None) -> None:
    """Many cases of one command on a Dask cluster; resumable (finished cases are skipped)."""
    from .sweep import SweepError, plot_results, run_sweep

    if not vary:
        _fail("--vary KEY=START:STOP:STEP (or KEY=a,b,c) is required")
    with Progress(TextColumn("{task.description}"), BarColumn(), TextColumn("{task.completed}/{task.total}"),
                  TimeElapsedColumn(), console=console) as bar:
        task = bar.add_task("starting the cluster", total=None)

        def progress(done: int, running: int, left: int, eta: float | None) -> None:
            eta_text = f", ETA {eta:.0f} s" if eta is not None else ""
            bar.update(task, completed=done, total=done + left,
                       description=f"cases: {done} done, {running} running, {left - running} waiting{eta_text}")

        try:
            rep = run_sweep(command, vary, out, str(scenario) if scenario else None, set_ or [], seeds, scheduler,
                            workers, threads_per_case, progress)
        except SweepError as err:
            _fail(str(err))
    files = plot_results(out)
    console.print(f"{len(rep.cases)} cases: {rep.skipped} finished before, {rep.ran} run now, "
                  f"{len(rep.failed)} failed", highlight=False)
    for f in rep.failed:
        console.print(f"[red]failed:[/] {f}", highlight=False)
    if rep.interrupted:
        console.print("[yellow]interrupted:[/] the finished cases are saved; run the same command to resume")
    print(f"wrote {rep.results}" + (f" and {len(files)} figures" if files else ""))
    if rep.interrupted:
        raise typer.Exit(130)


@app.command()
def animate(run: Annotated[Path, typer.Argument(help="output folder of a simulate/meter run with trajectory.h5")],
            out: Annotated[Optional[Path], typer.Option("--out", help="animation file: .gif (default "
                                                        "RUN/animation.gif) or .mp4 (needs ffmpeg)")] = None,
            fps: Annotated[int, typer.Option(help="frames per second")] = 20) -> None:
    """Side and top view of a saved trajectory: seeds coloured by speed, tray, plate, time and phase."""
    from .trajectory import animate as render

    if fps < 1:
        _fail(f"--fps {fps}: must be >= 1")
    scen = run / "scenario.toml"
    s = load_scenario(scen if scen.is_file() else None)
    try:
        path = render(run, out, fps, s.vibration.frequency, s.tray.length, s.tray.width)
    except (FileNotFoundError, ValueError, RuntimeError) as err:
        _fail(str(err))
    print(f"wrote {path}")


@app.command("scenario")
def show_scenario(scenario: ScenarioArg = None, set_: SetOpt = None) -> None:
    """Print the resolved scenario (every key, defaults filled in) as TOML."""
    print(dump_scenario(_load(scenario, set_)), end="")


from . import cli_reproduce  # noqa: E402,F401  (registers reproduce)


from . import cli_design  # noqa: E402,F401  (registers optimize, calibrate, repose)


from . import cli_lammps  # noqa: E402,F401  (registers export-lammps)


def main() -> None:  # pragma: no cover
    app()


if __name__ == "__main__":  # pragma: no cover
    sys.exit(app())
