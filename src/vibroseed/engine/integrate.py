"""The compiled time loop: velocity Verlet with neighbour-list upkeep.

One step (DESIGN §1.3, the paper's explicit central difference)::

    v += a dt/2;  w += alpha dt/2;  x += v dt        kick_drift
      (and the predicted v + a dt/2 for the dashpots)
    t += dt; tray height and velocity at t             tray_kinematics
    per seed: partners + walls + gravity at x, with    forces_and_kick
      the predicted v, w; then v += a dt/2 ...
    if a seed's next drift leaves skin/2: rebuild      rebuild

Rebuilds happen at step boundaries, so a capacity overflow can hand control
back to Python in a consistent state: :func:`advance` returns how many steps
it made and why it stopped.
"""

from __future__ import annotations

from numba import njit

from . import params as P
from .forces import forces_and_kick, kick_drift
from .neighbors import adopt_list, build_neighbor_list, wrap_positions
from .tray import tray_kinematics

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
def evaluate_forces(pos, vel, omega, radius, inv_mass, inv_inertia, force, torque, floor_fz,
                    nbr, nnbr, pair_xi, pair_on, wall_xi, pos_build, p, t, err):
    """Forces at the current state without moving or growing contact springs (start-up)."""
    zw, vw = tray_kinematics(int(p[P.TRAY_MODE]), p[P.TRAY_AMP], p[P.TRAY_OMEGA], t)
    forces_and_kick(pos, vel, omega, vel, omega, radius, inv_mass, inv_inertia, nbr, nnbr,
                    pair_xi, pair_on, wall_xi, force, torque, floor_fz, p, zw, vw, 0.0, 0.0, pos_build, err)


@njit(cache=True)
def advance(pos, vel, omega, vel_pred, omega_pred, radius, inv_mass, inv_inertia, force, torque, floor_fz,
            nbr, nnbr, pair_xi, pair_on, nbr_new, nnbr_new, xi_new, on_new, wall_xi, pos_build, p,
            step0, nsteps, err):
    """Advance ``nsteps`` steps from step number ``step0`` (time ``step0 * dt``).

    Returns ``(steps_done, status)``: status 0 done, ``STATUS_OVERFLOW`` the
    list needs more capacity (``err[4]`` holds the row count needed), or a
    positive ``forces.ERR_*`` code with the seeds involved in ``err[1:3]``.
    ``err[5]`` counts the rebuilds made.
    """
    dt = p[P.DT]
    g = p[P.GRAVITY]
    mode = int(p[P.TRAY_MODE])
    amp = p[P.TRAY_AMP]
    om = p[P.TRAY_OMEGA]
    for s in range(nsteps):
        kick_drift(pos, vel, omega, vel_pred, omega_pred, force, torque, inv_mass, inv_inertia, g, dt)
        t = (step0 + s + 1) * dt
        zw, vw = tray_kinematics(mode, amp, om, t)
        forces_and_kick(pos, vel, omega, vel_pred, omega_pred, radius, inv_mass, inv_inertia, nbr, nnbr,
                        pair_xi, pair_on, wall_xi, force, torque, floor_fz, p, zw, vw, 0.5 * dt, dt, pos_build, err)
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
