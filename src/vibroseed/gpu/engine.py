"""The Warp engine: the CPU engine's time loop, with its state in Warp arrays on one device.

:class:`WarpEngine` takes a CPU :class:`~vibroseed.engine.Engine` (built, its list made and its
start-up forces evaluated) and carries its state on: velocity Verlet with the fused force sweep
of :mod:`vibroseed.gpu.forces`, the list rebuilt by :mod:`vibroseed.gpu.neighbors` whenever the
rebuild test flags it, the prescribed tray's motion computed on the host by the CPU engine's own
function. Each step is the CPU engine's arithmetic in its order, so on Warp's CPU device the two
give the same bits (``tests/test_warp_engine.py``).

The tray is prescribed (at rest or sinusoidal, its motion from the CPU engine's own function on
the host) or dynamic (its kick and drift on the host, the seeds' reaction summed on the device by
one thread in index order, as the CPU engine sums it). What it does not do yet is refused with an
error (:class:`UnsupportedError`), never run differently: an external force provider (the
suction plate), mesh walls.
This is the first form of the GPU engine of issue 25: the step loop launches its kernels from
the host and reads the status back every step (CUDA graphs and batches of cases come next).
"""

import numpy as np

from ..engine import params as P
from ..engine.codes import ERR_CODE, REBUILD_DUE, REBUILDS
from ..engine.neighbors import XI_COLUMNS, XI_COLUMNS_ROLLING
from ..engine.system import CAPACITY_MARGIN, SLOT_MARGIN
from ..engine.tray import TRAY_A, TRAY_V, TRAY_Z, prescribed_motion, tray_acceleration
from . import forces as gf
from . import neighbors as gn
from . import require_warp

wp = require_warp()


class UnsupportedError(ValueError):
    """The case needs what the Warp engine does not have yet; the message names it."""


def _scalar_function(f):
    """The Python function behind a numba dispatcher (the host computes with it)."""
    return getattr(f, "py_func", f)


class WarpEngine:
    """The state of a CPU engine ``engine`` on ``device`` (``"cpu"`` or ``"cuda:N"``), advanced by
    Warp kernels; :meth:`run` as :meth:`vibroseed.engine.Engine.run`, :meth:`to_numpy` reads the
    state back under the CPU engine's names."""

    def __init__(self, engine, device: str = "cpu"):
        e = engine
        if e.external is not None:
            raise UnsupportedError(
                f"the Warp engine has no external force provider yet (this engine has {e.external.name!r}: "
                "the suction plate, mesh walls and body forces are the CPU engine's for now); use --backend numba"
            )
        self.device = device
        self.n = e.n
        self.dt = e.dt
        self.params = e.params.copy()
        self.rolling = bool(e.rolling)
        self.step_count = e.step_count
        self.tray_state = e.tray_state.copy()
        self.rebuilds = e.rebuilds
        self._prescribed = _scalar_function(prescribed_motion)
        self._tray_acceleration = _scalar_function(tray_acceleration)
        self.dynamic = bool(self.params[P.TRAY_MODE] == P.TRAY_DYNAMIC)
        st = e.state()

        def arr(a):
            a = np.ascontiguousarray(a)
            return wp.array(a, dtype=wp.dtype_from_numpy(a.dtype), device=device)

        self.a = {k: arr(np.asarray(st[k], dtype=dt)) for k, dt in gf.STATE_ARRAYS.items()}
        for k in ("radius", "inv_mass", "inv_inertia", "up_start", "up_j", "lo_start", "lo_slot", "walls", "pos_build"):
            self.a[k] = arr(getattr(e, k))
        self.a["p"] = arr(self.params)
        self.a["ext_force"] = wp.zeros((0, 3), dtype=wp.float64, device=device)
        self.a["ext_torque"] = wp.zeros((0, 3), dtype=wp.float64, device=device)
        self.a["displacement"] = wp.zeros((self.n, 3), dtype=wp.float64, device=device)
        self._allocate_scratch(e.capacity, e.slot_capacity)
        self.a["err"].assign(np.asarray(st["err"], dtype=np.int64))

    # -- the list --------------------------------------------------------------------------
    def _allocate_scratch(self, capacity: int, slots: int) -> None:
        n, d = self.n, self.device
        self.capacity = capacity
        self.a["nbr_new"] = wp.zeros((n, capacity + 1), dtype=wp.int32, device=d)
        self.a["nup_new"] = wp.zeros(n, dtype=wp.int32, device=d)
        self.a["j_new"] = wp.zeros(slots, dtype=wp.int32, device=d)
        self.a["on_new"] = wp.zeros(slots, dtype=wp.uint8, device=d)
        columns = XI_COLUMNS_ROLLING if self.rolling else XI_COLUMNS
        self.a["xi_new"] = wp.zeros((slots, columns), dtype=wp.float64, device=d)
        self.a["lo_key"] = wp.zeros(2 * slots, dtype=wp.int32, device=d)
        self.a["lo_value"] = wp.zeros(2 * slots, dtype=wp.int32, device=d)

    @property
    def slot_capacity(self) -> int:
        return self.a["up_j"].shape[0]

    def _grow_slots(self, slots: int) -> None:
        """Room for ``slots`` pairs, the current pairs kept."""
        d = self.device
        for k, dtype in (("up_j", wp.int32), ("slot_on", wp.uint8), ("lo_slot", wp.int32)):
            new = wp.zeros(slots, dtype=dtype, device=d)
            old = self.a[k]
            wp.copy(new, old, count=old.shape[0])
            self.a[k] = new
        old = self.a["contact"]
        new = wp.zeros((slots, old.shape[1]), dtype=wp.float64, device=d)
        wp.copy(new, old, count=old.shape[0] * old.shape[1])
        self.a["contact"] = new
        self._allocate_scratch(self.capacity, slots)

    def _rebuild(self) -> int:
        """Rebuild the list at the current positions, growing rows or slots until it fits; returns
        the builds made (a build that did not fit counts, as the CPU engine counts it)."""
        a, d, p = self.a, self.device, self.params
        n = self.n
        periodic = p[P.PERIODIC] > 0.0
        lx, ly, skin = float(p[P.LX]), float(p[P.LY]), float(p[P.SKIN])
        if periodic:
            wp.launch(gn.wrap_positions, dim=n, inputs=[a["pos"], lx, ly], device=d)
        ext = wp.array([0.0, np.inf, -np.inf], dtype=wp.float64, device=d)
        wp.launch(gn.extent, dim=n, inputs=[a["pos"], a["radius"], ext], device=d)
        rmax, zmin, zmax = (float(x) for x in ext.numpy())
        nx, ny, nz, csx, csy, csz = gn.grid(rmax, zmin, zmax, n, lx, ly, skin)
        ncell = nx * ny * nz
        cell = wp.zeros(2 * n, dtype=wp.int32, device=d)
        order = wp.zeros(2 * n, dtype=wp.int32, device=d)
        cxyz = wp.zeros((n, 3), dtype=wp.int32, device=d)
        counts = wp.zeros(ncell + 1, dtype=wp.int32, device=d)
        wp.launch(
            gn.bin_seeds,
            dim=n,
            inputs=[a["pos"], zmin, csx, csy, csz, nx, ny, nz, cell, cxyz, order, counts],
            device=d,
        )
        wp.utils.radix_sort_pairs(cell, order, n)  # stable: within a cell, by seed index
        start = wp.zeros(ncell + 1, dtype=wp.int32, device=d)
        wp.utils.array_scan(counts, start, inclusive=False)
        cpos = wp.zeros((n, 4), dtype=wp.float64, device=d)
        wp.launch(gn.cell_ordered, dim=n, inputs=[a["pos"], a["radius"], order, cpos], device=d)
        builds = 0
        while True:
            builds += 1
            most = wp.zeros(1, dtype=wp.int32, device=d)
            wp.launch(
                gn.upper_rows,
                dim=n,
                inputs=[cpos, order, cxyz, start, nx, ny, nz, lx, ly, periodic, skin, a["nbr_new"], a["nup_new"], most],
                device=d,
            )
            longest = int(most.numpy()[0])
            if longest > self.capacity:
                self._allocate_scratch(longest + CAPACITY_MARGIN, self.slot_capacity)
                continue
            nup = a["nup_new"].numpy().astype(np.int64)
            start_new = np.zeros(n + 1, dtype=np.int64)
            np.cumsum(nup, out=start_new[1:])
            total = int(start_new[n])
            if total > self.slot_capacity:
                self._grow_slots(int(SLOT_MARGIN * total) + 16)
                continue
            break
        start_new_w = wp.array(start_new, dtype=wp.int64, device=d)
        wp.launch(
            gn.adopt_rows,
            dim=n,
            inputs=[
                a["up_start"], a["up_j"], a["slot_on"], a["contact"], a["nbr_new"], a["nup_new"], start_new_w,
                a["j_new"], a["on_new"], a["xi_new"], self.rolling,
            ],
            device=d,
        )  # fmt: skip
        lo_count = wp.zeros(n, dtype=wp.int32, device=d)
        wp.launch(
            gn.install_rows,
            dim=total,
            inputs=[
                a["up_j"], a["slot_on"], a["contact"], a["j_new"], a["on_new"], a["xi_new"], self.rolling,
                a["lo_key"], a["lo_value"], lo_count,
            ],
            device=d,
        )  # fmt: skip
        wp.copy(a["up_start"], start_new_w)
        # the lower rows: the slots sorted by partner, stably (so in increasing slot order)
        wp.utils.radix_sort_pairs(a["lo_key"], a["lo_value"], total)
        wp.copy(a["lo_slot"], a["lo_value"], count=total)
        lo_start = np.zeros(n + 1, dtype=np.int64)
        np.cumsum(lo_count.numpy().astype(np.int64), out=lo_start[1:])
        a["lo_start"].assign(lo_start)
        wp.copy(a["pos_build"], a["pos"])
        return builds

    # -- the time loop ---------------------------------------------------------------------
    def _sweep(self, floor_z: float, floor_vz: float, kick: float, dt_hist: float, drift: bool) -> None:
        a, d = self.a, self.device
        wp.launch(
            gf.pair_rows,
            dim=self.n,
            inputs=[
                a["pos"], a["_vel_pred"], a["_omega_pred"], a["radius"], a["inv_mass"], a["inv_inertia"],
                a["up_start"], a["up_j"], a["slot_on"], a["contact"], a["p"], dt_hist, a["err"], self.rolling,
            ],
            device=d,
        )  # fmt: skip
        wp.launch(
            gf.gather_kick,
            dim=self.n,
            inputs=[
                a["pos"], a["vel"], a["omega"], a["_vel_pred"], a["_omega_pred"], a["radius"], a["inv_mass"],
                a["inv_inertia"], a["up_start"], a["slot_on"], a["contact"], a["lo_start"], a["lo_slot"],
                a["wall_xi"], a["walls"], a["force"], a["torque"], a["floor_fz"], a["p"], floor_z, floor_vz, kick,
                dt_hist, drift, a["pos_build"], a["err"], a["ext_force"], a["ext_torque"], self.rolling,
                a["displacement"],
            ],
            device=d,
        )  # fmt: skip
        wp.launch(gf.rebuild_test, dim=1, inputs=[a["displacement"], a["p"], a["err"]], device=d)

    def _status(self) -> np.ndarray:
        return self.a["err"].numpy()

    def _rebuild_flagged(self) -> None:
        err = self._status()
        err[REBUILD_DUE] = 0
        self.a["err"].assign(err)
        self.rebuilds += self._rebuild()

    def run(self, nsteps: int) -> int:
        """Advance ``nsteps`` steps (the CPU engine's ``integrate.advance``, step for step). Returns
        0, or the ``codes.ERR_*`` code the step that stopped the run found (its seed and partner in
        the status; :meth:`store` and the CPU engine's check turn it into the CPU engine's message,
        as :func:`run_on_warp` does)."""
        if nsteps <= 0:
            return 0
        a, d = self.a, self.device
        dt = self.dt
        h = 0.5 * dt
        wp.launch(
            gf.kick_drift,
            dim=self.n,
            inputs=[
                a["pos"], a["vel"], a["omega"], a["_vel_pred"], a["_omega_pred"], a["force"], a["torque"],
                a["inv_mass"], a["inv_inertia"], float(self.params[P.GRAVITY]), dt,
            ],
            device=d,
        )  # fmt: skip
        if self._status()[REBUILD_DUE] != 0:
            self._rebuild_flagged()
        tray = self.tray_state
        load = wp.zeros(1, dtype=wp.float64, device=d)
        for s in range(nsteps):
            t = (self.step_count + s + 1) * dt
            if self.dynamic:  # the tray's own kick and drift, and its predicted velocity
                tray[TRAY_V] += tray[TRAY_A] * h
                tray[TRAY_Z] += tray[TRAY_V] * dt
                vw = tray[TRAY_V] + tray[TRAY_A] * h
            else:
                tray[TRAY_Z], tray[TRAY_V], tray[TRAY_A] = self._prescribed(self.params, t)
                vw = tray[TRAY_V]
            more = s < nsteps - 1
            self._sweep(float(tray[TRAY_Z]), float(vw), h, dt, more)
            if self.dynamic:  # the seeds' reaction, summed in index order as on the CPU
                wp.launch(gf.serial_sum, dim=1, inputs=[a["floor_fz"], load], device=d)
                tray[TRAY_A] = self._tray_acceleration(self.params, t, tray[TRAY_Z], vw, float(load.numpy()[0]))
                tray[TRAY_V] += tray[TRAY_A] * h
            err = self._status()
            if err[ERR_CODE] != 0:
                self.step_count += s + 1
                return int(err[ERR_CODE])
            if more and err[REBUILD_DUE] != 0:
                self._rebuild_flagged()
        self.step_count += nsteps
        return 0

    def store(self, engine) -> None:
        """Write the state back into the CPU engine ``engine`` it was made from (arrays, list,
        tray state, step count, rebuild count), as if ``engine`` had made the steps."""
        out = self.to_numpy()
        err = out["err"]
        err[REBUILDS] = engine.err[REBUILDS]
        for k in gf.STATE_ARRAYS:
            setattr(engine, k, np.ascontiguousarray(out[k]))
        for k in ("up_start", "up_j", "lo_start", "lo_slot", "pos_build"):
            setattr(engine, k, np.ascontiguousarray(out[k]))
        engine.tray_state[:] = out["tray_state"]
        engine.step_count = int(out["step_count"])
        engine._list_builds = self.rebuilds - int(engine.err[REBUILDS])
        engine._allocate_scratch(max(engine.capacity, self.capacity))  # sized to the slots, the wall flags remade

    def to_numpy(self) -> dict:
        """The state's arrays (the CPU engine's names), the tray's state, the step count and the
        rebuilds made."""
        out = {k: self.a[k].numpy() for k in gf.STATE_ARRAYS}
        for k in ("up_start", "up_j", "lo_start", "lo_slot", "pos_build"):
            out[k] = self.a[k].numpy()
        out["tray_state"] = self.tray_state.copy()
        out["step_count"] = self.step_count
        out["rebuilds"] = self.rebuilds
        return out


def check_device(device: str) -> str:
    """``device`` if Warp has it (``cpu``, ``cuda:N``), else a :class:`UnsupportedError` naming the
    devices there are."""
    names = [str(d) for d in wp.get_devices()]
    if device not in names:
        raise UnsupportedError(f"--device {device!r}: this machine's Warp devices are {', '.join(names)}")
    return device


def run_on_warp(engine, nsteps: int, device: str = "cpu") -> None:
    """``engine.run(nsteps)`` made by the Warp engine on ``device``: the CPU engine's state goes
    to the device, the steps are made there, and the state comes back into ``engine`` (so what
    reads the engine between calls, samples, checkpoints, ParaView frames, sees it as after
    ``engine.run``: on Warp's CPU device, the same bits)."""
    if nsteps <= 0:
        return
    w = WarpEngine(engine, device)
    status = w.run(nsteps)
    w.store(engine)
    if status != 0:
        engine._check()  # the CPU engine's message for the trouble found (it raises SimulationError)
