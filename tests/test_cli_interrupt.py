"""The command line's own interruption paths: a real SIGINT (Ctrl-C) to ``vibroseed simulate``,
and ``meter --resume`` continuing a run that had already scored holes (issue 27, item 9)."""

import csv
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

from typer.testing import CliRunner

from vibroseed.cli import app
from vibroseed.metering.metering_run import MeteringRun

from .test_metering import SMALL as METER
from .test_simulate import SMALL

runner = CliRunner()


def _sets(overrides):
    return [a for o in overrides for a in ("--set", o)]


def _vibroseed() -> list[str]:
    exe = shutil.which("vibroseed")
    return [exe] if exe else [sys.executable, "-c", "from vibroseed.cli import main; main()"]


def test_ctrl_c_writes_what_was_computed_in_one_message_and_resume_finishes(tmp_path):
    out = tmp_path / "run"
    args = ["simulate", "--out", str(out), "--no-plots", "--checkpoint-every", "0.05", *_sets([*SMALL, "run.sample=4"])]
    proc = subprocess.Popen(
        [*_vibroseed(), *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        start_new_session=True,  # its own process group, as a terminal's foreground job
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),  # a shell's background job ignores it
    )
    deadline = time.monotonic() + 300
    while not (out / "checkpoint.h5").exists() and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.2)
    assert proc.poll() is None, proc.communicate()[0]
    os.killpg(proc.pid, signal.SIGINT)  # what Ctrl-C sends: the whole foreground group
    output, _ = proc.communicate(timeout=120)
    assert proc.returncode == 130, output
    assert "Traceback" not in output
    assert "interrupted:" in output and "samples computed so far" in output
    sm = json.loads((out / "summary.json").read_text())
    assert sm["status"] == "interrupted"
    rows = (out / "series.csv").read_text().splitlines()
    assert 1 < len(rows) < 1 + 8 * sm["samples_per_period"] + 4 * 10.5 * sm["samples_per_period"]
    res = runner.invoke(app, ["simulate", "--out", str(out), "--no-plots", "--resume"])
    assert res.exit_code == 0, res.output
    assert json.loads((out / "summary.json").read_text())["status"] == "complete"


def _holes(folder: Path) -> list[dict]:
    with open(folder / "holes.csv") as fh:
        return list(csv.DictReader(fh))


def test_meter_resume_with_holes_already_scored_gives_the_uninterrupted_run(tmp_path, monkeypatch):
    args = ["--no-plots", "--threads", "1", *_sets(METER)]
    full = tmp_path / "full"
    res = runner.invoke(app, ["meter", "--out", str(full), *args])
    assert res.exit_code == 0, res.output
    # the same run, interrupted (Ctrl-C is a KeyboardInterrupt in the frame loop) once five holes
    # are scored, with a checkpoint every 0.02 s of vibration
    part = tmp_path / "part"
    frame = MeteringRun.frame

    def interrupting(self, eng):
        if self.scored >= 5:
            raise KeyboardInterrupt
        return frame(self, eng)

    monkeypatch.setattr(MeteringRun, "frame", interrupting)
    res = runner.invoke(app, ["meter", "--out", str(part), "--checkpoint-every", "0.02", *args])
    assert res.exit_code == 130, res.output
    assert "holes scored so far" in res.output
    assert json.loads((part / "summary.json").read_text())["holes_scored"] == 5
    monkeypatch.setattr(MeteringRun, "frame", frame)
    from vibroseed.io.checkpoint import load_checkpoint

    record = load_checkpoint(part / "checkpoint.h5", "meter")[2]
    assert 0 < record["scored"] <= 5  # the checkpoint holds scored holes
    res = runner.invoke(app, ["meter", "--out", str(part), "--no-plots", "--threads", "1", "--resume"])
    assert res.exit_code == 0, res.output
    assert _holes(part) == _holes(full)  # every pass, count and time, as uninterrupted
    a, b = (json.loads((f / "summary.json").read_text()) for f in (full, part))
    for k in ("pass_index", "multiple_index", "miss_index", "holes_scored", "G0", "H0"):
        assert a[k] == b[k], k
