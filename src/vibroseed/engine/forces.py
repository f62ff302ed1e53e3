"""Force kernels: the seeds' contacts with each other and with the tray, gathered per seed.

Each contact's force comes from the one dispatcher of :mod:`vibroseed.engine.contact_laws`
(:func:`~vibroseed.engine.contact_laws.contact_force`, under the pair type's law). The seeds' forces
take two parallel passes over the packed neighbour list
(:mod:`vibroseed.engine.neighbors`): :func:`pair_forces` evaluates each
contact once, from its lower-numbered seed, and stores the result in the
pair's slot; :func:`walls_and_kick` lets every seed gather its contacts
from its upper row and, through its lower row, the slots of its
lower-numbered partners (negating their force), adds the tray walls, gravity and any
external force, kicks the velocities and (when asked) makes the next
step's drift. No thread writes another seed's forces and every sum runs
in a fixed order, so results are identical for any thread count, and
``f_ji = -f_ij`` to the last bit, so momentum is conserved. In production
the two passes are one sweep, :func:`contacts_and_kick`.

In the row, the own-row sum and the gather, the seed, slot, partner and
lower-row indices are unsigned copies (``np.uint64``): numba wraps a signed
index that might be negative around (``a[k + len(a)]``) with a few extra
instructions per access, and in the pair loop those and the registers they hold
cost a measurable part of the step (the row starts and the wall index, read once per
seed, stay signed). Unsigned indices change no bit. The measurements behind this and
the other choices below are in ``docs/decisions.md``.

A seed's lower row is read only when ``flags[LOWER]`` flags it: each row that finds a contact
sets its partner's flag, and the partner's gather reads and clears it (a row's partners
in another thread's block are all deferred, gathered after every row is done, so no
flag is read while another thread may set it; two threads may set one flag, both to 1).
A seed in flight then skips its lower row with one well-predicted branch instead of a
loop of a few trips whose exit the processor mispredicts. Same bits: a lower
slot is on exactly when its row found the contact this step.

Likewise a seed out of contact with the walls reads one byte, ``flags[WALLS]``, instead of
its floor spring (24 bytes) to see whether a spring is left to forget, and ``floor_fz`` is
written only where it is read: on a call's last step, or every step for a dynamic tray
(same bits: a clear bit means the spring is already zero). Both take bytes off the stream
each step of a seed in flight moves.

Sign conventions: ``n`` points from the partner (seed j or the wall) to seed
i; ``v`` is the velocity of i's surface relative to the partner's at the
contact point; forces are those acting on seed i.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from . import params as P
from .codes import (
    ERR_CODE,
    ERR_NAN,
    ERR_OVERLAP,
    ERR_PARTNER,
    ERR_RUNAWAY,
    ERR_SEED,
    REBUILD_DUE,
    wall_partner,
)
from .contact_laws import contact_force, has_rolling, pair_law, rolling_torque
from .neighbors import (
    C_CX,
    C_CY,
    C_CZ,
    C_FX,
    C_FY,
    C_FZ,
    C_MX,
    C_MY,
    C_MZ,
    C_XI,
    C_XR,
    XI_ROLLING,
    rolls,
)
from .space import minimum_image
from .tray import tray_is_dynamic
from .walls import FLOOR, WALL_KIND, WALL_LAW, WALL_MOTION, WITH_TRAY, floor_contact, wall_contact

#: Rows of ``flags`` (one byte per seed each): the lower row has a contact this step (set by
#: the rows, cleared by the seed's gather); the bits of the walls the seed touched (bit w:
#: its spring on wall w may be nonzero; a clear bit means the spring is zero).
LOWER = 0
WALLS = 1

#: Columns of a box of displacements [m] (the rebuild test's, :func:`_flag_rebuild`).
BOX_XLO, BOX_XHI, BOX_YLO, BOX_YHI, BOX_ZLO, BOX_ZHI = range(6)
BOX_SIZE = 6


@njit(cache=True, error_model="numpy", inline="always")
def _wall(
    i, w, ux, uy, uz, delta, vel, omega, r, inv_mass, inv_inertia, wall_vz, wall_xi, p, law, clamp, dt_hist, records
):
    """One seed–wall contact (wall velocity (0, 0, wall_vz), the contact law starting at ``p[law]``);
    returns force and torque on i.

    ``wall_xi[w, i]`` is seed i's tangential spring on wall w (wall-major, so
    the floor's springs of all seeds are one contiguous stream), followed by its rolling spring
    when some law has rolling resistance (``records`` is then ``RollingRecords`` and ``wall_xi``
    has ``XI_COLUMNS_ROLLING`` columns); the torque then includes the wall's rolling
    resistance (:func:`~vibroseed.engine.contact_laws.rolling_torque`, the wall turning not).
    """
    wall_law = pair_law(p, law)
    wx = r * omega[i, 0]
    wy = r * omega[i, 1]
    wz = r * omega[i, 2]
    vx = vel[i, 0] - (wy * uz - wz * uy)
    vy = vel[i, 1] - (wz * ux - wx * uz)
    vz = vel[i, 2] - wall_vz - (wx * uy - wy * ux)
    fx, fy, fz, x0, x1, x2, fn = contact_force(
        wall_law,
        ux,
        uy,
        uz,
        delta,
        vx,
        vy,
        vz,
        wall_xi[w, i, 0],
        wall_xi[w, i, 1],
        wall_xi[w, i, 2],
        clamp,
        dt_hist,
        r,
        0.0,  # a wall: flat and fixed
        inv_mass,
        i,
        i,
    )
    wall_xi[w, i, 0] = x0
    wall_xi[w, i, 1] = x1
    wall_xi[w, i, 2] = x2
    tx = -r * (uy * fz - uz * fy)
    ty = -r * (uz * fx - ux * fz)
    tz = -r * (ux * fy - uy * fx)
    if rolls(records) and has_rolling(wall_law):
        mx, my, mz, y0, y1, y2 = rolling_torque(
            wall_law,
            ux,
            uy,
            uz,
            omega[i, 0],
            omega[i, 1],
            omega[i, 2],
            fn,
            r,
            wall_xi[w, i, XI_ROLLING],
            wall_xi[w, i, XI_ROLLING + 1],
            wall_xi[w, i, XI_ROLLING + 2],
            dt_hist,
            inv_inertia[i],  # 1/I of the seed; the wall does not turn
            p[P.DT],
        )
        wall_xi[w, i, XI_ROLLING] = y0
        wall_xi[w, i, XI_ROLLING + 1] = y1
        wall_xi[w, i, XI_ROLLING + 2] = y2
        tx += mx
        ty += my
        tz += mz
    return fx, fy, fz, tx, ty, tz


@njit(cache=True, error_model="numpy", inline="always")
def _forget_wall_spring(wall_xi, w, u, records):
    """Seed u's springs on wall w (tangential, and with rolling records the rolling one) set to
    zero: the contact opened. Column by column: a loop over the columns becomes a call to
    ``memset``, and a call in the sweep makes it keep its values on the stack (every vector
    register is the callee's to overwrite), which cost the linear bed some 8 % (docs/decisions.md)."""
    wall_xi[w, u, 0] = 0.0
    wall_xi[w, u, 1] = 0.0
    wall_xi[w, u, 2] = 0.0
    if rolls(records):
        wall_xi[w, u, XI_ROLLING] = 0.0
        wall_xi[w, u, XI_ROLLING + 1] = 0.0
        wall_xi[w, u, XI_ROLLING + 2] = 0.0


@njit(cache=True, error_model="numpy", inline="always")
def _pair_row(
    i,
    pos,
    vel_pred,
    omega_pred,
    radius,
    inv_mass,
    inv_inertia,
    up_start,
    up_j,
    slot_on,
    flags,
    contact,
    p,
    dt_hist,
    err,
    records,
):
    """Row i of pass 1 (:func:`pair_forces`): seed i's contacts with its partners ``j > i``.

    Returns seed i's sums over them (force, and ``-n x f``, in row order), the part of its
    gather that its own row gives (:func:`_own_sum` reads the same sums back from the slots).
    With rolling records (``records``, :func:`~vibroseed.engine.neighbors.rolls`) a law with
    rolling resistance also stores each contact's rolling torque on i and its rolling spring,
    and the torque sums include ``M / r_i`` (the gather scales them by ``r_i``)."""
    sfx = 0.0
    sfy = 0.0
    sfz = 0.0
    stx = 0.0
    sty = 0.0
    stz = 0.0
    clamp = p[P.CLAMP] > 0.0
    periodic = p[P.PERIODIC] > 0.0
    lx = p[P.LX]
    ly = p[P.LY]
    maxov = p[P.MAX_OVERLAP]
    law = pair_law(p, P.SEED_SEED_LAW)  # read once per row
    roll = rolls(records) and has_rolling(law)  # (a constant False where the records have no rolling)
    dt = p[P.DT]
    smx = 0.0  # the row's rolling torques on i [N m]
    smy = 0.0
    smz = 0.0
    u = np.uint64(i)  # unsigned: see the module docstring
    ri = radius[u]
    for s0 in range(up_start[i], up_start[i + 1]):
        s = np.uint64(s0)
        j = np.uint64(up_j[s])
        dx = pos[u, 0] - pos[j, 0]
        dy = pos[u, 1] - pos[j, 1]
        dz = pos[u, 2] - pos[j, 2]
        if periodic:
            dx, dy = minimum_image(dx, dy, lx, ly)
        rj = radius[j]
        rs = ri + rj
        r2 = dx * dx + dy * dy + dz * dz
        if r2 >= rs * rs:
            if slot_on[s]:  # the contact opened: its spring is forgotten
                slot_on[s] = 0
                if roll:  # (a rolling spring is forgotten here, so a contact starts with a relaxed one)
                    contact[s, C_XR] = 0.0
                    contact[s, C_XR + 1] = 0.0
                    contact[s, C_XR + 2] = 0.0
            continue
        flags[LOWER, j] = 1  # seed j's gather has a contact to add
        if not slot_on[s]:  # a new contact starts with a relaxed spring
            slot_on[s] = 1
            contact[s, C_XI] = 0.0
            contact[s, C_XI + 1] = 0.0
            contact[s, C_XI + 2] = 0.0
        d = math.sqrt(r2)
        inv = 1.0 / d
        ux = dx * inv
        uy = dy * inv
        uz = dz * inv
        delta = rs - d
        if delta > maxov * min(ri, rj):
            err[ERR_CODE] = ERR_OVERLAP
            err[ERR_SEED] = i
            err[ERR_PARTNER] = j
        # contact-point velocity of i relative to j: v_i - v_j - (r_i w_i + r_j w_j) x n
        wx = ri * omega_pred[u, 0] + rj * omega_pred[j, 0]
        wy = ri * omega_pred[u, 1] + rj * omega_pred[j, 1]
        wz = ri * omega_pred[u, 2] + rj * omega_pred[j, 2]
        vx = vel_pred[u, 0] - vel_pred[j, 0] - (wy * uz - wz * uy)
        vy = vel_pred[u, 1] - vel_pred[j, 1] - (wz * ux - wx * uz)
        vz = vel_pred[u, 2] - vel_pred[j, 2] - (wx * uy - wy * ux)
        cfx, cfy, cfz, x0, x1, x2, fn = contact_force(
            law,
            ux,
            uy,
            uz,
            delta,
            vx,
            vy,
            vz,
            contact[s, C_XI],
            contact[s, C_XI + 1],
            contact[s, C_XI + 2],
            clamp,
            dt_hist,
            ri,
            rj,
            inv_mass,
            u,
            j,
        )
        contact[s, C_XI] = x0
        contact[s, C_XI + 1] = x1
        contact[s, C_XI + 2] = x2
        contact[s, C_FX] = cfx
        contact[s, C_FY] = cfy
        contact[s, C_FZ] = cfz
        cx = uy * cfz - uz * cfy
        cy = uz * cfx - ux * cfz
        cz = ux * cfy - uy * cfx
        contact[s, C_CX] = cx
        contact[s, C_CY] = cy
        contact[s, C_CZ] = cz
        sfx += cfx
        sfy += cfy
        sfz += cfz
        stx -= cx
        sty -= cy
        stz -= cz
        if roll:
            mx, my, mz, y0, y1, y2 = rolling_torque(
                law,
                ux,
                uy,
                uz,
                omega_pred[u, 0] - omega_pred[j, 0],
                omega_pred[u, 1] - omega_pred[j, 1],
                omega_pred[u, 2] - omega_pred[j, 2],
                fn,
                ri * rj / rs,
                contact[s, C_XR],
                contact[s, C_XR + 1],
                contact[s, C_XR + 2],
                dt_hist,
                inv_inertia[u] + inv_inertia[j],
                dt,
            )
            contact[s, C_XR] = y0
            contact[s, C_XR + 1] = y1
            contact[s, C_XR + 2] = y2
            contact[s, C_MX] = mx
            contact[s, C_MY] = my
            contact[s, C_MZ] = mz
            smx += mx
            smy += my
            smz += mz
    if rolls(records):  # as :func:`_own_sum` adds them (zero where the law has no rolling)
        stx += smx / ri
        sty += smy / ri
        stz += smz / ri
    return sfx, sfy, sfz, stx, sty, stz


@njit(cache=True, error_model="numpy", parallel=True)
def pair_forces(
    pos,
    vel_pred,
    omega_pred,
    radius,
    inv_mass,
    inv_inertia,
    up_start,
    up_j,
    slot_on,
    flags,
    contact,
    p,
    dt_hist,
    err,
    records,
):
    """Pass 1: evaluate each seed–seed contact once, in the row of its lower-numbered seed.

    Slot ``s`` of row i (``up_start[i] <= s < up_start[i + 1]``) holds the
    partner ``j = up_j[s] > i``. This pass evaluates the contact (with the
    predicted velocities ``vel_pred``, ``omega_pred`` in the dashpots),
    keeps the pair's one tangential spring in ``contact[s, C_XI:C_XI + 3]``
    and stores the force on i and ``n x f`` in ``contact[s, C_F*]`` (a row's
    records side by side, and rows in seed order: one stream through
    memory). ``slot_on[s]`` is 1 while the seeds overlap; a contact that
    opens clears it and one that (re)starts zeroes the spring, and a contact
    sets ``flags[LOWER, j] = 1`` for j's gather. Thread i writes only its own slots
    (and, to 1, flags that other threads may also set to 1: the same value whatever
    the order). Only contacts write results, so a seed in flight costs a read of its row.
    ``records`` is the records' layout marker (:func:`~vibroseed.engine.neighbors.record_layout`).
    """
    for i in prange(pos.shape[0]):
        _pair_row(
            i,
            pos,
            vel_pred,
            omega_pred,
            radius,
            inv_mass,
            inv_inertia,
            up_start,
            up_j,
            slot_on,
            flags,
            contact,
            p,
            dt_hist,
            err,
            records,
        )


@njit(cache=True, error_model="numpy", inline="always")
def _own_sum(i, up_start, slot_on, contact, r, records):
    """Seed i's force and ``-n x f`` summed over its own slots (partners j > i) in contact, in row
    order, from the results stored there (as :func:`_pair_row` returns them, with rolling records
    the rolling torques ``+M`` of the slots added to the torque sums as ``M / r``, ``r`` [m] seed
    i's radius)."""
    fx = 0.0
    fy = 0.0
    fz = 0.0
    tx = 0.0
    ty = 0.0
    tz = 0.0
    mx = 0.0
    my = 0.0
    mz = 0.0
    for s0 in range(up_start[i], up_start[i + 1]):
        s = np.uint64(s0)
        if slot_on[s]:
            fx += contact[s, C_FX]
            fy += contact[s, C_FY]
            fz += contact[s, C_FZ]
            tx -= contact[s, C_CX]
            ty -= contact[s, C_CY]
            tz -= contact[s, C_CZ]
            if rolls(records):
                mx += contact[s, C_MX]
                my += contact[s, C_MY]
                mz += contact[s, C_MZ]
    if rolls(records):
        tx += mx / r
        ty += my / r
        tz += mz / r
    return fx, fy, fz, tx, ty, tz


@njit(cache=True, error_model="numpy", inline="always")
def _gather_kick(
    i,
    own,
    pos,
    vel,
    omega,
    vel_pred,
    omega_pred,
    radius,
    inv_mass,
    inv_inertia,
    slot_on,
    flags,
    contact,
    lo_start,
    lo_slot,
    wall_xi,
    walls,
    force,
    torque,
    floor_fz,
    p,
    floor,
    kick,
    dt_hist,
    drift,
    pos_build,
    err,
    ext_force,
    ext_torque,
    records,
):
    """Seed i in pass 2 (:func:`walls_and_kick`): its total force and torque, walls, kick, drift.

    ``own`` is the sum over seed i's own row (:func:`_own_sum`: force and ``-n x f``, and with
    rolling records its rolling torques). ``floor`` is the floor's height [m] and velocity [m/s]
    (one argument for the two: an inlined call takes at most 30). ``records`` is the records'
    layout marker (:func:`~vibroseed.engine.neighbors.rolls`): with rolling records the lower
    row's rolling torques ``-M`` and the walls' are added. Returns the seed's
    displacement [m] from where the list was built, after this drift (or, without ``drift``,
    after the next one), for :func:`_flag_rebuild`."""
    floor_z, floor_vz = floor
    clamp = p[P.CLAMP] > 0.0
    g = p[P.GRAVITY]
    dt = p[P.DT]
    h = 0.5 * dt
    maxov = p[P.MAX_OVERLAP]
    half_skin2 = (0.5 * p[P.SKIN]) ** 2
    u = np.uint64(i)  # unsigned: see the module docstring
    fx, fy, fz, tx, ty, tz = own
    mx = 0.0  # the lower row's rolling torques [N m] (rolling records only)
    my = 0.0
    mz = 0.0
    if flags[LOWER, u]:  # some partner j < i touches: their slots, the force negated
        flags[LOWER, u] = 0
        for q0 in range(lo_start[i], lo_start[i + 1]):
            s = np.uint64(lo_slot[np.uint64(q0)])
            if slot_on[s]:
                fx -= contact[s, C_FX]
                fy -= contact[s, C_FY]
                fz -= contact[s, C_FZ]
                tx -= contact[s, C_CX]
                ty -= contact[s, C_CY]
                tz -= contact[s, C_CZ]
                if rolls(records):
                    mx -= contact[s, C_MX]
                    my -= contact[s, C_MY]
                    mz -= contact[s, C_MZ]
    r = radius[u]
    tx *= r
    ty *= r
    tz *= r
    if rolls(records):
        tx += mx
        ty += my
        tz += mz
    # the walls of the table (:mod:`vibroseed.engine.walls`): the tray's floor and side walls, or any other
    ffz = 0.0
    on = np.int64(flags[WALLS, u])  # bit w: seed i's spring on wall w may be set
    now = on
    w0 = 0
    if walls.shape[0] > 0 and walls[0, WALL_KIND] == FLOOR:
        # the floor, row 0 of the tray's box, which every bed rests on: its normal e_z is written as
        # constants, which the compiler folds into the contact law (docs/decisions.md)
        w0 = 1
        delta, wall_vz = floor_contact(walls, 0, pos[u, 2], r, floor_z, floor_vz)
        if delta > 0.0:
            if delta > maxov * r:
                err[ERR_CODE] = ERR_OVERLAP
                err[ERR_SEED] = i
                err[ERR_PARTNER] = wall_partner(0)
            law = np.int64(walls[0, WALL_LAW])
            wfx, wfy, wfz, wtx, wty, wtz = _wall(
                u,
                0,
                0.0,
                0.0,
                1.0,
                delta,
                vel_pred,
                omega_pred,
                r,
                inv_mass,
                inv_inertia,
                wall_vz,
                wall_xi,
                p,
                law,
                clamp,
                dt_hist,
                records,
            )
            fx += wfx
            fy += wfy
            fz += wfz
            tx += wtx
            ty += wty
            tz += wtz
            if walls[0, WALL_MOTION] == WITH_TRAY:  # the tray carries it: its force loads the tray
                ffz += wfz
            now |= 1
        elif on & 1:  # the contact opened: its spring is forgotten
            _forget_wall_spring(wall_xi, 0, u, records)
            now &= ~1
    for w in range(w0, walls.shape[0]):  # any other wall, by the table's plane
        ux, uy, uz, delta, wall_vz = wall_contact(walls, w, pos[u, 0], pos[u, 1], pos[u, 2], r, floor_z, floor_vz)
        if delta > 0.0:
            if delta > maxov * r:
                err[ERR_CODE] = ERR_OVERLAP
                err[ERR_SEED] = i
                err[ERR_PARTNER] = wall_partner(w)
            law = np.int64(walls[w, WALL_LAW])
            wfx, wfy, wfz, wtx, wty, wtz = _wall(
                u,
                w,
                ux,
                uy,
                uz,
                delta,
                vel_pred,
                omega_pred,
                r,
                inv_mass,
                inv_inertia,
                wall_vz,
                wall_xi,
                p,
                law,
                clamp,
                dt_hist,
                records,
            )
            fx += wfx
            fy += wfy
            fz += wfz
            tx += wtx
            ty += wty
            tz += wtz
            if walls[w, WALL_MOTION] == WITH_TRAY:
                ffz += wfz
            now |= 1 << w
        elif on & (1 << w):
            _forget_wall_spring(wall_xi, w, u, records)
            now &= ~(1 << w)
    if now != on:
        flags[WALLS, u] = np.uint8(now)
    if not drift or tray_is_dynamic(p):  # read only after a call, or by a dynamic tray each step
        floor_fz[u] = ffz
    if ext_force.shape[0] != 0:  # an external provider's forces (none: empty arrays)
        fx += ext_force[u, 0]
        fy += ext_force[u, 1]
        fz += ext_force[u, 2]
        tx += ext_torque[u, 0]
        ty += ext_torque[u, 1]
        tz += ext_torque[u, 2]
    if not drift:  # a fused step keeps them in registers: the next kick is made here
        store_pair(u, force, torque, fx, fy, fz, tx, ty, tz)
    im = inv_mass[u]
    ii = inv_inertia[u]
    ax = fx * im * kick
    ay = fy * im * kick
    az = (fz * im - g) * kick
    bx = tx * ii * kick
    by = ty * ii * kick
    bz = tz * ii * kick
    # the seed's state in registers: read once, written once (the arrays may alias as far as the
    # compiler knows, so each store through them would force the next read back from memory)
    px, py, pz = pos[u, 0], pos[u, 1], pos[u, 2]
    vx, vy, vz = vel[u, 0] + ax, vel[u, 1] + ay, vel[u, 2] + az  # the kick that ends this step
    wx, wy, wz = omega[u, 0] + bx, omega[u, 1] + by, omega[u, 2] + bz
    if not (math.isfinite(vx + vy + vz + px + py + pz)):
        err[ERR_CODE] = ERR_NAN
        err[ERR_SEED] = i
    if drift:  # the next step's first half: kick with the same a dt/2, predict, drift
        vx, vy, vz, wx, wy, wz, qx, qy, qz, rx, ry, rz, sx, sy, sz = _half_kick_predict_drift(
            vx, vy, vz, wx, wy, wz, ax, ay, az, bx, by, bz, dt
        )
        store_pair(u, vel_pred, omega_pred, qx, qy, qz, rx, ry, rz)
        px += sx
        py += sy
        pz += sz
        pos[u, 0] = px
        pos[u, 1] = py
        pos[u, 2] = pz
        ex = px - pos_build[u, 0]
        ey = py - pos_build[u, 1]
        ez = pz - pos_build[u, 2]
    else:  # where the next drift would take the seed
        ax = fx * im * h
        ay = fy * im * h
        az = (fz * im - g) * h
        sx = (vx + ax) * dt
        sy = (vy + ay) * dt
        sz = (vz + az) * dt
        ex = px + sx - pos_build[u, 0]
        ey = py + sy - pos_build[u, 1]
        ez = pz + sz - pos_build[u, 2]
    store_pair(u, vel, omega, vx, vy, vz, wx, wy, wz)
    if sx * sx + sy * sy + sz * sz > half_skin2:
        err[ERR_CODE] = ERR_RUNAWAY
        err[ERR_SEED] = i
    return ex, ey, ez


@njit(cache=True, error_model="numpy", inline="always")
def _flag_rebuild(xlo, xhi, ylo, yhi, zlo, zhi, p, err):
    """``err[REBUILD_DUE] = 1`` if the seeds' displacements since the list was built, all within the box
    ``[xlo, xhi] x [ylo, yhi] x [zlo, zhi]`` [m], might have changed a pair's separation by more
    than the skin.

    The list holds every pair closer than the skin at its build. Displacements ``d_i`` change
    a separation by ``d_i - d_j = (d_i - c) - (d_j - c)`` for any common vector ``c``; with
    ``c`` the box's centre, ``|d_i - c|`` is at most the box's half diagonal, so while that
    is within skin/2 no pair left out can be touching (the usual criterion, ``|d_i| <= skin/2``,
    is the case ``c = 0``). A bed carried up and down by the tray moves as one: only the
    spread of the displacements counts, not the tray's stroke. (Walls and the plate are
    checked directly every step, not through the list.) Min and max are exact, so the
    decision is the same for any thread count.
    """
    hx = 0.5 * (xhi - xlo)
    hy = 0.5 * (yhi - ylo)
    hz = 0.5 * (zhi - zlo)
    if not (hx * hx + hy * hy + hz * hz <= (0.5 * p[P.SKIN]) ** 2):
        err[REBUILD_DUE] = 1


@njit(cache=True, error_model="numpy", parallel=True)
def walls_and_kick(
    pos,
    vel,
    omega,
    vel_pred,
    omega_pred,
    radius,
    inv_mass,
    inv_inertia,
    up_start,
    slot_on,
    flags,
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
    ext_force,
    ext_torque,
    records,
):
    """Pass 2: each seed's total force and torque, the tray walls, gravity, the kick.

    Seed i sums its contacts in row order: for a partner ``j > i`` the
    result stored in its own slot, then for ``j < i`` (its lower row, in
    increasing j) the partner's stored result with the force negated
    (Newton's third law holds to the last bit, so momentum is conserved
    exactly). The torque on i is ``-r_i n x f`` either way,
    since ``n`` and ``f`` both change sign. Each seed's sum runs in a fixed
    order and no thread writes another seed's memory, so results are
    identical for any thread count.

    ``force``/``torque`` receive (on a step without ``drift``, the last of
    a call, whose state the caller sees) the total contact force and torque on each
    seed (plus ``ext_force``/``ext_torque`` unless they are empty: an external force provider's,
    :mod:`vibroseed.engine.external`); ``floor_fz`` (on that step too, and
    every step for a dynamic tray) the vertical force of the tray (floor and side walls) on
    it, whose sum with opposite sign drives a dynamic tray. ``flags`` (uint8, two rows of
    one byte per seed: ``LOWER`` and ``WALLS``) are kept as the module docstring says. Velocities get
    ``v += (F/m - g e_z) * kick`` (``kick = dt/2``; 0 only evaluates
    forces); wall dashpots use the predicted velocities.

    With ``drift`` the next step's first half follows at once (this seed's
    forces are final, and pass 1 has read every position): ``v += a dt/2``,
    the predicted ``v + a dt/2``, ``x += v dt`` (as :func:`kick_drift`).
    ``err[REBUILD_DUE] = 1`` flags that the seeds' displacements from where the list
    was built, then (or, without ``drift``, after their next drift), may
    have brought a pair outside the list into contact (:func:`_flag_rebuild`),
    so the list is rebuilt before the next force evaluation.
    """
    box = np.empty((pos.shape[0], BOX_SIZE))  # each seed's displacement, as a box of one point
    for i in prange(pos.shape[0]):
        own = _own_sum(i, up_start, slot_on, contact, radius[i], records)
        ex, ey, ez = _gather_kick(
            i,
            own,
            pos,
            vel,
            omega,
            vel_pred,
            omega_pred,
            radius,
            inv_mass,
            inv_inertia,
            slot_on,
            flags,
            contact,
            lo_start,
            lo_slot,
            wall_xi,
            walls,
            force,
            torque,
            floor_fz,
            p,
            (floor_z, floor_vz),
            kick,
            dt_hist,
            drift,
            pos_build,
            err,
            ext_force,
            ext_torque,
            records,
        )
        _store_box(box, i, ex, ex, ey, ey, ez, ez)
    _flag_rebuild_boxes(box, pos.shape[0], p, err)


@njit(cache=True, error_model="numpy", parallel=True)
def contacts_and_kick(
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
    flags,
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
    ext_force,
    ext_torque,
    deferred,
    boxes,
    nblock,
    records,
):
    """Passes 1 and 2 in one sweep over the seeds: the same arithmetic, each seed's data touched once.

    Seed i's forces are final as soon as row i of pass 1 is done: its
    contacts with ``j > i`` are in row i, those with ``j < i`` in rows
    already done; and no later row reads seed i (rows read only
    higher-numbered partners). So row i is followed at once by seed i's
    gather, kick and drift, while its data is still in cache; on a large bed
    this halves the traffic to main memory (the step reads and writes the
    bed once instead of twice).

    The seeds are cut into ``nblock`` contiguous blocks ``[lo, hi)`` (one
    per thread; the caller passes the thread count), each swept by one
    thread (seeds are numbered in slabs, so blocks are slabs of the bed). A
    seed with a partner below ``lo`` is *deferred*: another thread evaluates
    that contact and reads its position, so its gather waits for the second
    phase, after every thread's rows are done (the block's deferred seeds
    are listed in ``deferred[lo:hi]``, scratch of length N, ended by -1
    unless they fill it). ``boxes`` (scratch, two rows of six per block) takes each
    block's box of displacements for the rebuild test (:func:`_flag_rebuild`). Every seed's sum still runs
    in row order, so the result is bit for bit that of :func:`pair_forces`
    followed by :func:`walls_and_kick`, for any thread count.
    """
    n = pos.shape[0]
    # (at most half as many blocks as ``boxes`` has rows: the number of blocks changes no bit)
    nblock = max(1, min(nblock, n, boxes.shape[0] // 2))
    for b in prange(nblock):
        lo = b * n // nblock
        hi = (b + 1) * n // nblock
        nd = 0
        bxlo, bxhi, bylo, byhi, bzlo, bzhi = _empty_box()  # the block's box of displacements
        for i in range(lo, hi):
            own = _pair_row(
                i,
                pos,
                vel_pred,
                omega_pred,
                radius,
                inv_mass,
                inv_inertia,
                up_start,
                up_j,
                slot_on,
                flags,
                contact,
                p,
                dt_hist,
                err,
                records,
            )
            # the lower row lists partners in increasing order, and slots in seed order: its first
            # slot lies below row lo exactly when the lowest partner is below the block
            # (nothing lies below the first block: there the test is skipped, a branch always predicted)
            first = lo_start[i]
            if lo > 0 and first < lo_start[i + 1] and lo_slot[first] < up_start[lo]:
                deferred[lo + nd] = i
                nd += 1
            else:
                ex, ey, ez = _gather_kick(
                    i,
                    own,
                    pos,
                    vel,
                    omega,
                    vel_pred,
                    omega_pred,
                    radius,
                    inv_mass,
                    inv_inertia,
                    slot_on,
                    flags,
                    contact,
                    lo_start,
                    lo_slot,
                    wall_xi,
                    walls,
                    force,
                    torque,
                    floor_fz,
                    p,
                    (floor_z, floor_vz),
                    kick,
                    dt_hist,
                    drift,
                    pos_build,
                    err,
                    ext_force,
                    ext_torque,
                    records,
                )
                bxlo, bxhi, bylo, byhi, bzlo, bzhi = _grow_box(bxlo, bxhi, bylo, byhi, bzlo, bzhi, ex, ey, ez)
        if lo + nd < hi:
            deferred[lo + nd] = -1  # the end of this block's list
        _store_box(boxes, b, bxlo, bxhi, bylo, byhi, bzlo, bzhi)  # row nblock + b: its deferred seeds'
    if nblock == 1:  # the one block defers nothing: no second parallel region to launch
        _flag_rebuild_boxes(boxes, 1, p, err)
        return
    for b in prange(nblock):
        lo = b * n // nblock
        hi = (b + 1) * n // nblock
        dxlo, dxhi, dylo, dyhi, dzlo, dzhi = _empty_box()  # the box of the block's deferred seeds
        for q in range(lo, hi):
            if deferred[q] < 0:
                break
            i = deferred[q]
            own = _own_sum(i, up_start, slot_on, contact, radius[i], records)
            ex, ey, ez = _gather_kick(
                i,
                own,
                pos,
                vel,
                omega,
                vel_pred,
                omega_pred,
                radius,
                inv_mass,
                inv_inertia,
                slot_on,
                flags,
                contact,
                lo_start,
                lo_slot,
                wall_xi,
                walls,
                force,
                torque,
                floor_fz,
                p,
                (floor_z, floor_vz),
                kick,
                dt_hist,
                drift,
                pos_build,
                err,
                ext_force,
                ext_torque,
                records,
            )
            dxlo, dxhi, dylo, dyhi, dzlo, dzhi = _grow_box(dxlo, dxhi, dylo, dyhi, dzlo, dzhi, ex, ey, ez)
        _store_box(boxes, nblock + b, dxlo, dxhi, dylo, dyhi, dzlo, dzhi)
    _flag_rebuild_boxes(boxes, 2 * nblock, p, err)


@njit(cache=True, error_model="numpy")
def _flag_rebuild_boxes(box, rows, p, err):
    """:func:`_flag_rebuild` for the union of the boxes in the first ``rows`` rows of ``box`` (``xlo, xhi, ylo,
    yhi, zlo, zhi``). A plain serial loop: inside a parallel kernel ``np.min`` of an array would
    be compiled as a parallel reduction of its own, one more thread launch per step for each."""
    xlo, xhi, ylo, yhi, zlo, zhi = _empty_box()
    for r in range(rows):
        xlo = min(xlo, box[r, BOX_XLO])
        xhi = max(xhi, box[r, BOX_XHI])
        ylo = min(ylo, box[r, BOX_YLO])
        yhi = max(yhi, box[r, BOX_YHI])
        zlo = min(zlo, box[r, BOX_ZLO])
        zhi = max(zhi, box[r, BOX_ZHI])
    _flag_rebuild(xlo, xhi, ylo, yhi, zlo, zhi, p, err)


@njit(cache=True, error_model="numpy", inline="always")
def _empty_box():
    """A box of displacements ``(xlo, xhi, ylo, yhi, zlo, zhi)`` [m] holding no point."""
    return math.inf, -math.inf, math.inf, -math.inf, math.inf, -math.inf


@njit(cache=True, error_model="numpy", inline="always")
def _grow_box(xlo, xhi, ylo, yhi, zlo, zhi, ex, ey, ez):
    """The box grown to hold the displacement ``(ex, ey, ez)`` (scalars in and out: a tuple
    carried through the loop and indexed was slower, ``docs/decisions.md``)."""
    return min(xlo, ex), max(xhi, ex), min(ylo, ey), max(yhi, ey), min(zlo, ez), max(zhi, ez)


@njit(cache=True, error_model="numpy", inline="always")
def _store_box(box, row, xlo, xhi, ylo, yhi, zlo, zhi):
    """Row ``row`` of ``box`` (columns ``BOX_*``) set to the box ``[xlo, xhi] x [ylo, yhi] x [zlo, zhi]``."""
    box[row, BOX_XLO] = xlo
    box[row, BOX_XHI] = xhi
    box[row, BOX_YLO] = ylo
    box[row, BOX_YHI] = yhi
    box[row, BOX_ZLO] = zlo
    box[row, BOX_ZHI] = zhi


@njit(cache=True, error_model="numpy", inline="always")
def store_pair(i, a, b, ax, ay, az, bx, by, bz):
    """Row i of two (N, 3) arrays: ``a[i] = (ax, ay, az)``, ``b[i] = (bx, by, bz)``."""
    a[i, 0] = ax
    a[i, 1] = ay
    a[i, 2] = az
    b[i, 0] = bx
    b[i, 1] = by
    b[i, 2] = bz


@njit(cache=True, error_model="numpy", inline="always")
def _half_kick_predict_drift(vx, vy, vz, wx, wy, wz, ax, ay, az, bx, by, bz, dt):
    """A seed's first half-step of velocity Verlet, given ``a dt/2`` and ``alpha dt/2``:
    ``v += a dt/2``, the predicted ``v + a dt/2`` (and the same for ``w``), the drift ``v dt``.
    Returns the new ``v``, ``w``, the predicted ``v``, ``w`` and the drift [m]. The one definition used
    by :func:`kick_drift` and the fused drift of :func:`_gather_kick`, so both give the same bits.
    Scalars in and out: the caller reads a seed's state once and writes it once."""
    vx += ax
    vy += ay
    vz += az
    wx += bx
    wy += by
    wz += bz
    return (vx, vy, vz, wx, wy, wz, vx + ax, vy + ay, vz + az, wx + bx, wy + by, wz + bz, vx * dt, vy * dt, vz * dt)


@njit(cache=True, error_model="numpy", parallel=True)
def kick_drift(pos, vel, omega, vel_pred, omega_pred, force, torque, inv_mass, inv_inertia, g, dt):
    """First half of velocity Verlet: ``v += a dt/2``, ``w += alpha dt/2``, ``x += v dt``.

    Also predicts the end-of-step velocities ``v + a dt/2`` (``vel_pred``,
    ``omega_pred``) for the dashpots: damping with the half-step velocity
    instead would lag by dt/2 and make the restitution error first order in
    dt (about 1 % at 100 steps per contact); the prediction makes it second
    order.
    """
    h = 0.5 * dt
    for i in prange(pos.shape[0]):
        im = inv_mass[i]
        ii = inv_inertia[i]
        vx, vy, vz, wx, wy, wz, qx, qy, qz, rx, ry, rz, sx, sy, sz = _half_kick_predict_drift(
            vel[i, 0],
            vel[i, 1],
            vel[i, 2],
            omega[i, 0],
            omega[i, 1],
            omega[i, 2],
            force[i, 0] * im * h,
            force[i, 1] * im * h,
            (force[i, 2] * im - g) * h,
            torque[i, 0] * ii * h,
            torque[i, 1] * ii * h,
            torque[i, 2] * ii * h,
            dt,
        )
        store_pair(i, vel, omega, vx, vy, vz, wx, wy, wz)
        store_pair(i, vel_pred, omega_pred, qx, qy, qz, rx, ry, rz)
        pos[i, 0] += sx
        pos[i, 1] += sy
        pos[i, 2] += sz
