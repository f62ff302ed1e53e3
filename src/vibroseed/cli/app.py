"""The ``vibroseed`` command: thin wrappers around the Python API."""

from __future__ import annotations

import tomllib
from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console
from rich.progress import (
    BarColumn,
    Progress,
    TextColumn,
    TimeElapsedColumn,
    TimeRemainingColumn,
)
from rich.table import Table

from vibroseed.engine import SimulationError
from vibroseed.io.files import OutputError, prepare_out_dir
from vibroseed.scenario import (
    Scenario,
    ScenarioError,
    dump_scenario,
    load_scenario,
    scenario_from_dict,
)

app = typer.Typer(
    add_completion=False, no_args_is_help=True, help="Simulate and design vibrating air-suction seed-metering devices."
)
console = Console(stderr=True, soft_wrap=True)

ScenarioArg = Annotated[Path | None, typer.Argument(help="scenario TOML (default: the paper's)")]
SetOpt = Annotated[list[str] | None, typer.Option("--set", help="override section.key=value")]
OutOpt = Annotated[Path, typer.Option("--out", help="output folder")]
ForceOpt = Annotated[bool, typer.Option("--force", help="overwrite a finished run in --out")]
ThreadsOpt = Annotated[int | None, typer.Option("--threads", help="numba threads (default: all cores)")]
BackendOpt = Annotated[
    str,
    typer.Option(
        "--backend",
        help="the engine that makes the steps: numba (the CPU engine) or warp (NVIDIA Warp, "
        "pip install -e '.[gpu]'; the bed is built on the CPU engine)",
    ),
]
DeviceOpt = Annotated[str, typer.Option("--device", help="with --backend warp: cpu or cuda:N")]
CheckpointOpt = Annotated[
    float | None,
    typer.Option(
        "--checkpoint-every",
        help="save the full state to OUT/checkpoint.h5 every this many seconds of simulated "
        "time (atomic writes; the first after settling)",
    ),
]
VtkOpt = Annotated[
    int | None,
    typer.Option(
        "--vtk-every", help="write ParaView files (OUT/vtk/*.pvd) every N-th sample (simulate) or plate check (meter)"
    ),
]
TrajOpt = Annotated[
    int | None,
    typer.Option(
        "--trajectory-every",
        help="save positions and velocities to OUT/trajectory.h5 every N-th sample (simulate) "
        "or plate check (meter), for 'vibroseed animate'",
    ),
]
MaxStepsOpt = Annotated[
    int | None,
    typer.Option("--max-steps", help="refuse a run estimated above this many steps (default 1e8)"),
]
MaxMemoryOpt = Annotated[
    float | None,
    typer.Option("--max-memory", help="refuse a run estimated above this much memory [GiB] (default: what is free)"),
]
VerboseOpt = Annotated[
    bool, typer.Option("--verbose", help="print the contact table and every contact warning, even if shown before")
]
ResumeOpt = Annotated[
    bool,
    typer.Option("--resume", help="continue the run in --out from its checkpoint.h5 (with the scenario stored there)"),
]


def _fail(msg: str, code: int = 2) -> None:
    console.print(f"[bold red]error:[/] {msg}", highlight=False)
    raise typer.Exit(code)


def _check_backend(backend: str, device: str, engine: str) -> None:
    """``--backend``/``--device`` refused with a message naming what is allowed (exit 2)."""
    from vibroseed.runs.simulate import BACKENDS

    if backend not in BACKENDS:
        _fail(f"--backend {backend!r}: allowed are {', '.join(BACKENDS)}")
    if engine != "builtin":
        _fail(f"--backend {backend} runs vibroseed's engine; it cannot be combined with --engine {engine}")
    from vibroseed.gpu import WarpUnavailableError

    try:
        from vibroseed.gpu.engine import UnsupportedError, check_device

        check_device(device)
    except (WarpUnavailableError, UnsupportedError) as err:
        _fail(str(err))


def _load(scenario: Path | None, overrides: list[str] | None) -> Scenario:
    try:
        return load_scenario(scenario, overrides or [])
    except ScenarioError as err:
        _fail(str(err))
        raise  # unreachable


def _threads(n: int | None) -> None:
    if n is not None:
        import numba

        if not 1 <= n <= numba.config.NUMBA_NUM_THREADS:
            _fail(f"--threads {n}: allowed 1 to {numba.config.NUMBA_NUM_THREADS}")
        numba.set_num_threads(n)


def _print_reports(s: Scenario) -> None:
    """The contact table and every warning of the pair reports."""
    _print_table(s)
    for w in s.warnings():
        console.print(f"[yellow]warning:[/] {w}", highlight=False)


def _seen_marker(s: Scenario) -> Path:
    """A file under the user's cache (``$XDG_CACHE_HOME/vibroseed``) that marks the contact
    warnings of these contact parameters, this step and this seed as shown once."""
    import hashlib
    import json
    import os

    key = json.dumps(
        [s.contact.model_dump(), s.run.timestep, s.seed.model_dump(), s.warnings()],
        sort_keys=True,
        default=str,
    )
    cache = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "vibroseed" / "contact-warnings-shown"
    return cache / hashlib.sha256(key.encode()).hexdigest()[:20]


def _show_contact(s: Scenario, out_dir: Path, verbose: bool) -> None:
    """What the contact parameters really give: in ``OUT/contact.json`` always; on the terminal
    the table with ``verbose``, and the warnings in full the first time these parameters run on
    this machine (or with ``verbose``), else one line that counts them."""
    from vibroseed.io.files import write_json
    from vibroseed.runs.collision import contact_study

    write_json(out_dir / "contact.json", contact_study(s, False, 1))
    if verbose:
        _print_table(s)
    warnings = s.warnings()
    if not warnings:
        return
    marker = _seen_marker(s)
    if verbose or not marker.exists():
        for w in warnings:
            console.print(f"[yellow]warning:[/] {w}", highlight=False)
        try:
            marker.parent.mkdir(parents=True, exist_ok=True)
            marker.touch()
        except OSError:
            pass  # an unwritable cache: the warnings are shown every time
    else:
        console.print(
            f"[yellow]warning:[/] the contact parameters have {len(warnings)} known inconsistencies, shown in full "
            f"once (--verbose shows them again; listed in {out_dir / 'contact.json'} and summary.json)",
            highlight=False,
        )


def _print_table(s: Scenario) -> None:
    table = Table(title="contact pairs (what the parameters really give)")
    for col in ("pair", "mass used", "e", "e if M = m", "tc [us]", "steps/contact", "advised dt [us]"):
        table.add_column(col)
    for r in s.contact_reports():
        table.add_row(
            r.pair,
            r.mass_convention,
            f"{r.restitution:.3f}",
            f"{r.restitution_whole_seed_mass:.3f}",
            f"{r.contact_time * 1e6:.1f}",
            f"{r.steps_per_contact:.1f}",
            f"{r.advised_timestep * 1e6:.2f}",
        )
    console.print(table)


def _start_run(
    scenario: Path | None,
    set_: list[str] | None,
    out: Path,
    force: bool,
    threads: int | None,
    resume: bool = False,
    kind: str = "simulate",
    checkpoint_every: float | None = None,
    max_steps: int | None = None,
    max_memory: float | None = None,
    verbose: bool = False,
) -> tuple[Scenario, Path]:
    """Load the scenario (``resume``: the one in the folder's checkpoint), refuse a run it
    cannot do or that would exceed ``max_steps``/``max_memory`` [GiB], set threads, claim the
    output folder (never over a finished run), write the resolved scenario and the contact
    report (:func:`_show_contact`)."""
    from vibroseed.io.checkpoint import (
        CHECKPOINT_NAME,
        CheckpointError,
        load_checkpoint,
    )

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
        _same_run(s, out / "scenario.toml", out / CHECKPOINT_NAME)
    else:
        s = _load(scenario, set_)
    from vibroseed.runs.budget import Limits
    from vibroseed.studies.run_registry import RUNS, check_case

    if kind in RUNS:  # before the folder is claimed
        try:
            check_case(kind, s, Limits.from_options(max_steps, max_memory))
        except ScenarioError as err:
            _fail(str(err))
    if s.meshes:  # the mesh files read now: a bad one is refused before the folder is claimed
        from vibroseed.runs.mesh_setup import load_meshes

        try:
            load_meshes(s)
        except ScenarioError as err:
            _fail(str(err))
    _threads(threads)
    from vibroseed.io.trajectory import TRAJECTORY_NAME

    try:
        traces = ("scenario.toml", "contact.json", CHECKPOINT_NAME, TRAJECTORY_NAME, "vtk")
        out_dir = prepare_out_dir(out, "summary.json", force, resume, traces)
    except OutputError as err:
        _fail(str(err))
    (out_dir / "scenario.toml").write_text(dump_scenario(s))
    _show_contact(s, out_dir, verbose)
    return s, out_dir


def _same_run(s: Scenario, folder_scenario: Path, checkpoint: Path) -> None:
    """Refuse to resume ``checkpoint`` (scenario ``s``) in a folder whose ``scenario.toml`` is
    another run's, naming the keys that differ."""
    if not folder_scenario.is_file():
        return
    try:
        other = scenario_from_dict(tomllib.loads(folder_scenario.read_text()))
    except (tomllib.TOMLDecodeError, ScenarioError, OSError) as err:
        _fail(f"--resume: {folder_scenario} cannot be read ({err}); it does not show which run {checkpoint} is")
    a, b = _flat(s.model_dump()), _flat(other.model_dump())
    diff = [k for k in sorted(set(a) | set(b)) if a.get(k) != b.get(k)]
    if diff:
        shown = "; ".join(f"{k}: {a.get(k)!r} in the checkpoint, {b.get(k)!r} in the folder" for k in diff[:5])
        _fail(
            f"--resume: {checkpoint} belongs to another run than {folder_scenario} ({shown}"
            f"{'; ...' if len(diff) > 5 else ''}); resume the run the folder holds from its own checkpoint, "
            "or start again with --force"
        )


def _flat(d: dict, prefix: str = "") -> dict:
    """A nested dict as ``{"a.b": value}``."""
    out = {}
    for k, v in d.items():
        if isinstance(v, dict):
            out.update(_flat(v, f"{prefix}{k}."))
        else:
            out[f"{prefix}{k}"] = v
    return out


class _Frames:
    """Several frame writers offered the engine together."""

    def __init__(self, writers):
        self.writers = writers

    def offer(self, eng) -> None:
        for w in self.writers:
            w.offer(eng)


def _run_options(
    run,
    s: Scenario,
    out_dir: Path,
    checkpoint_every: float | None,
    resume: bool,
    vtk_every: int | None,
    trajectory_every: int | None = None,
):
    """``run`` with the checkpoint, ParaView and trajectory options of ``simulate``/``meter``."""
    import functools

    from vibroseed.io.checkpoint import CHECKPOINT_NAME
    from vibroseed.io.paraview import VtkSeries
    from vibroseed.io.trajectory import TrajectoryWriter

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
    return functools.partial(
        run,
        checkpoint=ck if checkpoint_every is not None else None,
        checkpoint_every=checkpoint_every,
        resume_from=ck if resume else None,
        frames=frames,
    )


def fraction_bar() -> Progress:
    """A progress bar of the fraction done, with the elapsed time and an ETA."""
    return Progress(
        TextColumn("{task.description}"),
        BarColumn(),
        TextColumn("{task.percentage:>5.1f}%"),
        TimeElapsedColumn(),
        TimeRemainingColumn(),
        console=console,
    )


def count_bar() -> Progress:
    """A progress bar of cases or trials done out of a total, with the elapsed time."""
    return Progress(
        TextColumn("{task.description}"),
        BarColumn(),
        TextColumn("{task.completed}/{task.total}"),
        TimeElapsedColumn(),
        console=console,
    )


def case_counter(bar: Progress, task, label: str):
    """A sweep's progress callback ``(done, running, left, eta)`` that updates ``task`` of ``bar``."""

    def progress(done: int, running: int, left: int, eta: float | None) -> None:
        eta_text = f", ETA {eta:.0f} s" if eta is not None else ""
        bar.update(
            task,
            completed=done,
            total=done + left,
            description=f"{label}{done} done, {running} running, {left - running} waiting{eta_text}",
        )

    return progress


#: What the progress line says while a run's kernels compile, the first time on this machine.
COMPILING = "compiling the kernels, once for this version (1-2 min; later runs start in seconds)"


def _with_progress(run, s: Scenario, kind: str | None = None):
    """``run(s, progress)`` under a progress bar with ETA (saying the kernels compile, the first
    time the registered run ``kind`` runs); numerical trouble and an interruption before anything was computed end
    the command with a message."""
    from vibroseed.engine import compiled_marker

    marker = compiled_marker(kind) if kind is not None else None
    with fraction_bar() as bar:
        task = bar.add_task(COMPILING if marker is not None and not marker.exists() else "starting", total=1.0)

        def progress(frac: float, msg: str) -> None:
            bar.update(task, completed=frac, description=msg)

        try:
            result = run(s, progress)
            if marker is not None:
                try:
                    marker.parent.mkdir(parents=True, exist_ok=True)
                    marker.touch()
                except OSError:
                    pass
            return result
        except SimulationError as err:
            _fail(str(err), 3)
        except ScenarioError as err:  # found only when the run reads its inputs (a mesh file)
            _fail(str(err), 2)
        except KeyboardInterrupt:
            _fail("interrupted before vibration started (while settling): nothing to write", 130)


def _run_registered(
    name: str,
    s: Scenario,
    out_dir: Path,
    plots: bool,
    checkpoint_every: float | None = None,
    resume: bool = False,
    vtk_every: int | None = None,
    trajectory_every: int | None = None,
    backend: str = "numba",
    device: str = "cpu",
) -> None:
    """Run the registered command ``name`` (:mod:`vibroseed.studies.run_registry`) under a
    progress bar, with its checkpoint and frame options if it takes them and the backend that
    makes its steps; save its files, print its line, the run's new warnings and where it wrote;
    an interrupted run exits with 130."""
    import functools

    import typer

    from vibroseed.studies.run_registry import RUNS

    cmd = RUNS[name]
    run = cmd.run
    if cmd.checkpoints:
        run = _run_options(run, s, out_dir, checkpoint_every, resume, vtk_every, trajectory_every)
    if backend != "numba":
        run = functools.partial(run, backend=backend, device=device)
    res = _with_progress(run, s, name)
    cmd.save(res, s, out_dir, plots)
    line = cmd.headline(res)
    if line is not None:
        console.print(line, highlight=False)
    _print_new_warnings(s, res.summary["warnings"])
    if res.status == "interrupted":
        console.print(f"[yellow]interrupted:[/] wrote {cmd.interrupted(res)} to {out_dir}", highlight=False)
    print(f"wrote {out_dir}")
    if res.status == "interrupted":
        raise typer.Exit(130)


def _print_new_warnings(s: Scenario, warnings: list[str]) -> None:
    """The run's warnings not already shown with the contact report."""
    printed = set(s.warnings())
    for w in warnings:
        if w not in printed:
            console.print(f"[yellow]warning:[/] {w}", highlight=False)
