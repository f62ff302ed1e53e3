"""The one run driver (:mod:`vibroseed.runs.driver`): prepare, frames, conclude.

A toy run on a stand-in engine checks the template itself: after each frame the frame writers,
then the progress, then a checkpoint when its trigger is due; Ctrl-C during the frames concludes
with what was recorded, as ``"interrupted"``; during preparation it goes up to the caller. The
real runs (simulate, meter) are checked through it in ``test_checkpoint.py`` (resumed equals
uninterrupted, bit for bit).
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from vibroseed.io.checkpoint import load_checkpoint
from vibroseed.runs.driver import Run, RunResult, drive
from vibroseed.scenario import load_scenario


class _Engine(SimpleNamespace):
    def state(self):
        return {"pos": np.array([[self.time, 0.0, 0.0]])}


class _Toy(Run):
    kind = "toy"

    def __init__(self, frames=10, stop_at=None, stop_preparing=False):
        super().__init__(load_scenario(None))
        self.n, self.stop_at, self.stop_preparing = frames, stop_at, stop_preparing
        self.log: list[str] = []
        self.k = 0

    def prepare(self, progress):
        if self.stop_preparing:
            raise KeyboardInterrupt
        return _Engine(time=0.0)

    def done(self):
        return self.k >= self.n

    def frame(self, eng):
        if self.k == self.stop_at:
            raise KeyboardInterrupt
        self.k += 1
        eng.time = 0.01 * self.k  # [s]
        self.log.append(f"frame {self.k}")
        return eng.time

    def progress(self):
        return (self.k / self.n, f"{self.k}") if self.k % 2 == 0 else None

    def record(self):
        return {"k": self.k}

    def conclude(self, eng, status, wall):
        return SimpleNamespace(summary={"status": status, "frames": self.k, "wall_time_s": wall})


class _Writer:
    def __init__(self, log):
        self.log = log

    def offer(self, eng):
        self.log.append(f"offer {eng.time:.2f}")


def test_each_frame_is_followed_by_writers_then_progress_then_a_due_checkpoint(tmp_path, monkeypatch):
    import vibroseed.io.checkpoint as ck

    run = _Toy()
    saves = []
    real_save = ck.save_checkpoint

    def save(path, kind, toml, state, record):
        run.log.append(f"checkpoint k={record['k']}")
        saves.append(record)
        real_save(path, kind, toml, state, record)

    monkeypatch.setattr(ck, "save_checkpoint", save)
    res = drive(
        run,
        progress=lambda frac, msg: run.log.append(f"progress {msg}"),
        checkpoint=tmp_path / "ck.h5",
        checkpoint_every=0.025,
        frames=_Writer(run.log),
    )
    assert res.summary["status"] == "complete" and res.summary["frames"] == 10
    assert run.log[:8] == [
        "frame 1",
        "offer 0.01",
        "frame 2",
        "offer 0.02",
        "progress 2",
        "frame 3",
        "offer 0.03",
        "checkpoint k=3",  # 0.03 is the first frame past 0.025
    ]
    assert [r["k"] for r in saves] == [3, 5, 8, 10]  # past 0.025, 0.05, 0.075, 0.1 s
    assert all(r["wall_s"] >= 0.0 for r in saves)
    _, state, record = load_checkpoint(tmp_path / "ck.h5", "toy")
    assert record["k"] == 10 and state["pos"][0, 0] == pytest.approx(0.1)


def test_ctrl_c_in_the_frames_concludes_with_what_was_recorded():
    res = drive(_Toy(stop_at=4))
    assert res.summary == {"status": "interrupted", "frames": 4, "wall_time_s": res.summary["wall_time_s"]}


def test_ctrl_c_while_preparing_goes_up_to_the_caller():
    with pytest.raises(KeyboardInterrupt):
        drive(_Toy(stop_preparing=True))


def test_results_share_one_container():
    from vibroseed.metering.metering_run import MeteringResult
    from vibroseed.runs.repose import ReposeResult
    from vibroseed.runs.simulate import SimulationResult

    for cls in (SimulationResult, MeteringResult, ReposeResult):
        assert issubclass(cls, RunResult)
    assert MeteringResult([], {"status": "interrupted"}).status == "interrupted"
