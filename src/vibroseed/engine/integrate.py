"""The compiled time loop: velocity Verlet with neighbour-list upkeep.

One step (DESIGN §1.3, the paper's explicit central difference)::

    v += a dt/2;  w += alpha dt/2;  x += v dt        kick_drift (first step of a call;
      (and the predicted v + a dt/2 for the dashpots)  later ones: end of walls_and_kick)
    t += dt; tray height and velocity at t             _prescribed
      (dynamic tray: its own kick-drift, and predicted velocity, like a seed)
    an external provider's forces, if any              external_forces
    one sweep over the seeds, for each seed i:         contacts_and_kick
      its contacts with seeds j > i (each contact once);
      then its gathered contacts, walls, gravity; v += a dt/2,
      then (not on the call's last step) the next step's kick and drift
    dynamic tray: a from drive, suspension and the     tray_acceleration
      seeds' reaction (a fixed-order sum); v += a dt/2
    if the seeds' displacements since the list's       rebuild
      build spread over more than skin/2 from a common
      vector (the centre of their box): rebuild
      (always after a drift)

Fusing the contacts, the gather and the next drift into one sweep makes
one pass over the seeds' memory per step: a seed's forces are final as
soon as its own row is done, and no later row reads its position, so each
seed can move at once (:func:`vibroseed.engine.forces.contacts_and_kick`;
the two-pass form, :func:`~vibroseed.engine.forces.pair_forces` then
:func:`~vibroseed.engine.forces.walls_and_kick`, gives the same bits and
is kept as the reference the tests compare with). A call ends on a whole step (positions
and velocities at the same time), so the engine's state between calls is
the plain velocity-Verlet state.

The arrays travel in named tuples (:mod:`vibroseed.engine.arrays`): ``seeds``
(:class:`~vibroseed.engine.arrays.SeedArrays`), the neighbour list ``nl``
(:class:`~vibroseed.engine.arrays.NeighbourList`: packed rows, :mod:`vibroseed.engine.neighbors`,
with the scratch of rebuilds and of the sweep: ``scratch``, one integer per seed, holds the
sweep's deferred seeds and a rebuild's row counts; ``boxes``, two rows per thread, the sweep's
boxes of displacements; ``flags``, two bytes per seed, flag a seed whose lower row has a contact
this step (all clear between sweeps) and the walls whose springs it may hold,
:mod:`vibroseed.engine.forces`) and the external force provider's ``ext``
(:mod:`vibroseed.engine.external`: the suction plate's arrays, or ``NoExternal``); its forces
are evaluated after the drift, with the same predicted velocities as the contacts. The tray's
state ``tray_state`` (slots ``TRAY_Z``, ``TRAY_V``, ``TRAY_A`` of :mod:`vibroseed.engine.tray`)
is kept for every mode, so the floor's height is read the same way whether it is prescribed or dynamic.

Rebuilds happen at step boundaries, so a capacity overflow can hand control
back to Python in a consistent state: :func:`advance` returns how many steps
it made and why it stopped.
"""

from __future__ import annotations

from numba import njit

from . import params as P
from .codes import ERR_CODE, REBUILD_DUE, REBUILDS
from .external import external_forces, external_tray_force
from .forces import contacts_and_kick, kick_drift
from .neighbors import (
    adopt_upper_rows,
    build_upper_rows,
    fill_lower_rows,
    row_starts,
    wrap_positions,
)
from .tray import TRAY_A, TRAY_V, TRAY_Z, prescribed_motion, tray_acceleration, tray_is_dynamic

STATUS_OK = 0
STATUS_OVERFLOW = -1


@njit(cache=True, error_model="numpy")
def rebuild(pos, radius, p, nl):
    """Rebuild the list at the current positions, carrying contact histories.

    Returns ``(most, total)``: the longest row and the number of pairs
    (-1 if a row overflowed, as the total is then unknown). If ``most``
    exceeds the row capacity ``nbr_new.shape[1] - 1`` (its last column is a spare) or ``total`` the slots
    ``up_j.shape[0]``, nothing was changed but the periodic wrap, and the
    caller must grow the arrays (:func:`fits`).
    """
    if p[P.PERIODIC] > 0.0:
        wrap_positions(pos, p[P.LX], p[P.LY])
    most = build_upper_rows(pos, radius, p[P.LX], p[P.LY], p[P.PERIODIC] > 0.0, p[P.SKIN], nl.nbr_new, nl.nup_new)
    if most > nl.nbr_new.shape[1] - 1:
        return most, -1
    total = row_starts(nl.nup_new, nl.start_new)
    if total > nl.up_j.shape[0]:
        return most, total
    adopt_upper_rows(
        nl.up_start,
        nl.up_j,
        nl.slot_on,
        nl.contact,
        nl.nbr_new,
        nl.nup_new,
        nl.start_new,
        nl.j_new,
        nl.on_new,
        nl.xi_new,
    )
    fill_lower_rows(nl.up_start, nl.up_j, nl.lo_start, nl.lo_slot, nl.scratch)
    nl.pos_build[:] = pos
    return most, total


@njit(cache=True, error_model="numpy")
def fits(nl, most, total):
    """Whether a build's ``(most, total)`` fitted the list's arrays (see :func:`rebuild`)."""
    return most <= nl.nbr_new.shape[1] - 1 and 0 <= total <= nl.up_j.shape[0]


@njit(cache=True, error_model="numpy")
def _sum(a):
    """Serial sum in index order: the same bits for any thread count."""
    s = 0.0
    for i in range(a.shape[0]):
        s += a[i]
    return s


@njit(cache=True, error_model="numpy")
def _prescribed(p, t, tray_state):
    """The tray's state at t [s] under its prescribed motion."""
    tray_state[TRAY_Z], tray_state[TRAY_V], tray_state[TRAY_A] = prescribed_motion(p, t)


@njit(cache=True, error_model="numpy", _nrt=False)
def _forces(seeds, nl, p, walls, t, floor_z, floor_vz, kick, dt_hist, drift, ext, err, nblock):
    """External forces, pair pass and gather pass at the current positions (see the module docstring).

    Compiled without numba's reference counting (``_nrt=False``): numba counts references to the
    arrays taken out of the tuples and passed on, every step (NRT_incref and NRT_decref, seen in
    profiles: ``docs/decisions.md``).
    Nothing below allocates an array (a kernel that did would not compile).
    """
    pos, vel, omega, vel_pred, omega_pred, radius, inv_mass, inv_inertia, force, torque, floor_fz, wall_xi = seeds
    up_start, up_j, slot_on, contact, lo_start, lo_slot, pos_build = (
        nl.up_start,
        nl.up_j,
        nl.slot_on,
        nl.contact,
        nl.lo_start,
        nl.lo_slot,
        nl.pos_build,
    )
    external_forces(ext, pos, vel_pred, omega_pred, radius, inv_mass, p, t, floor_z, floor_vz, dt_hist, err)
    contacts_and_kick(
        pos,
        vel,
        omega,
        vel_pred,
        omega_pred,
        radius,
        inv_mass,
        inv_inertia,
        up_start,
        up_j,
        slot_on,
        nl.flags,
        contact,
        lo_start,
        lo_slot,
        wall_xi,
        walls,
        force,
        torque,
        floor_fz,
        p,
        floor_z,
        floor_vz,
        kick,
        dt_hist,
        drift,
        pos_build,
        err,
        ext.ext_force,
        ext.ext_torque,
        nl.scratch,
        nl.boxes,
        nblock,
        nl.records,
    )


@njit(cache=True, error_model="numpy")
def evaluate_forces(seeds, nl, p, walls, t, tray_state, ext, err, nblock):
    """Forces at the current state without moving or growing contact springs (start-up).

    A dynamic tray keeps its ``z, v`` and gets its acceleration; a prescribed
    one is set to its motion at ``t``. The dashpots see the current velocities.
    """
    seeds.vel_pred[:] = seeds.vel  # predicted velocities = current ones
    seeds.omega_pred[:] = seeds.omega
    if not tray_is_dynamic(p):
        _prescribed(p, t, tray_state)
    # no kick, no spring growth, hence no drift; the flag is computed, not the literal False: numba
    # compiles a call with a literal bool for its own type (Literal[bool]), which would compile the
    # whole force sweep a second time (docs/decisions.md)
    kick = 0.0
    _forces(seeds, nl, p, walls, t, tray_state[TRAY_Z], tray_state[TRAY_V], kick, kick, kick > 0.0, ext, err, nblock)
    if tray_is_dynamic(p):
        load = _sum(seeds.floor_fz) + external_tray_force(ext)
        tray_state[TRAY_A] = tray_acceleration(p, t, tray_state[TRAY_Z], tray_state[TRAY_V], load)


@njit(cache=True, error_model="numpy")
def _rebuild_flagged(pos, radius, p, nl, err):
    """Rebuild the list (flagged by ``err[REBUILD_DUE]``); returns a status."""
    err[REBUILD_DUE] = 0
    most, total = rebuild(pos, radius, p, nl)
    if not fits(nl, most, total):
        err[REBUILD_DUE] = 1  # still due once the caller has grown the list
        return STATUS_OVERFLOW
    err[REBUILDS] += 1
    return STATUS_OK


@njit(cache=True, error_model="numpy")
def advance(seeds, nl, p, walls, step0, nsteps, tray_state, ext, err, drifted, nblock):
    """Advance ``nsteps`` steps from step number ``step0`` (time ``step0 * dt``).

    ``drifted``: the first step's kick and drift were already made (the
    previous call stopped for a list overflow after them). ``nblock``: the
    blocks the force sweep is cut into, the number of threads (any value
    gives the same bits).

    The list is always rebuilt right after a drift, whether that drift
    ends a fused step or opens a call, so where the caller splits a run
    into calls changes nothing: a rebuild flagged on a call's last step
    (``err[REBUILD_DUE]``) waits for the next call's first drift.

    Returns ``(steps_done, status, drifted)``: status 0 done,
    ``STATUS_OVERFLOW`` the list needs more room (the caller grows it as a
    build finds it needs, rebuilds, and calls again with
    the returned ``drifted``), or a
    positive ``codes.ERR_*`` code with the seed and its partner in ``err[ERR_SEED]``,
    ``err[ERR_PARTNER]`` (the run stops). ``err[REBUILDS]`` counts the rebuilds made. With status 0 the
    state is a whole step (``drifted`` False).
    """
    pos, vel, omega, vel_pred, omega_pred, radius, inv_mass, inv_inertia, force, torque, floor_fz, wall_xi = seeds
    dt = p[P.DT]
    g = p[P.GRAVITY]
    dynamic = tray_is_dynamic(p)
    h = 0.5 * dt
    if nsteps <= 0:
        return 0, STATUS_OK, drifted
    if not drifted:
        kick_drift(pos, vel, omega, vel_pred, omega_pred, force, torque, inv_mass, inv_inertia, g, dt)
        if err[REBUILD_DUE] != 0:
            status = _rebuild_flagged(pos, radius, p, nl, err)
            if status != STATUS_OK:
                return 0, status, True
    for s in range(nsteps):
        t = (step0 + s + 1) * dt
        if dynamic:
            tray_state[TRAY_V] += tray_state[TRAY_A] * h
            tray_state[TRAY_Z] += tray_state[TRAY_V] * dt
            vw = tray_state[TRAY_V] + tray_state[TRAY_A] * h  # predicted, as for the seeds' dashpots
        else:
            _prescribed(p, t, tray_state)
            vw = tray_state[TRAY_V]
        more = s < nsteps - 1
        _forces(seeds, nl, p, walls, t, tray_state[TRAY_Z], vw, h, dt, more, ext, err, nblock)
        if dynamic:
            load = _sum(floor_fz) + external_tray_force(ext)  # the seeds on the floor and on meshes carried by the tray
            tray_state[TRAY_A] = tray_acceleration(p, t, tray_state[TRAY_Z], vw, load)
            tray_state[TRAY_V] += tray_state[TRAY_A] * h
        if err[ERR_CODE] != 0:
            return s + 1, err[ERR_CODE], more
        if more and err[REBUILD_DUE] != 0:
            status = _rebuild_flagged(pos, radius, p, nl, err)
            if status != STATUS_OK:
                return s + 1, status, True
    return nsteps, STATUS_OK, False
