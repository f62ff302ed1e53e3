"""The DEM engine: seed state arrays and the driver around the compiled loop.

:class:`Engine` owns every array (structure of arrays, ``(N, 3)`` for
vectors), builds the neighbour list, evaluates the start-up forces and
advances the system with :meth:`Engine.run`. It turns kernel status codes
into :class:`SimulationError` messages that say what to change, and grows
the neighbour-list capacity when a row overflows (never dropping a contact).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from . import params as P
from .forces import ERR_NAN, ERR_OVERLAP, ERR_RUNAWAY, PF_COLUMNS
from .integrate import STATUS_OK, STATUS_OVERFLOW, advance, evaluate_forces, rebuild
from .tray import DynamicTray, SineTray, StaticTray, tray_acceleration

#: Initial neighbour-list row capacity (full list: all partners); on overflow it grows
#: to the row count needed plus CAPACITY_MARGIN. Rows are kept short: every slot costs
#: memory traffic.
INITIAL_CAPACITY = 8
#: Layout of ``pair_f`` in a saved state: 2 = (N, capacity, 6), a seed's stored contact results
#: side by side. States saved before (1, slot-major: (capacity, N, 6)) carry no layout key and
#: are converted on load.
PAIR_F_LAYOUT = 2
CAPACITY_MARGIN = 2


class SimulationError(RuntimeError):
    """Numerical trouble; the message says what to change."""


class Engine:
    """Seeds (spheres) on a tray, advanced by velocity Verlet at a fixed step.

    Parameters are SI: positions [m], velocities [m/s], radii [m], masses
    [kg]; ``params`` is the vector of :func:`vibroseed.engine.params.pack`.
    Moments of inertia are those of solid spheres, ``2/5 m r^2``.
    """

    def __init__(self, pos, vel, radius, mass, params, omega=None, capacity: int = INITIAL_CAPACITY):
        self.pos = np.ascontiguousarray(pos, dtype=np.float64).copy()
        n = self.pos.shape[0]
        self.vel = np.ascontiguousarray(vel, dtype=np.float64).copy()
        self.omega = np.zeros((n, 3)) if omega is None else np.array(omega, dtype=np.float64)
        self.radius = np.ascontiguousarray(radius, dtype=np.float64).copy()
        self.mass = np.ascontiguousarray(mass, dtype=np.float64).copy()
        if self.pos.shape != (n, 3) or self.vel.shape != (n, 3) or self.radius.shape != (n,):
            raise ValueError("pos and vel must be (N, 3), radius and mass (N,)")
        if np.any(self.radius <= 0) or np.any(self.mass <= 0):
            raise ValueError("radii and masses must be > 0")
        self.inv_mass = 1.0 / self.mass
        self.inv_inertia = 1.0 / (0.4 * self.mass * self.radius**2)
        self.params = np.asarray(params, dtype=np.float64).copy()
        self.force = np.zeros((n, 3))
        self._vel_pred = np.zeros((n, 3))
        self._omega_pred = np.zeros((n, 3))
        self.torque = np.zeros((n, 3))
        self.floor_fz = np.zeros(n)
        self.wall_xi = np.zeros((P.N_WALLS, n, 3))  # wall-major: the floor's springs are one stream
        self.pos_build = self.pos.copy()
        self.err = np.zeros(6, dtype=np.int64)
        #: tray height [m], velocity [m/s], acceleration [m/s^2] at the current step
        self.tray_state = np.zeros(3)
        self._init_suction()
        self.step_count = 0
        self._list_builds = 0
        self._allocate_list(capacity, keep=False)
        self._rebuild()
        evaluate_forces(self._seeds, self._nl, self.params, self.time, self.tray_state, self._sx, self.err,
                        numba.get_num_threads())
        self._check()

    # -- full state, for checkpoints ---------------------------------------
    #: arrays that make up the state (scratch arrays are rebuilt on load)
    STATE_ARRAYS = ("pos", "vel", "omega", "_vel_pred", "_omega_pred", "radius", "mass", "params", "force",
                    "torque", "floor_fz", "wall_xi", "pos_build", "err", "tray_state", "suction_params", "holes",
                    "ext_force", "ext_torque", "plate_xi", "nbr", "nnbr", "nup", "mirror", "pair_xi", "pair_f",
                    "pair_on")

    def state(self) -> dict:
        """Everything the next step depends on, as arrays and ints: positions, velocities,
        the predicted velocities, forces, every contact spring and flag, the neighbour list
        as it stands (a pending rebuild included), tray and suction state, the step count.
        :meth:`from_state` of it continues bit for bit as this engine would."""
        st = {k: getattr(self, k).copy() for k in self.STATE_ARRAYS}
        for q, a in enumerate(self._grid):
            st[f"grid{q}"] = a.copy()
        st["pair_f_layout"] = PAIR_F_LAYOUT
        st["step_count"] = int(self.step_count)
        st["list_builds"] = int(self._list_builds)
        return st

    @classmethod
    def from_state(cls, st: dict) -> "Engine":
        """An engine in the state ``st`` of :meth:`state` (no rebuild, no force evaluation)."""
        eng = cls.__new__(cls)
        for k in cls.STATE_ARRAYS:
            setattr(eng, k, np.ascontiguousarray(st[k]).copy())
        eng.inv_mass = 1.0 / eng.mass
        eng.inv_inertia = 1.0 / (0.4 * eng.mass * eng.radius**2)
        eng._grid = tuple(np.ascontiguousarray(st[f"grid{q}"]).copy() for q in range(4))
        eng._pack_suction()
        if int(st.get("pair_f_layout", 1)) != PAIR_F_LAYOUT:
            eng.pair_f = np.ascontiguousarray(eng.pair_f.transpose(1, 0, 2))
        eng.step_count = int(st["step_count"])
        eng._list_builds = int(st["list_builds"])
        eng._allocate_scratch()
        return eng

    # -- the arrays as the kernels take them (integrate's module docstring) --
    @property
    def _seeds(self) -> tuple:
        return (self.pos, self.vel, self.omega, self._vel_pred, self._omega_pred, self.radius, self.inv_mass,
                self.inv_inertia, self.force, self.torque, self.floor_fz, self.wall_xi)

    @property
    def _nl(self) -> tuple:
        return (self.nbr, self.nnbr, self.nup, self.mirror, self.pair_on, self.pair_xi, self.pair_f, self.pos_build,
                self._nbr_new, self._nnbr_new, self._xi_new, self._on_new, self._scratch)

    # -- properties ---------------------------------------------------------
    @property
    def n(self) -> int:
        return self.pos.shape[0]

    @property
    def dt(self) -> float:
        return float(self.params[P.DT])

    @property
    def time(self) -> float:
        """Time [s] of the current state, counted from the last :meth:`set_tray`."""
        return self.step_count * self.dt

    @property
    def rebuilds(self) -> int:
        """Neighbour-list builds so far (start-up, growth and during stepping)."""
        return self._list_builds + int(self.err[5])

    @property
    def capacity(self) -> int:
        return self.nbr.shape[1]

    @property
    def tray(self):
        mode = int(self.params[P.TRAY_MODE])
        f = self.params[P.TRAY_OMEGA] / (2 * math.pi)
        if mode == P.TRAY_SINE:
            return SineTray(self.params[P.TRAY_AMP], f)
        if mode == P.TRAY_DYNAMIC:
            return DynamicTray(self.params[P.TRAY_AMP], f, self.params[P.TRAY_MASS],
                               self.params[P.TRAY_K], self.params[P.TRAY_C])
        return StaticTray()

    @property
    def tray_z(self) -> float:
        """The floor's height [m] now (prescribed or dynamic)."""
        return float(self.tray_state[0])

    def set_tray(self, tray) -> None:
        """Switch the tray motion and restart the clock at t = 0.

        A :class:`DynamicTray` starts in the empty tray's steady state at
        t = 0 (``z = 0``, ``v = A omega``) and takes the seeds' current load.
        """
        self.params[P.TRAY_MODE] = tray.mode
        self.params[P.TRAY_AMP] = tray.amplitude
        self.params[P.TRAY_OMEGA] = tray.omega
        self.step_count = 0
        if tray.mode == P.TRAY_DYNAMIC:
            self.params[P.TRAY_MASS] = tray.mass
            self.params[P.TRAY_K] = tray.stiffness
            self.params[P.TRAY_C] = tray.damping
            self.params[P.TRAY_FORCE] = tray.drive_force
            self.params[P.TRAY_PHASE] = tray.drive_phase
            self.tray_state[0] = 0.0
            self.tray_state[1] = tray.amplitude * tray.omega
            self.tray_state[2] = tray_acceleration(self.params, 0.0, 0.0, self.tray_state[1],
                                                   float(np.sum(self.floor_fz)))
        else:
            z, v = tray.position(0.0), tray.velocity(0.0)
            self.tray_state[:] = (float(z), float(v), -tray.omega**2 * float(z))

    def memory_bytes(self) -> int:
        """Bytes held by the engine's arrays: the state, the neighbour list and the scratch."""
        arrays = {}
        for v in vars(self).values():
            for a in (v if isinstance(v, tuple) else (v,)):
                if isinstance(a, np.ndarray):
                    arrays[id(a)] = a.nbytes  # each array once (the kernels' tuples repeat them)
        return sum(arrays.values())

    def kinetic_energy(self) -> np.ndarray:
        """Translational plus rotational kinetic energy of each seed [J]."""
        inertia = 0.4 * self.mass * self.radius**2
        return 0.5 * self.mass * np.einsum("ij,ij->i", self.vel, self.vel) + 0.5 * inertia * np.einsum(
            "ij,ij->i", self.omega, self.omega
        )

    def contact_pairs(self) -> list[tuple[int, int]]:
        """Seed pairs ``i < j`` in contact now (overlap > 0), from the neighbour list."""
        out = []
        lx, ly, periodic = self.params[P.LX], self.params[P.LY], self.params[P.PERIODIC] > 0
        for i in range(self.n):
            for j in self.nbr[i, : self.nnbr[i]]:
                if j <= i:
                    continue
                d = self.pos[i] - self.pos[j]
                if periodic:
                    d[0] -= lx * np.round(d[0] / lx)
                    d[1] -= ly * np.round(d[1] / ly)
                if np.dot(d, d) < (self.radius[i] + self.radius[j]) ** 2:
                    out.append((i, int(j)))
        return out

    # -- stepping -----------------------------------------------------------
    def run(self, nsteps: int) -> None:
        """Advance ``nsteps`` steps (compiled loop; Python only between chunks)."""
        left = int(nsteps)
        drifted = False
        while left > 0:
            done, status, drifted = advance(self._seeds, self._nl, self.params, self.step_count, left,
                                            self.tray_state, self._sx, self.err, drifted,
                                            numba.get_num_threads())
            self.step_count += done
            left -= done
            self._handle(status)

    def run_logging_tray_contacts(self, nsteps: int, seed: int = 0) -> np.ndarray:
        """Advance ``nsteps`` steps and return seed ``seed``'s contacts with the tray.

        One row per completed contact (columns :mod:`vibroseed.engine.events`
        ``EV_*``: start and end step, seed and tray velocity before and after);
        a contact still under way at the end is not returned. Steps one at a
        time in compiled code, so every contact is caught, however short.
        """
        from .events import EV_COLUMNS, EV_END, tray_contact_events

        if not 0 <= seed < self.n:
            raise ValueError(f"seed {seed}: must be in [0, {self.n})")
        log = np.full((64, EV_COLUMNS), np.nan)
        nlog = 0
        left = int(nsteps)
        while left > 0:
            done, nlog, status = tray_contact_events(seed, log, self._seeds, self._nl, self.params,
                                                     self.step_count, left, nlog, self.tray_state, self._sx,
                                                     self.err, numba.get_num_threads())
            self.step_count += done
            left -= done
            if nlog == log.shape[0]:
                log = np.vstack([log, np.full_like(log, np.nan)])
            self._handle(status)
        complete = log[:nlog]
        return complete[complete[:, EV_END] >= 0]

    def _handle(self, status: int) -> None:
        """Act on an ``advance`` status: grow the list on overflow, raise on trouble."""
        if status == STATUS_OVERFLOW:
            self._allocate_list(int(self.err[4]) + CAPACITY_MARGIN, keep=True)
            self._rebuild()
        elif status != STATUS_OK:
            self._check()

    # -- suction plate ------------------------------------------------------
    def _init_suction(self) -> None:
        from .suction import H_COLUMNS, MAX_ACTIVE, S_SIZE

        n = self.n
        self.suction_params = np.zeros(S_SIZE)
        self.holes = np.zeros((MAX_ACTIVE, H_COLUMNS))
        self.ext_force = np.zeros((n, 3))
        self.ext_torque = np.zeros((n, 3))
        self.plate_xi = np.zeros((n, 3))
        self._grid = (np.zeros(2), np.zeros(2), np.zeros((2, 2)), np.zeros((2, 2)))
        self._pack_suction()

    def _pack_suction(self) -> None:
        self._sx = (self.suction_params, self.holes, *self._grid, self.ext_force, self.ext_torque, self.plate_xi)

    def set_suction(self, params: np.ndarray, grid=None) -> None:
        """Install a suction plate (parameter vector of :func:`vibroseed.suction.pack`) and
        optionally a gridded air field ``(axial, radial, u_axial, u_radial)``; the suction
        forces are evaluated from the next step on."""
        self.suction_params[:] = params
        if grid is not None:
            self._grid = tuple(np.ascontiguousarray(a, dtype=np.float64) for a in grid)
        self._pack_suction()

    def relocate(self, seeds, positions) -> None:
        """Move seeds (e.g. back into the hopper) at rest, forgetting their wall and plate
        contacts, and rebuild the neighbour list (their seed contacts start afresh)."""
        seeds = np.asarray(seeds, dtype=np.int64)
        if len(seeds) == 0:
            return
        self.pos[seeds] = positions
        self.vel[seeds] = 0.0
        self.omega[seeds] = 0.0
        self._vel_pred[seeds] = 0.0
        self._omega_pred[seeds] = 0.0
        self.force[seeds] = 0.0
        self.torque[seeds] = 0.0
        self.wall_xi[:, seeds] = 0.0
        self.plate_xi[seeds] = 0.0
        self.ext_force[seeds] = 0.0
        self.ext_torque[seeds] = 0.0
        # their seed contacts end on both sides (the slots that point at them, too)
        live = np.arange(self.capacity)[None, :] < self.nnbr[:, None]
        self.pair_on[seeds] = 0
        self.pair_on[live & np.isin(self.nbr, seeds)] = 0
        self._rebuild()

    def _allocate_list(self, capacity: int, keep: bool) -> None:
        n = self.n
        nbr = np.zeros((n, capacity), dtype=np.int32)
        nnbr = np.zeros(n, dtype=np.int32)
        nup = np.zeros(n, dtype=np.int32)
        mirror = np.zeros((n, capacity), dtype=np.int32)
        xi = np.zeros((n, capacity, 3))
        pf = np.zeros((n, capacity, PF_COLUMNS))
        on = np.zeros((n, capacity), dtype=np.uint8)
        if keep:
            old = self.nbr.shape[1]
            nbr[:, :old] = self.nbr
            nnbr[:] = self.nnbr
            nup[:] = self.nup
            mirror[:, :old] = self.mirror
            xi[:, :old] = self.pair_xi
            pf[:, :old] = self.pair_f
            on[:, :old] = self.pair_on
        self.nbr, self.nnbr, self.nup, self.mirror = nbr, nnbr, nup, mirror
        self.pair_xi, self.pair_f, self.pair_on = xi, pf, on
        self._allocate_scratch()

    def _allocate_scratch(self) -> None:
        """The rebuild's scratch rows, shaped like the list, and one integer per seed (deferred seeds, row counts)."""
        self._on_new = np.zeros_like(self.pair_on)
        self._nbr_new = np.zeros_like(self.nbr)
        self._nnbr_new = np.zeros_like(self.nnbr)
        self._xi_new = np.zeros_like(self.pair_xi)
        self._scratch = np.zeros(self.n, dtype=np.int64)

    def _rebuild(self) -> None:
        while True:
            most = rebuild(self.pos, self.radius, self.params, self._nl)
            self._list_builds += 1
            self.err[3] = 0  # the list is fresh
            if most <= self.capacity:
                return
            self._allocate_list(most + CAPACITY_MARGIN, keep=True)

    def _check(self) -> None:
        code, i, j = int(self.err[0]), int(self.err[1]), int(self.err[2])
        if code == 0:
            return
        self.err[:4] = 0
        t = self.time
        if code == ERR_OVERLAP:
            walls = {0: "the floor", 1: "the wall x = 0", 2: "the wall x = length", 3: "the wall y = 0",
                     4: "the wall y = width", 6: "the suction plate"}
            who = f"seeds {i} and {j}" if j >= 0 else f"seed {i} and {walls.get(-1 - j, f'wall {-1 - j}')}"
            raise SimulationError(
                f"t = {t:.6g} s: the overlap of {who} exceeds run.max_overlap = "
                f"{self.params[P.MAX_OVERLAP]} x radius. The contacts are too soft for the impact "
                "speeds or the step too large: increase kn, reduce run.timestep, or reduce the "
                "vibration amplitude."
            )
        if code == ERR_NAN:
            raise SimulationError(
                f"t = {t:.6g} s: seed {i} has a non-finite position or velocity (NaN/inf). The "
                f"step dt = {self.dt:g} s is probably unstable for these contacts: reduce "
                "run.timestep (see 'vibroseed contact')."
            )
        if code == ERR_RUNAWAY:
            raise SimulationError(
                f"t = {t:.6g} s: seed {i} would move more than half the neighbour skin "
                f"({0.5 * self.params[P.SKIN]:.3g} m) in one step; its speed is runaway. Reduce "
                "run.timestep or increase run.skin."
            )
        raise SimulationError(f"engine stopped with unknown code {code}")
