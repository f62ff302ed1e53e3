"""One driver for every run on the engine: prepare, frames, conclude (MDAnalysis's ``AnalysisBase``).

A run (``simulate``, ``meter``, ``repose``) is a :class:`Run`: it *prepares* an engine (builds
and settles a bed, installs the tray and any provider), advances it *frame* by frame (a sample,
a check, a stage), each frame recording what the run measures, and *concludes* with its
result, a :class:`RunResult`. :func:`drive` does the rest once for all of them:

* resume: an engine and the run's record from a checkpoint of the same kind, instead of
  preparing;
* after every frame, in this order: the frame writers (``frames.offer(eng)``: ParaView
  series, trajectories), the progress callback (``progress(fraction, message)``, when the run
  reports progress), and a checkpoint when its trigger (:mod:`vibroseed.io.triggers`, every
  ``checkpoint_every`` seconds of simulated time) is due;
* Ctrl-C during the frames ends the run at once with what it has recorded, its status
  ``"interrupted"`` (during :meth:`Run.prepare` nothing is recorded yet: the interrupt goes up
  to the caller);
* the wall time, summed over the resumed parts.

Checkpoints are written atomically and hold the engine's full state plus the run's record
(:meth:`Run.record`), so a resumed run gives the same bits as one never interrupted.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path
from typing import ClassVar

from vibroseed.io.triggers import periodic_or_never
from vibroseed.scenario import Scenario

Progress = Callable[[float, str], None]


class RunResult:
    """What every run returns (the base of its result dataclass): ``summary``, its
    ``summary.json`` (``status`` ``"complete"`` or ``"interrupted"``, the run's measures,
    ``warnings``, wall time), beside the run's own series."""

    summary: dict

    @property
    def status(self) -> str:
        return self.summary.get("status", "unknown")


class Run:
    """One experiment on the engine, driven by :func:`drive`; subclasses implement the steps.

    ``kind`` names the run's checkpoints ("" for a run that writes none).
    """

    kind: ClassVar[str] = ""

    def __init__(self, s: Scenario):
        self.s = s

    def prepare(self, progress: Progress | None):
        """A fresh engine, ready for the first frame."""
        raise NotImplementedError

    def restore(self, eng, record: dict) -> None:
        """Continue from a checkpoint: the engine as saved and the run's :meth:`record`."""
        raise NotImplementedError(f"{type(self).__name__} writes no checkpoints")

    def done(self) -> bool:
        """Whether the run has made all its frames."""
        raise NotImplementedError

    def frame(self, eng) -> float:
        """Advance the engine by one frame and record it; returns the frame's simulated time [s]."""
        raise NotImplementedError

    def progress(self) -> tuple[float, str] | None:
        """``(fraction done, message)`` after this frame, or None for no new progress."""
        return None

    def record(self) -> dict:
        """What the run has recorded so far, for a checkpoint (arrays, numbers, lists, strings)."""
        raise NotImplementedError(f"{type(self).__name__} writes no checkpoints")

    def conclude(self, eng, status: str, wall: float) -> RunResult:
        """The result after the last frame (or the interruption), ``wall`` [s] the run's wall time."""
        raise NotImplementedError


def drive(
    run: Run,
    progress: Progress | None = None,
    checkpoint: str | Path | None = None,
    checkpoint_every: float | None = None,
    resume_from: str | Path | None = None,
    frames=None,
) -> RunResult:
    """Run ``run`` as the module docstring says. ``checkpoint``/``checkpoint_every``: file and
    interval [s of simulated time] of checkpoints; ``resume_from``: a checkpoint of the same
    run to continue; ``frames``: offered the engine after every frame."""
    from vibroseed.engine import Engine
    from vibroseed.io.checkpoint import load_checkpoint, save_checkpoint
    from vibroseed.scenario import dump_scenario

    wall0 = time.perf_counter()
    wall_before = 0.0
    if resume_from is None:
        eng = run.prepare(progress)
    else:
        _, state, record = load_checkpoint(resume_from, run.kind)
        eng = Engine.from_state(state)
        wall_before = float(record.pop("wall_s"))
        run.restore(eng, record)
    due = periodic_or_never(checkpoint_every if checkpoint is not None else None, eng.time, "--checkpoint-every")
    toml_text = dump_scenario(run.s) if checkpoint is not None else ""
    status = "complete"
    try:
        while not run.done():
            t = run.frame(eng)
            if frames is not None:
                frames.offer(eng)
            if progress is not None and (p := run.progress()) is not None:
                progress(*p)
            if due(t):
                wall = wall_before + time.perf_counter() - wall0
                save_checkpoint(checkpoint, run.kind, toml_text, eng.state(), {**run.record(), "wall_s": wall})
    except KeyboardInterrupt:
        status = "interrupted"
    return run.conclude(eng, status, wall_before + time.perf_counter() - wall0)
