"""The Warp engine's parts against the CPU engine, on Warp's CPU device: the same bits."""

import numpy as np
import pytest

from vibroseed.gpu import INSTALL_HINT

pytest.importorskip("warp", reason=f"NVIDIA Warp is not installed ({INSTALL_HINT})")

from tests.test_engine import ROLLING_BED, _dense_bed
from vibroseed.engine.forces import contacts_and_kick
from vibroseed.engine.params import PERIODIC as P_PERIODIC

_LANDED = {}


def _landed_state(overrides) -> dict:
    """The state of ``_dense_bed(steps=6000)`` (a walled bed landed on the floor), built once per
    module for each law."""
    if overrides not in _LANDED:
        _LANDED[overrides] = _dense_bed(steps=6000, overrides=overrides).state()
    return _LANDED[overrides]


def _landed(overrides):
    from vibroseed.engine import Engine

    st = _landed_state(overrides)
    return Engine.from_state({k: v.copy() if isinstance(v, np.ndarray) else v for k, v in st.items()})


def _numba_sweep(e, a, drift):
    """The CPU engine's production sweep (one block) on the arrays ``a``."""
    flags = e._flags.copy()
    contacts_and_kick(
        a["pos"], a["vel"], a["omega"], a["_vel_pred"], a["_omega_pred"], e.radius, e.inv_mass, e.inv_inertia,
        e.up_start, e.up_j, a["slot_on"], flags, a["contact"], e.lo_start, e.lo_slot, a["wall_xi"], e.walls,
        a["force"], a["torque"], a["floor_fz"], e.params, e.tray_z, e.tray_velocity, 0.5 * e.dt, e.dt, drift,
        e.pos_build, a["err"], e.ext_force, e.ext_torque, np.zeros(e.n, np.int64), np.zeros((2, 6)), 1,
        e._nl.records,
    )  # fmt: skip
    return a


@pytest.mark.parametrize("overrides", [(), ROLLING_BED], ids=["linear", "hertz-mindlin-rolling"])
def test_warp_sweep_equals_the_cpu_sweep(overrides):
    """A walled, landed bed (some 350 contacts, rows of every length, seeds on the floor and the
    side walls): one sweep with and without the drift, by numba and by Warp on its CPU device,
    leaves every array with the same bits (positions, velocities, spins, predictions, forces,
    torques, the tray's load, the wall springs, the contact records and flags, the status)."""
    from vibroseed.gpu import forces as gf

    e = _landed(overrides)
    assert len(e.contact_pairs()) > 100 and e.rolling == bool(overrides)
    st = e.state()
    for drift in (True, False):
        start = {k: np.array(st[k], dtype=dt, copy=True) for k, dt in gf.STATE_ARRAYS.items()}
        ref = _numba_sweep(e, {k: v.copy() for k, v in start.items()}, drift)
        got = gf.sweep_engine_state(e, {k: v.copy() for k, v in start.items()}, drift)
        for k in gf.STATE_ARRAYS:
            assert ref[k].dtype == got[k].dtype and ref[k].shape == got[k].shape, k
            differ = np.ascontiguousarray(ref[k]).view(np.uint8) != np.ascontiguousarray(got[k]).view(np.uint8)
            assert not differ.any(), (drift, k, int(differ.sum()))
        moved = np.abs(ref["pos"] - start["pos"]).max() if drift else np.abs(ref["vel"] - start["vel"]).max()
        assert moved > 0  # the sweep did something
    # a seed moved by a skin since the build: both flag the rebuild
    from vibroseed.engine import params as P
    from vibroseed.engine.codes import REBUILD_DUE

    e.pos_build[7, 0] -= e.params[P.SKIN]
    start = {k: np.array(st[k], dtype=dt, copy=True) for k, dt in gf.STATE_ARRAYS.items()}
    ref = _numba_sweep(e, {k: v.copy() for k, v in start.items()}, True)
    got = gf.sweep_engine_state(e, {k: v.copy() for k, v in start.items()}, True)
    assert ref["err"][REBUILD_DUE] == got["err"][REBUILD_DUE] == 1


def _state_bits_differ(ref: dict, got: dict, pairs: int) -> dict:
    """Arrays whose bits differ between two engines' states (the slot arrays up to ``pairs``)."""
    out = {}
    for k in ("pos", "vel", "omega", "_vel_pred", "_omega_pred", "force", "torque", "floor_fz", "wall_xi"):
        out[k] = np.ascontiguousarray(ref[k]).view(np.uint8) != np.ascontiguousarray(got[k]).view(np.uint8)
    for k in ("contact", "slot_on", "up_j", "lo_slot"):
        out[k] = np.ascontiguousarray(ref[k][:pairs]).view(np.uint8) != np.ascontiguousarray(got[k][:pairs]).view(
            np.uint8
        )
    for k in ("up_start", "lo_start", "pos_build"):
        out[k] = np.asarray(ref[k]) != np.asarray(got[k])
    return {k: int(v.sum()) for k, v in out.items() if v.any()}


@pytest.mark.parametrize("overrides", [(), ROLLING_BED], ids=["linear", "hertz-mindlin-rolling"])
def test_warp_engine_steps_as_the_cpu_engine(overrides):
    """The Warp engine (on Warp's CPU device) and the CPU engine from the same landed, walled bed
    under the sine tray: 2000 steps (about a fifth of a period at 10.5 Hz; the bed thrown up and
    landing, a rebuild every few dozen steps) leave the same bits in every array of the state,
    the neighbour list included, after the same number of rebuilds."""
    from vibroseed.engine import SineTray
    from vibroseed.gpu.engine import WarpEngine

    e = _landed(overrides)
    e.set_tray(SineTray(4e-3, 10.5))
    w = WarpEngine(e, device="cpu")
    before = e.rebuilds
    w.run(1500)
    w.run(500)  # a second call: the first ended on a whole step, as the CPU engine's do
    e.run(2000)
    assert e.rebuilds - before > 10 and w.rebuilds == e.rebuilds and w.step_count == e.step_count
    got = w.to_numpy()
    assert _state_bits_differ(e.state(), got, e.pairs) == {}
    assert np.array_equal(got["tray_state"], e.tray_state)


def test_warp_engine_on_a_periodic_bed():
    """The stored 80-seed periodic bed (tests/data/engine_regression.npz): positions wrapped at
    each rebuild, pairs across the periodic sides, the floor alone; 3000 steps, the same bits."""
    from tests.test_engine_regression import DATA
    from vibroseed.engine import Engine, SineTray
    from vibroseed.gpu.engine import WarpEngine
    from vibroseed.runs.bed_setup import engine_params
    from vibroseed.scenario import load_scenario

    s = load_scenario(None, [str(x) for x in DATA["periodic/overrides"]])
    init = {k: DATA[f"periodic/init_{k}"] for k in ("pos", "vel", "omega", "radius", "mass")}
    e = Engine(init["pos"], init["vel"], init["radius"], init["mass"], engine_params(s), init["omega"])
    e.set_tray(SineTray(s.vibration.amplitude, s.vibration.frequency))
    assert e.params[P_PERIODIC] > 0
    w = WarpEngine(e)
    before = e.rebuilds
    w.run(3000)
    e.run(3000)
    assert e.rebuilds - before > 5 and w.rebuilds == e.rebuilds
    assert _state_bits_differ(e.state(), w.to_numpy(), e.pairs) == {}


def test_warp_engine_with_the_dynamic_tray():
    """The tray as a degree of freedom (mass on a spring and damper, driven; its load the seeds'
    reaction summed in index order): 2000 steps, the same bits, the tray's state too."""
    from vibroseed.engine import DynamicTray
    from vibroseed.gpu.engine import WarpEngine

    e = _landed(())
    e.set_tray(DynamicTray(amplitude=4e-3, frequency=10.5, mass=0.05, stiffness=2e3, damping=2.0))
    w = WarpEngine(e)
    w.run(2000)
    e.run(2000)
    assert w.rebuilds == e.rebuilds
    got = w.to_numpy()
    assert _state_bits_differ(e.state(), got, e.pairs) == {}
    assert np.array_equal(got["tray_state"], e.tray_state) and e.tray_state[0] != 0.0


def test_what_the_warp_engine_lacks_is_refused():
    from vibroseed.engine.body_force import BodyForce
    from vibroseed.gpu.engine import UnsupportedError, WarpEngine

    e = _landed(())
    e.set_external(BodyForce(e.n, (3e-4, -1e-4, 5e-4)))
    with pytest.raises(UnsupportedError, match="external force provider"):
        WarpEngine(e)


def test_simulate_with_the_warp_backend_gives_the_same_run():
    """The whole protocol (settling on the CPU engine, then the vibration's steps on the Warp
    engine, on its CPU device): the same series, bit for bit, and the same measures."""
    from tests.test_simulate import SMALL
    from vibroseed.runs.simulate import run_simulation
    from vibroseed.scenario import load_scenario

    s = load_scenario(None, SMALL)
    ref = run_simulation(s)
    got = run_simulation(s, backend="warp", device="cpu")
    for k in ("t", "G", "H", "h_v", "tray_z", "floor_force", "v_mean"):
        assert np.array_equal(getattr(ref, k), getattr(got, k)), k
    for k in ("G0", "H0", "transient_periods", "regime"):
        assert ref.summary[k] == got.summary[k], k
    assert (ref.summary["backend"], got.summary["backend"]) == ("numba", "warp (cpu)")


def test_backend_and_device_errors_name_what_is_allowed(tmp_path):
    from typer.testing import CliRunner

    from vibroseed.cli import app

    runner = CliRunner()
    res = runner.invoke(app, ["simulate", "--backend", "cuda", "--out", str(tmp_path / "a")])
    assert res.exit_code == 2 and "allowed are numba, warp" in res.output
    res = runner.invoke(app, ["simulate", "--backend", "warp", "--device", "cuda:7", "--out", str(tmp_path / "b")])
    assert res.exit_code == 2 and "--device 'cuda:7'" in res.output and "cpu" in res.output
    res = runner.invoke(app, ["simulate", "--backend", "warp", "--engine", "lammps", "--out", str(tmp_path / "c")])
    assert res.exit_code == 2 and "cannot be combined with --engine lammps" in res.output
    assert not (tmp_path / "a").exists() and not (tmp_path / "b").exists()


def test_a_sweep_case_on_the_warp_backend(tmp_path):
    """A sweep's case (``run_case``, what each Dask worker runs) with ``backend="warp"``: the
    same summary as on numba, the backend recorded; a command without the backend is refused
    before any case runs."""
    from tests.test_simulate import SMALL
    from vibroseed.studies.run_registry import run_case
    from vibroseed.studies.sweep import SweepError, run_sweep

    ref = run_case("simulate", None, SMALL, ["vibration.frequency=12"], str(tmp_path / "n"), 1)
    got = run_case("simulate", None, SMALL, ["vibration.frequency=12"], str(tmp_path / "w"), 1, None, "warp", "cpu")
    assert got["status"] == "complete" and got["backend"] == "warp (cpu)"
    for k in ("G0", "H0", "transient_periods", "regime", "G_harmonics", "H_harmonics", "bed_takeoff_phase_deg"):
        assert ref[k] == got[k], k
    assert (tmp_path / "n" / "series.csv").read_bytes() == (tmp_path / "w" / "series.csv").read_bytes()
    with pytest.raises(SweepError, match="allowed are numba"):
        run_sweep("meter", ["vibration.frequency=10,11"], tmp_path / "m", base_overrides=SMALL, backend="warp")
    assert not (tmp_path / "m").exists()


def test_meter_refuses_the_warp_backend(tmp_path):
    from typer.testing import CliRunner

    from vibroseed.cli import app

    res = CliRunner().invoke(app, ["meter", "--backend", "warp", "--out", str(tmp_path / "m")])
    assert res.exit_code == 2 and "no suction plate yet" in res.output and not (tmp_path / "m").exists()


def test_trouble_on_the_warp_engine_gives_the_cpu_engines_message():
    """A step far too large for the contacts: both engines stop at the same step with the same
    SimulationError, naming the same seeds, the time and what to change."""
    from vibroseed.engine import SimulationError, SineTray
    from vibroseed.engine import params as P
    from vibroseed.gpu.engine import run_on_warp

    messages = []
    for advance in (lambda e, n: e.run(n), lambda e, n: run_on_warp(e, n, "cpu")):
        e = _landed(())
        e.params[P.DT] *= 40.0
        e.set_tray(SineTray(4e-3, 10.5))
        with pytest.raises(SimulationError) as info:
            advance(e, 2000)
        messages.append((str(info.value), e.step_count))
    assert messages[0] == messages[1]
    assert "run.timestep" in messages[0][0] and messages[0][1] > 0
