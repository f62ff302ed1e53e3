"""The compiled time loop: velocity Verlet with neighbour-list upkeep.

One step (DESIGN §1.3, the paper's explicit central difference)::

    v += a dt/2;  w += alpha dt/2;  x += v dt        kick_drift
      (and the predicted v + a dt/2 for the dashpots)
    t += dt; tray height and velocity at t             tray_kinematics
      (dynamic tray: its own kick-drift, and predicted velocity, like a seed)
    per seed: partners + walls + gravity at x, with    forces_and_kick
      the predicted v, w; then v += a dt/2 ...
    dynamic tray: a from drive, suspension and the     tray_acceleration
      seeds' reaction (a fixed-order sum); v += a dt/2
    if a seed's next drift leaves skin/2: rebuild      rebuild

The tray's state ``tray_state = [z, v, a]`` is kept for every mode, so the
floor's height is read the same way whether it is prescribed or dynamic.
``sx`` is the suction tuple ``(S, holes, grid_axial, grid_radial, grid_u_axial,
grid_u_radial, ext_force, ext_torque, plate_xi)``; with ``S[0] = 0`` (no plate)
it is not touched, otherwise the suction and plate forces are evaluated
after the drift, with the same predicted velocities as the contacts.

Rebuilds happen at step boundaries, so a capacity overflow can hand control
back to Python in a consistent state: :func:`advance` returns how many steps
it made and why it stopped.
"""

from __future__ import annotations

from numba import njit

from . import params as P
from .forces import forces_and_kick, kick_drift
from .neighbors import adopt_list, build_neighbor_list, wrap_positions
from .suction import PLATE_NONE, S_TYPE, suction_forces
from .tray import tray_acceleration, tray_kinematics

STATUS_OK = 0
STATUS_OVERFLOW = -1


@njit(cache=True)
def rebuild(pos, radius, p, nbr, nnbr, pair_xi, pair_on, nbr_new, nnbr_new, xi_new, on_new, pos_build):
    """Rebuild the list at the current positions, carrying contact histories.

    Returns the largest row count; above the capacity nothing was changed
    but the periodic wrap, and the caller must grow the arrays.
    """
    if p[P.PERIODIC] > 0.0:
        wrap_positions(pos, p[P.LX], p[P.LY])
    most = build_neighbor_list(pos, radius, p[P.LX], p[P.LY], p[P.PERIODIC] > 0.0, p[P.SKIN],
                               nbr_new, nnbr_new)
    if most > nbr.shape[1]:
        return most
    adopt_list(nbr, nnbr, pair_xi, pair_on, nbr_new, nnbr_new, xi_new, on_new)
    pos_build[:] = pos
    return most


@njit(cache=True)
def _sum(a):
    """Serial sum in index order: the same bits for any thread count."""
    s = 0.0
    for i in range(a.shape[0]):
        s += a[i]
    return s


@njit(cache=True)
def _prescribed(p, t, tray_state):
    mode = int(p[P.TRAY_MODE])
    zw, vw = tray_kinematics(mode, p[P.TRAY_AMP], p[P.TRAY_OMEGA], t)
    tray_state[0] = zw
    tray_state[1] = vw
    tray_state[2] = -p[P.TRAY_OMEGA] ** 2 * zw if mode == P.TRAY_SINE else 0.0


@njit(cache=True)
def _suction(pos, vel_pred, omega_pred, radius, p, sx, t, dt_hist, err):
    """Suction and plate forces into sx's ext arrays; returns whether there are any."""
    S = sx[0]
    if S[S_TYPE] == PLATE_NONE:
        return False
    suction_forces(pos, vel_pred, omega_pred, radius, p, S, t, sx[1], sx[2], sx[3], sx[4], sx[5], sx[6], sx[7],
                   sx[8], dt_hist, err)
    return True


@njit(cache=True)
def evaluate_forces(pos, vel, omega, radius, inv_mass, inv_inertia, force, torque, floor_fz,
                    nbr, nnbr, pair_xi, pair_on, wall_xi, pos_build, p, t, tray_state, sx, err):
    """Forces at the current state without moving or growing contact springs (start-up).

    A dynamic tray keeps its ``z, v`` and gets its acceleration; a prescribed
    one is set to its motion at ``t``.
    """
    if int(p[P.TRAY_MODE]) != P.TRAY_DYNAMIC:
        _prescribed(p, t, tray_state)
    ext = _suction(pos, vel, omega, radius, p, sx, t, 0.0, err)
    forces_and_kick(pos, vel, omega, vel, omega, radius, inv_mass, inv_inertia, nbr, nnbr,
                    pair_xi, pair_on, wall_xi, force, torque, floor_fz, p, tray_state[0], tray_state[1],
                    0.0, 0.0, pos_build, err, sx[6], sx[7], ext)
    if int(p[P.TRAY_MODE]) == P.TRAY_DYNAMIC:
        tray_state[2] = tray_acceleration(p, t, tray_state[0], tray_state[1], _sum(floor_fz))


@njit(cache=True)
def advance(pos, vel, omega, vel_pred, omega_pred, radius, inv_mass, inv_inertia, force, torque, floor_fz,
            nbr, nnbr, pair_xi, pair_on, nbr_new, nnbr_new, xi_new, on_new, wall_xi, pos_build, p,
            step0, nsteps, tray_state, sx, err):
    """Advance ``nsteps`` steps from step number ``step0`` (time ``step0 * dt``).

    Returns ``(steps_done, status)``: status 0 done, ``STATUS_OVERFLOW`` the
    list needs more capacity (``err[4]`` holds the row count needed), or a
    positive ``forces.ERR_*`` code with the seeds involved in ``err[1:3]``.
    ``err[5]`` counts the rebuilds made.
    """
    dt = p[P.DT]
    g = p[P.GRAVITY]
    dynamic = int(p[P.TRAY_MODE]) == P.TRAY_DYNAMIC
    h = 0.5 * dt
    for s in range(nsteps):
        kick_drift(pos, vel, omega, vel_pred, omega_pred, force, torque, inv_mass, inv_inertia, g, dt)
        t = (step0 + s + 1) * dt
        if dynamic:
            tray_state[1] += tray_state[2] * h
            tray_state[0] += tray_state[1] * dt
            vw = tray_state[1] + tray_state[2] * h  # predicted, as for the seeds' dashpots
        else:
            _prescribed(p, t, tray_state)
            vw = tray_state[1]
        ext = _suction(pos, vel_pred, omega_pred, radius, p, sx, t, dt, err)
        forces_and_kick(pos, vel, omega, vel_pred, omega_pred, radius, inv_mass, inv_inertia, nbr, nnbr,
                        pair_xi, pair_on, wall_xi, force, torque, floor_fz, p, tray_state[0], vw, h, dt,
                        pos_build, err, sx[6], sx[7], ext)
        if dynamic:
            tray_state[2] = tray_acceleration(p, t, tray_state[0], vw, _sum(floor_fz))
            tray_state[1] += tray_state[2] * h
        if err[0] != 0:
            return s + 1, err[0]
        if err[3] != 0:
            err[3] = 0
            most = rebuild(pos, radius, p, nbr, nnbr, pair_xi, pair_on, nbr_new, nnbr_new, xi_new, on_new,
                           pos_build)
            if most > nbr.shape[1]:
                err[4] = most
                return s + 1, STATUS_OVERFLOW
            err[5] += 1
    return nsteps, STATUS_OK
