"""The DEM engine: seed state arrays and the driver around the compiled loop.

:class:`Engine` owns every array (structure of arrays, ``(N, 3)`` for
vectors), builds the neighbour list, evaluates the start-up forces and
advances the system with :meth:`Engine.run`. It turns kernel status codes
into :class:`SimulationError` messages that say what to change, and grows
the neighbour-list capacity when a row overflows (never dropping a contact).
"""

from __future__ import annotations

import numba
import numpy as np

from . import params as P
from .arrays import NeighbourList, SeedArrays
from .codes import (
    ERR_CODE,
    ERR_ESCAPED,
    ERR_MESH,
    ERR_NAN,
    ERR_OVERLAP,
    ERR_PARTNER,
    ERR_RUNAWAY,
    ERR_SEED,
    ERR_SIZE,
    N_WALLS,
    REBUILD_DUE,
    REBUILDS,
    WALL_NAMES,
    WALL_PLATE,
    wall_of_partner,
)
from .external import ExternalProvider, NoExternal, provider_from_state, tray_force_of
from .forces import BOX_SIZE, WALLS
from .integrate import STATUS_OK, STATUS_OVERFLOW, advance, evaluate_forces, rebuild
from .neighbors import (
    C_COLUMNS,
    C_COLUMNS_ROLLING,
    C_XI,
    XI_COLUMNS,
    XI_COLUMNS_ROLLING,
    fill_lower_rows,
    record_layout,
)
from .space import minimum_image_array, sphere_inertia
from .tray import TRAY_A, TRAY_MOTIONS, TRAY_STATE_SIZE, TRAY_V, TRAY_Z
from .walls import WALL_LAW, PlaneWall, tray_walls, wall_table

#: Initial row capacity of a build's scratch rows (a seed's partners j > i, found by the
#: cell search before packing); on overflow it grows to the longest row plus CAPACITY_MARGIN.
INITIAL_CAPACITY = 8
CAPACITY_MARGIN = 2
#: Initial slots of the packed list per seed (pairs j > i: about 4 in the paper's bed);
#: on overflow the slots grow to SLOT_MARGIN times the pairs found.
INITIAL_SLOTS_PER_SEED = 6
SLOT_MARGIN = 1.25
#: Layout of the neighbour list in a saved state: 3 = packed rows (``up_start``, ``up_j``,
#: ``slot_on``, ``contact``, ``lo_start``, ``lo_slot``). States saved before (fixed-capacity
#: full rows ``nbr``, ``mirror``, ``pair_on``, ``pair_xi``) carry no layout key and are
#: converted on load.
LIST_LAYOUT = 3


class SimulationError(RuntimeError):
    """Numerical trouble; the message says what to change."""


class Engine:
    """Seeds (spheres) on a tray, advanced by velocity Verlet at a fixed step.

    Parameters are SI: positions [m], velocities [m/s], radii [m], masses
    [kg]; ``params`` is the vector of :func:`vibroseed.engine.params.pack`.
    Moments of inertia are those of solid spheres, ``2/5 m r^2``.
    """

    def __init__(
        self,
        pos,
        vel,
        radius,
        mass,
        params,
        omega=None,
        capacity: int = INITIAL_CAPACITY,
        slots_per_seed: float = INITIAL_SLOTS_PER_SEED,
    ):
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
        self.inv_inertia = 1.0 / sphere_inertia(self.mass, self.radius)
        self.params = np.asarray(params, dtype=np.float64).copy()
        self.force = np.zeros((n, 3))
        self._vel_pred = np.zeros((n, 3))
        self._omega_pred = np.zeros((n, 3))
        self.torque = np.zeros((n, 3))
        self.floor_fz = np.zeros(n)
        #: the walls (:mod:`vibroseed.engine.walls`): the tray's box unless :meth:`set_walls` says otherwise
        self.walls = wall_table(tray_walls(self.params[P.LX], self.params[P.LY], self.params[P.PERIODIC] > 0.0))
        self.wall_names = [WALL_NAMES[w] for w in range(len(self.walls))]  # how messages call them
        # wall-major: the floor's springs are one stream (with rolling resistance, the rolling spring too)
        self.wall_xi = np.zeros((N_WALLS, n, self._spring_columns))
        self.pos_build = self.pos.copy()
        self.err = np.zeros(ERR_SIZE, dtype=np.int64)
        #: tray height [m], velocity [m/s], acceleration [m/s^2] at the current step
        self.tray_state = np.zeros(TRAY_STATE_SIZE)
        self._no_external = NoExternal(np.zeros((0, 3)), np.zeros((0, 3)))
        self.external: ExternalProvider | None = None
        self.step_count = 0
        self._list_builds = 0
        self._allocate_list(capacity, max(1, int(slots_per_seed * n)), keep=False)
        self._rebuild()
        evaluate_forces(
            self._seeds,
            self._nl,
            self.params,
            self.walls,
            self.time,
            self.tray_state,
            self._ext,
            self.err,
            numba.get_num_threads(),
        )
        self._check()

    # -- full state, for checkpoints ---------------------------------------
    #: arrays that make up the state (scratch arrays are rebuilt on load)
    STATE_ARRAYS = (
        "pos",
        "vel",
        "omega",
        "_vel_pred",
        "_omega_pred",
        "radius",
        "mass",
        "params",
        "force",
        "torque",
        "floor_fz",
        "wall_xi",
        "pos_build",
        "err",
        "tray_state",
        "walls",
        "up_start",
        "up_j",
        "slot_on",
        "contact",
        "lo_start",
        "lo_slot",
    )

    def state(self) -> dict:
        """Everything the next step depends on, as arrays and ints: positions, velocities,
        the predicted velocities, forces, every contact spring and flag, the neighbour list
        as it stands (a pending rebuild included), tray state, any external force provider's
        arrays (:mod:`vibroseed.engine.external`), the step count.
        :meth:`from_state` of it continues bit for bit as this engine would."""
        st = {k: getattr(self, k).copy() for k in self.STATE_ARRAYS}
        st["external"] = self.external.name if self.external is not None else ""
        st["wall_names"] = "\n".join(self.wall_names)
        if self.external is not None:
            st.update(self.external.state())
        st["list_layout"] = LIST_LAYOUT
        st["params_layout"] = P.LAYOUT
        st["row_capacity"] = int(self.capacity)
        st["step_count"] = int(self.step_count)
        st["list_builds"] = int(self._list_builds)
        return st

    @classmethod
    def from_state(cls, st: dict) -> Engine:
        """An engine in the state ``st`` of :meth:`state` (no rebuild, no force evaluation)."""
        eng = cls.__new__(cls)
        if "list_layout" not in st:
            st = _packed_list_state(st)
        st = _current_params_state(st)
        if "walls" not in st:  # saved before the wall table (vibroseed 0.2): the tray's box
            p = st["params"]
            st = {**st, "walls": wall_table(tray_walls(p[P.LX], p[P.LY], p[P.PERIODIC] > 0.0))}
        for k in cls.STATE_ARRAYS:
            setattr(eng, k, np.ascontiguousarray(st[k]).copy())
        eng.inv_mass = 1.0 / eng.mass
        eng.inv_inertia = 1.0 / sphere_inertia(eng.mass, eng.radius)
        eng._no_external = NoExternal(np.zeros((0, 3)), np.zeros((0, 3)))
        eng.external = provider_from_state(st)
        names = str(st.get("wall_names", ""))
        eng.wall_names = names.split("\n") if names else [WALL_NAMES[w] for w in range(len(eng.walls))]
        eng.step_count = int(st["step_count"])
        eng._list_builds = int(st["list_builds"])
        eng._allocate_scratch(int(st["row_capacity"]))
        return eng

    # -- the arrays as the kernels take them (integrate's module docstring) --
    @property
    def _seeds(self) -> SeedArrays:
        return SeedArrays(
            self.pos,
            self.vel,
            self.omega,
            self._vel_pred,
            self._omega_pred,
            self.radius,
            self.inv_mass,
            self.inv_inertia,
            self.force,
            self.torque,
            self.floor_fz,
            self.wall_xi,
        )

    @property
    def _nl(self) -> NeighbourList:
        return NeighbourList(
            self.up_start,
            self.up_j,
            self.slot_on,
            self.contact,
            self.lo_start,
            self.lo_slot,
            self.pos_build,
            self._nbr_new,
            self._nup_new,
            self._start_new,
            self._j_new,
            self._on_new,
            self._xi_new,
            self._scratch,
            self._boxes,
            self._flags,
            record_layout(self.rolling),
        )

    # -- properties ---------------------------------------------------------
    @property
    def rolling(self) -> bool:
        """Whether some contact law has rolling resistance: the contact records and wall springs
        then carry rolling springs and torques (:mod:`vibroseed.engine.neighbors`)."""
        return P.has_rolling(self.params)

    @property
    def _spring_columns(self) -> int:
        return XI_COLUMNS_ROLLING if self.rolling else XI_COLUMNS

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
        return self._list_builds + int(self.err[REBUILDS])

    @property
    def capacity(self) -> int:
        """Row capacity of a build (the most partners j > i one seed may have)."""
        return self._nbr_new.shape[1] - 1  # (the last column is the build's spare)

    @property
    def slot_capacity(self) -> int:
        """Pairs the packed list can hold."""
        return self.up_j.shape[0]

    @property
    def pairs(self) -> int:
        """Pairs in the neighbour list (within the skin at its build)."""
        return int(self.up_start[-1])

    def _pair_owners(self) -> np.ndarray:
        """The lower-numbered seed of each listed pair, slot by slot."""
        return np.repeat(np.arange(self.n), np.diff(self.up_start))

    @property
    def tray(self):
        return TRAY_MOTIONS[int(self.params[P.TRAY_MODE])].from_params(self.params)

    @property
    def tray_z(self) -> float:
        """The floor's height [m] now (prescribed or dynamic)."""
        return float(self.tray_state[TRAY_Z])

    @property
    def tray_velocity(self) -> float:
        """The floor's velocity [m/s] now (prescribed or dynamic)."""
        return float(self.tray_state[TRAY_V])

    @property
    def tray_acceleration(self) -> float:
        """The floor's acceleration [m/s^2] now (prescribed or dynamic)."""
        return float(self.tray_state[TRAY_A])

    def set_tray(self, tray) -> None:
        """Switch the tray motion and restart the clock at t = 0.

        A :class:`DynamicTray` starts in the empty tray's steady state at
        t = 0 (``z = 0``, ``v = A omega``) and takes the seeds' current load.
        """
        tray.pack(self.params)
        load = float(np.sum(self.floor_fz))
        if self.external is not None:  # a provider may not work with every tray
            self.external.check_engine(self)
            load += tray_force_of(self.external.arrays)  # the seeds on meshes carried by the tray
        self.step_count = 0
        self.tray_state[[TRAY_Z, TRAY_V, TRAY_A]] = tray.initial_state(self.params, load)

    def memory_bytes(self) -> int:
        """Bytes held by the engine's arrays: the state, the neighbour list and the scratch."""
        arrays = {}
        for v in vars(self).values():
            for a in v if isinstance(v, tuple) else (v,):
                if isinstance(a, np.ndarray):
                    arrays[id(a)] = a.nbytes  # each array once (the kernels' tuples repeat them)
        return sum(arrays.values())

    def kinetic_energy(self) -> np.ndarray:
        """Translational plus rotational kinetic energy of each seed [J]."""
        inertia = sphere_inertia(self.mass, self.radius)
        return 0.5 * self.mass * np.einsum("ij,ij->i", self.vel, self.vel) + 0.5 * inertia * np.einsum(
            "ij,ij->i", self.omega, self.omega
        )

    def contact_pairs(self) -> list[tuple[int, int]]:
        """Seed pairs ``i < j`` in contact now (overlap > 0), from the neighbour list."""
        lx, ly, periodic = self.params[P.LX], self.params[P.LY], self.params[P.PERIODIC] > 0
        i = self._pair_owners()
        j = self.up_j[: self.pairs].astype(np.int64)
        d = self.pos[i] - self.pos[j]
        if periodic:
            minimum_image_array(d, lx, ly)
        touch = np.einsum("ij,ij->i", d, d) < (self.radius[i] + self.radius[j]) ** 2
        return [(int(a), int(b)) for a, b in zip(i[touch], j[touch])]

    # -- stepping -----------------------------------------------------------
    def run(self, nsteps: int) -> None:
        """Advance ``nsteps`` steps (compiled loop; Python only between chunks)."""
        left = int(nsteps)
        drifted = False
        while left > 0:
            done, status, drifted = advance(
                self._seeds,
                self._nl,
                self.params,
                self.walls,
                self.step_count,
                left,
                self.tray_state,
                self._ext,
                self.err,
                drifted,
                numba.get_num_threads(),
            )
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
            done, nlog, status = tray_contact_events(
                seed,
                log,
                self._seeds,
                self._nl,
                self.params,
                self.walls,
                self.step_count,
                left,
                nlog,
                self.tray_state,
                self._ext,
                self.err,
                numba.get_num_threads(),
            )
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
            self._rebuild()  # grows the arrays as the build needs
        elif status != STATUS_OK:
            self._check()

    # -- walls (:mod:`vibroseed.engine.walls`) --------------------------------
    def set_walls(self, walls: list[PlaneWall]) -> None:
        """Replace the walls (the tray's box: :func:`~vibroseed.engine.walls.tray_walls`); every
        seed's wall contacts start afresh, from the next step on."""
        self.walls = wall_table(walls)
        self.wall_names = [w.name for w in walls]
        self.wall_xi = np.zeros((max(N_WALLS, len(walls)), self.n, self._spring_columns))
        self._flags[WALLS] = 0

    # -- external forces (:mod:`vibroseed.engine.external`) ----------------
    @property
    def _ext(self):
        """The installed provider's arrays, or :class:`NoExternal`."""
        return self.external.arrays if self.external is not None else self._no_external

    @property
    def ext_force(self) -> np.ndarray:
        """``(N, 3)`` external force on each seed [N] at the last step (zero without a provider)."""
        return self.external.arrays.ext_force if self.external is not None else np.zeros((self.n, 3))

    @property
    def ext_torque(self) -> np.ndarray:
        """``(N, 3)`` external torque on each seed [N m] at the last step (zero without a provider)."""
        return self.external.arrays.ext_torque if self.external is not None else np.zeros((self.n, 3))

    def set_external(self, provider: ExternalProvider | None) -> None:
        """Install an external force provider (or remove it with None); its forces are
        evaluated from the next step on."""
        if provider is not None and provider.arrays.ext_force.shape != (self.n, 3):
            raise ValueError(
                f"{provider.name}: made for {len(provider.arrays.ext_force)} seeds, the engine has {self.n}"
            )
        if provider is not None:
            provider.check_engine(self)
        self.external = provider

    @property
    def external_description(self):
        """What files and figures draw of the installed provider (the suction plate's
        description), or None."""
        return self.external.description if self.external is not None else None

    def relocate(self, seeds, positions) -> None:
        """Move seeds (e.g. back into the hopper) at rest, forgetting their wall contacts and
        anything an external provider holds of them, and rebuild the neighbour list (their seed
        contacts start afresh)."""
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
        self.wall_xi[:, seeds] = 0.0  # (their wall bits may stay set: a set bit only allows a spring)
        if self.external is not None:
            self.external.forget(seeds)
        # their seed contacts end on both sides (the slots that point at them, too)
        m = self.pairs
        self.slot_on[:m][np.isin(self._pair_owners(), seeds) | np.isin(self.up_j[:m], seeds)] = 0
        self._rebuild()

    def _allocate_list(self, capacity: int, slots: int, keep: bool) -> None:
        """The packed list with room for ``slots`` pairs (kept: the current pairs copied over),
        and a build's scratch with rows of ``capacity``."""
        n = self.n
        up_j = np.zeros(slots, dtype=np.int32)
        slot_on = np.zeros(slots, dtype=np.uint8)
        contact = np.zeros((slots, C_COLUMNS_ROLLING if self.rolling else C_COLUMNS))
        lo_slot = np.zeros(slots, dtype=np.int32)
        if keep:
            m = self.pairs
            up_j[:m] = self.up_j[:m]
            slot_on[:m] = self.slot_on[:m]
            contact[:m] = self.contact[:m]
            lo_slot[:m] = self.lo_slot[:m]
        else:
            self.up_start = np.zeros(n + 1, dtype=np.int64)
            self.lo_start = np.zeros(n + 1, dtype=np.int64)
        self.up_j, self.slot_on, self.contact, self.lo_slot = up_j, slot_on, contact, lo_slot
        self._allocate_scratch(capacity)

    def _allocate_scratch(self, capacity: int) -> None:
        """A build's scratch: rows of ``capacity`` partners, the packed rows being assembled
        (as many slots as the list), and one integer per seed (deferred seeds, row counts)."""
        n, slots = self.n, self.slot_capacity
        self._nbr_new = np.zeros((n, capacity + 1), dtype=np.int32)  # and a spare column for the branch-free scan
        self._nup_new = np.zeros(n, dtype=np.int32)
        self._start_new = np.zeros(n + 1, dtype=np.int64)
        self._j_new = np.zeros(slots, dtype=np.int32)
        self._on_new = np.zeros(slots, dtype=np.uint8)
        self._xi_new = np.zeros((slots, self._spring_columns))
        self._scratch = np.zeros(n, dtype=np.int64)
        self._boxes = np.zeros((2 * numba.config.NUMBA_NUM_THREADS, BOX_SIZE))  # the sweep's displacement boxes
        # the sweep's flags (forces.LOWER, forces.WALLS): a seed's lower row has a contact (all clear
        # between sweeps); the walls whose springs may be set (clear only where they are zero)
        self._flags = np.zeros((2, n), dtype=np.uint8)
        self._flags[WALLS] = _wall_bits(self.wall_xi)

    def _rebuild(self) -> None:
        """Build the list, growing the rows or the slots until the build fits."""
        while True:
            most, total = rebuild(self.pos, self.radius, self.params, self._nl)
            self._list_builds += 1
            self.err[REBUILD_DUE] = 0  # the list is fresh
            if most > self.capacity:
                self._allocate_scratch(most + CAPACITY_MARGIN)
            elif total > self.slot_capacity:
                self._allocate_list(self.capacity, int(SLOT_MARGIN * total) + 16, keep=True)
            else:
                return

    def _check(self) -> None:
        code, i, j = int(self.err[ERR_CODE]), int(self.err[ERR_SEED]), int(self.err[ERR_PARTNER])
        if code == 0:
            return
        self.err[[ERR_CODE, ERR_SEED, ERR_PARTNER, REBUILD_DUE]] = 0
        t = self.time
        if code == ERR_OVERLAP:
            wall = wall_of_partner(j)
            names = dict(enumerate(self.wall_names)) | {WALL_PLATE: WALL_NAMES[WALL_PLATE]}
            who = f"seeds {i} and {j}" if j >= 0 else f"seed {i} and {names.get(wall, f'wall {wall}')}"
            seeds = (i, j) if j >= 0 else (i,)
            reason = self.external.explain_overlap(self, seeds) if self.external is not None else None
            if reason is not None:
                raise SimulationError(
                    f"t = {t:.6g} s: the overlap of {who} exceeds run.max_overlap = "
                    f"{self.params[P.MAX_OVERLAP]} x radius. {reason}."
                )
            raise SimulationError(
                f"t = {t:.6g} s: the overlap of {who} exceeds run.max_overlap = "
                f"{self.params[P.MAX_OVERLAP]} x radius. The contacts are too soft for the impact "
                "speeds or loads, or the step too large: increase kn (Hertz-Mindlin: the materials' "
                "young_modulus or shear_modulus), reduce run.timestep, reduce the vibration amplitude, "
                "or allow a larger run.max_overlap."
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
        if code == ERR_MESH:
            raise SimulationError(
                f"t = {t:.6g} s: seed {i} touches more mesh features at once than the mesh kernel holds "
                "(engine.mesh_walls.MAX_CANDIDATES after merging, MAX_MESH_CONTACTS contacts): the mesh is cut "
                "much finer than a seed near it; coarsen or remesh it there"
            )
        if code == ERR_ESCAPED:
            raise SimulationError(
                f"t = {t:.6g} s: seed {i} fell through the mesh tray (it is below the tray's lowest point): the "
                "mesh has a hole, or the seed passed through it; close the mesh (meshes.NAME.closed = true lists "
                "its open edges), or reduce run.timestep"
            )
        raise SimulationError(f"engine stopped with unknown code {code}")


class StateLayoutError(ValueError):
    """A saved state this engine cannot read; the message says which layout and what to do."""


def _current_params_state(st: dict) -> dict:
    """A state whose parameter vector has an older layout (``params_layout`` absent: layout 1)
    in the current one; a layout this engine does not know is refused."""
    layout = int(st.get("params_layout", 1))
    if layout == P.LAYOUT:
        return st
    if layout not in P.READABLE_LAYOUTS:
        raise StateLayoutError(
            f"the saved engine state has parameter layout {layout}; this engine reads layouts "
            f"{', '.join(map(str, P.READABLE_LAYOUTS))} (a newer vibroseed wrote it): continue it with that "
            "version, or start the run again without --resume"
        )
    st = dict(st)
    if layout == 1:
        st["params"] = P.from_layout_1(st["params"])
    else:
        st["params"] = P.from_layout_2(st["params"])
        if "walls" in st:  # their laws' starts, moved with the longer blocks
            walls = np.array(st["walls"], dtype=np.float64)
            walls[:, WALL_LAW] = [P.law_start_from_layout_2(int(start)) for start in walls[:, WALL_LAW]]
            st["walls"] = walls
    st["params_layout"] = P.LAYOUT
    return st


def _packed_list_state(st: dict) -> dict:
    """A state saved with the fixed-capacity full rows (before ``list_layout`` 3) in the packed
    layout: each row's upper part (partners j > i, in row order) becomes its packed row, with
    the pair's contact flag and spring; the lower rows are transposed anew, as a build does, so
    the sums run in the same order and the run continues bit for bit."""
    st = dict(st)
    nbr, nup, on, xi = st.pop("nbr"), st.pop("nup"), st.pop("pair_on"), st.pop("pair_xi")
    for k in ("nnbr", "mirror", "pair_f", "pair_f_layout"):
        st.pop(k, None)
    n, cap = nbr.shape
    upper = np.arange(cap)[None, :] < nup[:, None]  # row-major order: row by row, in row order
    up_start = np.zeros(n + 1, dtype=np.int64)
    up_start[1:] = np.cumsum(nup)
    m = int(up_start[-1])
    slots = max(1, int(SLOT_MARGIN * m) + 16)
    st["up_start"] = up_start
    st["up_j"] = np.zeros(slots, dtype=np.int32)
    st["up_j"][:m] = nbr[upper]
    st["slot_on"] = np.zeros(slots, dtype=np.uint8)
    st["slot_on"][:m] = on[upper]
    st["contact"] = np.zeros((slots, C_COLUMNS))
    st["contact"][:m, C_XI : C_XI + 3] = xi[upper]
    st["lo_start"] = np.zeros(n + 1, dtype=np.int64)
    st["lo_slot"] = np.zeros(slots, dtype=np.int32)
    fill_lower_rows(st["up_start"], st["up_j"], st["lo_start"], st["lo_slot"], np.zeros(n, dtype=np.int64))
    st["row_capacity"] = cap
    st["list_layout"] = LIST_LAYOUT
    return st


def _wall_bits(wall_xi: np.ndarray) -> np.ndarray:
    """Each seed's wall bits (``forces.WALLS``): bit w set where its spring on wall w is nonzero."""
    bits = np.zeros(wall_xi.shape[1], dtype=np.uint8)
    for w in range(wall_xi.shape[0]):
        bits |= np.any(wall_xi[w] != 0.0, axis=1).astype(np.uint8) << w
    return bits
