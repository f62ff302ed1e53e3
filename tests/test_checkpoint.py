"""Checkpoints: atomic writes, exact resume of simulate and meter."""

import os

import numpy as np
import pytest

from vibroseed.io.checkpoint import (
    CheckpointError,
    load_checkpoint,
    save_checkpoint,
)
from vibroseed.io.triggers import EveryNth, Periodic, periodic_or_never
from vibroseed.runs.simulate import run_simulation
from vibroseed.scenario import load_scenario

from .test_simulate import SMALL


class _StopAfter:
    """A progress callback that interrupts the run (as Ctrl-C would) after ``n`` periods (or holes)."""

    def __init__(self, n, word="period"):
        self.n = n
        self.word = word

    def __call__(self, frac, msg):
        if not msg.startswith(self.word):
            return  # settling
        self.n -= 1
        if self.n < 0:
            raise KeyboardInterrupt


def test_triggers_fire_on_their_schedule():
    tr = periodic_or_never(0.1)
    fired = [t for t in np.arange(0.0, 0.55, 0.01) if tr(t)]
    assert np.allclose(fired, [0.1, 0.2, 0.3, 0.4, 0.5])
    late = Periodic(0.1, start=0.2)
    assert [late(t) for t in (0.25, 0.3, 0.65, 0.7, 0.75)] == [False, True, True, True, False]  # 0.65: once
    assert not any(periodic_or_never(None)(t) for t in (0.0, 1.0, 1e9))
    with pytest.raises(ValueError, match="must be > 0"):
        Periodic(0.0)
    nth = EveryNth(3)
    assert [nth(0.0) for _ in range(7)] == [True, False, False, True, False, False, True]
    with pytest.raises(ValueError, match="--vtk-every 0: must be a whole number >= 1"):
        EveryNth(0, "--vtk-every")


def test_simulate_resumed_equals_uninterrupted(tmp_path):
    s = load_scenario(None, SMALL)
    whole = run_simulation(s)
    ck = tmp_path / "checkpoint.h5"
    # interrupted after a few periods (progress is called once per period)
    cut = run_simulation(s, progress=_StopAfter(3), checkpoint=ck, checkpoint_every=0.05)
    assert cut.status == "interrupted" and len(cut.t) < len(whole.t)
    resumed = run_simulation(s, checkpoint=ck, checkpoint_every=0.05, resume_from=ck)
    assert resumed.status == "complete"
    for name in ("t", "G", "H", "tray_z", "floor_force", "v_mean"):
        assert np.array_equal(getattr(whole, name), getattr(resumed, name)), name
    assert resumed.summary["G0"] == whole.summary["G0"] and resumed.summary["H0"] == whole.summary["H0"]


def test_interrupted_write_keeps_the_last_checkpoint(tmp_path, monkeypatch):
    path = tmp_path / "checkpoint.h5"
    eng = {"pos": np.ones((3, 3)), "step_count": 5}
    save_checkpoint(path, "simulate", "x = 1", eng, {"k": 1, "G": np.arange(3.0)})

    def killed(*args, **kwargs):
        raise KeyboardInterrupt  # the process dies between writing and moving the new file

    monkeypatch.setattr(os, "replace", killed)
    with pytest.raises(KeyboardInterrupt):
        save_checkpoint(path, "simulate", "x = 2", {"pos": np.zeros((3, 3)), "step_count": 9}, {"k": 2})
    monkeypatch.undo()
    toml, st, drv = load_checkpoint(path, "simulate")
    assert toml == "x = 1" and st["step_count"] == 5 and drv["k"] == 1 and np.array_equal(drv["G"], np.arange(3.0))


def test_checkpoint_errors_name_the_problem(tmp_path):
    with pytest.raises(CheckpointError, match="does not exist"):
        load_checkpoint(tmp_path / "none.h5", "simulate")
    save_checkpoint(tmp_path / "c.h5", "meter", "", {"step_count": 1}, {})
    with pytest.raises(CheckpointError, match="of 'meter', not of 'simulate'"):
        load_checkpoint(tmp_path / "c.h5", "simulate")
    (tmp_path / "bad.h5").write_text("not hdf5")
    with pytest.raises(CheckpointError, match="cannot be read"):
        load_checkpoint(tmp_path / "bad.h5", "simulate")


def test_meter_resumed_equals_uninterrupted(tmp_path):
    from vibroseed.metering.metering_run import run_metering

    from .test_metering import SMALL as METER

    s = load_scenario(None, METER)
    whole = run_metering(s)
    ck = tmp_path / "checkpoint.h5"
    cut = run_metering(s, progress=_StopAfter(40, "holes"), checkpoint=ck, checkpoint_every=0.02)
    assert cut.summary["status"] == "interrupted"
    resumed = run_metering(s, checkpoint=ck, checkpoint_every=0.02, resume_from=ck)
    assert resumed.summary["status"] == "complete"
    assert resumed.holes == whole.holes  # every pass, its time and its seeds
    assert np.array_equal(resumed.G, whole.G) and np.array_equal(resumed.under_plate, whole.under_plate)


def test_cli_simulate_checkpoint_and_resume(tmp_path):
    from typer.testing import CliRunner

    from vibroseed.cli import app

    runner = CliRunner()
    out = tmp_path / "run"
    sets = sum((["--set", x] for x in SMALL), [])
    res = runner.invoke(app, ["simulate", "--out", str(out), "--no-plots", "--checkpoint-every", "0.1", *sets])
    assert res.exit_code == 0, res.output
    assert (out / "checkpoint.h5").is_file()
    # a finished run is never resumed over
    again = runner.invoke(app, ["simulate", "--out", str(out), "--resume"])
    assert again.exit_code != 0 and "already holds a finished run" in again.output
    bad = runner.invoke(app, ["simulate", "--out", str(tmp_path / "none"), "--resume"])
    assert bad.exit_code != 0 and "does not exist" in bad.output
    mixed = runner.invoke(app, ["simulate", "--out", str(out), "--resume", *sets])
    assert mixed.exit_code != 0 and "drop SCENARIO and --set" in mixed.output
    neg = runner.invoke(app, ["simulate", "--out", str(tmp_path / "x"), "--checkpoint-every", "0", *sets])
    assert neg.exit_code != 0 and "must be > 0" in neg.output
    # as if killed after the last checkpoint: the resumed run writes the same series
    import json

    series = (out / "series.csv").read_text()
    summary = json.loads((out / "summary.json").read_text())
    summary["status"] = "interrupted"
    (out / "summary.json").write_text(json.dumps(summary))
    (out / "series.csv").unlink()
    ok = runner.invoke(app, ["simulate", "--out", str(out), "--no-plots", "--resume"])
    assert ok.exit_code == 0, ok.output
    assert (out / "series.csv").read_text() == series
    # issue 27: a run of another scenario into a folder holding an interrupted one was
    # written over it, and its stale checkpoint later resumed
    summary["status"] = "interrupted"
    (out / "summary.json").write_text(json.dumps(summary))
    other = runner.invoke(app, ["simulate", "--out", str(out), *sets, "--set", "vibration.frequency=12"])
    assert other.exit_code != 0 and "holds another run (summary.json with status 'interrupted')" in other.output
    assert (out / "series.csv").read_text() == series  # untouched
    # the folder's scenario says 12 Hz, its checkpoint is of the 10.5 Hz run: --resume refuses, naming both
    s12 = load_scenario(None, [*SMALL, "vibration.frequency=12"])
    from vibroseed.scenario import dump_scenario

    (out / "scenario.toml").write_text(dump_scenario(s12))
    stale = runner.invoke(app, ["simulate", "--out", str(out), "--resume"])
    assert stale.exit_code != 0 and "belongs to another run" in stale.output
    assert "vibration.frequency: 10.5 in the checkpoint, 12.0 in the folder" in stale.output


def test_force_replaces_a_run_and_its_traces(tmp_path):
    from vibroseed.io.files import OutputError, prepare_out_dir

    out = tmp_path / "run"
    (out / "vtk").mkdir(parents=True)
    for name in ("scenario.toml", "checkpoint.h5", "series.csv"):
        (out / name).write_text("old")
    traces = ("scenario.toml", "checkpoint.h5", "trajectory.h5", "vtk")
    with pytest.raises(OutputError, match=r"holds another run \(scenario.toml, checkpoint.h5, vtk\)"):
        prepare_out_dir(out, "summary.json", traces=traces)
    prepare_out_dir(out, "summary.json", force=True, traces=traces)
    assert sorted(p.name for p in out.iterdir()) == ["series.csv"]  # the traces are gone, results overwritten later
    with pytest.raises(OutputError, match="is a file, not a folder"):
        prepare_out_dir(out / "series.csv", "summary.json")


def _full_rows_state(st: dict) -> dict:
    """``st`` as states were saved before the list was packed (no ``list_layout`` key): rows of a
    fixed capacity holding every partner, the higher-numbered ones first, then the lower ones in
    increasing order, the two slots of a pair linked by ``mirror``, each with the contact flag."""
    old = {
        k: v
        for k, v in st.items()
        if k not in ("up_start", "up_j", "slot_on", "contact", "lo_start", "lo_slot", "list_layout", "row_capacity")
    }
    us, uj = st["up_start"], st["up_j"]
    n = len(us) - 1
    rows = [[(int(uj[q]), q) for q in range(us[i], us[i + 1])] for i in range(n)]
    nup = np.array([len(r) for r in rows], np.int32)
    for i in range(n):
        for j, q in rows[i][: nup[i]]:
            rows[j].append((i, q))
    cap = max(len(r) for r in rows) + 1
    old["nbr"] = np.zeros((n, cap), np.int32)
    old["mirror"] = np.zeros((n, cap), np.int32)
    old["pair_on"] = np.zeros((n, cap), np.uint8)
    old["pair_xi"] = np.zeros((n, cap, 3))
    old["pair_f"] = np.zeros((n, cap, 6))
    old["nnbr"] = np.array([len(r) for r in rows], np.int32)
    old["nup"] = nup
    where = {}
    for i in range(n):
        for k, (j, q) in enumerate(rows[i]):
            old["nbr"][i, k] = j
            old["pair_on"][i, k] = st["slot_on"][q]
            if k < nup[i]:
                old["pair_xi"][i, k] = st["contact"][q, :3]
            where.setdefault(q, []).append((i, k))
    for (i, k), (j, m) in where.values():
        old["mirror"][i, k], old["mirror"][j, m] = m, k
    old["pair_f_layout"] = 2
    return old


def test_a_state_saved_with_the_full_row_list_continues_the_same():
    # states written before the neighbour list was packed (session 6) hold fixed-capacity full
    # rows: loading one packs it, and the run continues bit for bit
    from vibroseed.engine import Engine, SineTray
    from vibroseed.runs.bed_setup import build_bed
    from vibroseed.scenario import load_scenario

    s = load_scenario(None, ["bed.seeds=60", "tray.length=0.015", "tray.width=0.015"])
    e = build_bed(s)
    e.set_tray(SineTray(s.vibration.amplitude, s.vibration.frequency))
    e.run(300)
    old = _full_rows_state(e.state())
    assert np.any(old["pair_on"]) and np.any(old["pair_xi"] != 0)  # contacts under way, springs loaded
    a, b = Engine.from_state(e.state()), Engine.from_state(old)
    assert b.pairs == a.pairs and np.array_equal(b.slot_on[: b.pairs], a.slot_on[: a.pairs])
    a.run(200)
    b.run(200)
    assert np.array_equal(a.pos, b.pos) and np.array_equal(a.omega, b.omega)


def test_a_checkpoint_damaged_in_place_is_refused(tmp_path):
    # issue 27: 4000 bytes overwritten in the middle of checkpoint.h5 resumed as complete, wrong
    import h5py

    path = tmp_path / "checkpoint.h5"
    state = {"pos": np.linspace(0.0, 1.0, 3000).reshape(-1, 3), "params_layout": 2, "external": ""}
    save_checkpoint(path, "simulate", "[seed]\n", state, {"k": 7, "G": np.arange(5.0)})
    scenario, eng, drv = load_checkpoint(path, "simulate")  # intact: reads back
    assert np.array_equal(eng["pos"], state["pos"]) and drv["k"] == 7 and scenario == "[seed]\n"
    with h5py.File(path, "r") as fh:
        offset = fh["engine/pos"].id.get_offset()  # where the positions' bytes lie in the file
    data = bytearray(path.read_bytes())
    data[offset + 800 : offset + 808] = np.float64(0.123).tobytes()  # one position changed
    path.write_bytes(bytes(data))
    with pytest.raises(CheckpointError, match="damaged: its contents no longer match the checksum"):
        load_checkpoint(path, "simulate")
    data[offset + 100 : offset + 4100] = bytes(4000)  # and a 4000-byte stretch zeroed
    path.write_bytes(bytes(data))
    with pytest.raises(CheckpointError, match="damaged|cannot be read"):
        load_checkpoint(path, "simulate")
