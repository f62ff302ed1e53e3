"""Contact force kernels: the linear viscoelastic law (paper eq. 1).

:func:`linear_viscoelastic` is the law for one contact. :func:`forces_and_kick`
walks each seed's *full* neighbour row (every partner, both ways round),
sums the contact forces and torques in registers, adds the tray walls and
gravity, and kicks the velocities. Each pair is thus evaluated twice, once
from each side, each side keeping its own copy of the tangential spring;
the two evaluations are exact mirror images in IEEE arithmetic (every
operation is negated or commuted, never reordered), so ``f_ji = -f_ij`` to
the last bit and momentum is conserved. No thread writes another seed's
memory and every sum runs in a fixed order, so results are identical for
any thread count.

Sign conventions: ``n`` points from the partner (seed j or the wall) to seed
i; ``v`` is the velocity of i's surface relative to the partner's at the
contact point; forces are those acting on seed i.
"""

from __future__ import annotations

import math

from numba import njit, prange

from . import params as P

ERR_NONE = 0
ERR_OVERLAP = 1
ERR_NAN = 2
ERR_RUNAWAY = 3


@njit(cache=True, inline="always")
def linear_viscoelastic(nx, ny, nz, delta, vx, vy, vz, xi0, xi1, xi2,
                        kn, cn, kt, ct, mu, clamp, dt_hist):
    """Force on seed i of one contact, and the updated tangential spring.

    ``f_n = kn delta - cn v_n`` along ``n`` (clamped at >= 0 if ``clamp``);
    ``f_t = -(kt xi + ct v_t)`` limited to ``mu |f_n|`` (Coulomb). The
    spring ``xi`` [m] is first turned into the current tangent plane (its
    length kept), then grown by ``v_t dt``; when the contact slides it is
    cut back so that ``kt |xi| = mu |f_n|`` (Cundall & Strack, Géotechnique
    29, 1979). Units: N/m, N s/m, m, m/s, N.

    Returns ``(fx, fy, fz, xi0, xi1, xi2)``.
    """
    vn = vx * nx + vy * ny + vz * nz
    fn = kn * delta - cn * vn
    if clamp and fn < 0.0:
        fn = 0.0
    tx = vx - vn * nx
    ty = vy - vn * ny
    tz = vz - vn * nz
    # rotate the stored spring into the tangent plane, keeping its length
    xin = xi0 * nx + xi1 * ny + xi2 * nz
    if xin != 0.0:
        old2 = xi0 * xi0 + xi1 * xi1 + xi2 * xi2
        xi0 -= xin * nx
        xi1 -= xin * ny
        xi2 -= xin * nz
        new2 = xi0 * xi0 + xi1 * xi1 + xi2 * xi2
        if new2 > 0.0:
            s = math.sqrt(old2 / new2)
            xi0 *= s
            xi1 *= s
            xi2 *= s
    xi0 += tx * dt_hist
    xi1 += ty * dt_hist
    xi2 += tz * dt_hist
    ftx = -(kt * xi0 + ct * tx)
    fty = -(kt * xi1 + ct * ty)
    ftz = -(kt * xi2 + ct * tz)
    ft2 = ftx * ftx + fty * fty + ftz * ftz
    fmax = mu * abs(fn)
    if ft2 > fmax * fmax:
        ft = math.sqrt(ft2)
        s = fmax / ft
        ftx *= s
        fty *= s
        ftz *= s
        xim = math.sqrt(xi0 * xi0 + xi1 * xi1 + xi2 * xi2)
        if kt > 0.0 and xim > 0.0:
            s = fmax / (kt * xim)
            xi0 *= s
            xi1 *= s
            xi2 *= s
    return fn * nx + ftx, fn * ny + fty, fn * nz + ftz, xi0, xi1, xi2


@njit(cache=True, inline="always")
def _wall(i, w, ux, uy, uz, delta, vel, omega, r, wall_vz, wall_xi, p, clamp, dt_hist):
    """One seed–wall contact (wall velocity (0, 0, wall_vz)); returns force and torque on i."""
    wx = r * omega[i, 0]
    wy = r * omega[i, 1]
    wz = r * omega[i, 2]
    vx = vel[i, 0] - (wy * uz - wz * uy)
    vy = vel[i, 1] - (wz * ux - wx * uz)
    vz = vel[i, 2] - wall_vz - (wx * uy - wy * ux)
    fx, fy, fz, x0, x1, x2 = linear_viscoelastic(
        ux, uy, uz, delta, vx, vy, vz,
        wall_xi[i, w, 0], wall_xi[i, w, 1], wall_xi[i, w, 2],
        p[P.SW_KN], p[P.SW_CN], p[P.SW_KT], p[P.SW_CT], p[P.SW_MU], clamp, dt_hist)
    wall_xi[i, w, 0] = x0
    wall_xi[i, w, 1] = x1
    wall_xi[i, w, 2] = x2
    tx = -r * (uy * fz - uz * fy)
    ty = -r * (uz * fx - ux * fz)
    tz = -r * (ux * fy - uy * fx)
    return fx, fy, fz, tx, ty, tz


@njit(cache=True, parallel=True)
def forces_and_kick(pos, vel, omega, vel_pred, omega_pred, radius, inv_mass, inv_inertia, nbr, nnbr,
                    pair_xi, pair_on, wall_xi, force, torque, floor_fz, p,
                    floor_z, floor_vz, kick, dt_hist, pos_build, err, ext_force, ext_torque, has_ext):
    """Each seed's contact forces (partners, then walls) and gravity, then a kick.

    Seed–seed contacts: slot ``(i, k)`` of the full list holds partner
    ``nbr[i, k]``, i's copy of the pair's tangential spring ``pair_xi`` and
    ``pair_on`` (1 while in contact). The spring is meaningful only while
    ``pair_on`` is set: a contact that opens just clears the flag and one
    that (re)starts zeroes the spring, so idle slots touch one byte, not 24
    (the bed is memory-bound at large N).

    ``force``/``torque`` receive the total contact force and torque on each
    seed (plus ``ext_force``/``ext_torque`` when ``has_ext``: suction and the
    suction plate, :mod:`vibroseed.engine.suction`); ``floor_fz`` the vertical force of the tray (floor and side walls)
    on it, whose sum with opposite sign drives a dynamic tray;
    velocities get ``v += (F/m - g e_z) * kick`` (``kick = dt/2``; 0 only
    evaluates forces). Dashpots use the predicted velocities ``vel_pred``,
    ``omega_pred``. Also checks for NaN and flags (``err[3] = 1``) when
    the next drift would take a seed more than skin/2 from where the list
    was built, so the list is rebuilt at this step boundary.
    """
    n = pos.shape[0]
    clamp = p[P.CLAMP] > 0.0
    walls = p[P.PERIODIC] == 0.0
    lx = p[P.LX]
    ly = p[P.LY]
    g = p[P.GRAVITY]
    dt = p[P.DT]
    maxov = p[P.MAX_OVERLAP]
    half_skin2 = (0.5 * p[P.SKIN]) ** 2
    periodic = not walls
    hx = 0.5 * lx
    hy = 0.5 * ly
    kn = p[P.SS_KN]
    cn = p[P.SS_CN]
    kt = p[P.SS_KT]
    ct = p[P.SS_CT]
    mu = p[P.SS_MU]
    for i in prange(n):
        fx = 0.0
        fy = 0.0
        fz = 0.0
        tx = 0.0
        ty = 0.0
        tz = 0.0
        ri = radius[i]
        for k in range(nnbr[i]):
            j = nbr[i, k]
            dx = pos[i, 0] - pos[j, 0]
            dy = pos[i, 1] - pos[j, 1]
            dz = pos[i, 2] - pos[j, 2]
            if periodic:
                if dx > hx:
                    dx -= lx
                elif dx < -hx:
                    dx += lx
                if dy > hy:
                    dy -= ly
                elif dy < -hy:
                    dy += ly
            rj = radius[j]
            rs = ri + rj
            r2 = dx * dx + dy * dy + dz * dz
            if r2 >= rs * rs:
                if pair_on[i, k]:
                    pair_on[i, k] = 0  # the contact opened: its spring is forgotten
                continue
            if not pair_on[i, k]:  # a new contact starts with a relaxed spring
                pair_on[i, k] = 1
                pair_xi[i, k, 0] = 0.0
                pair_xi[i, k, 1] = 0.0
                pair_xi[i, k, 2] = 0.0
            d = math.sqrt(r2)
            inv = 1.0 / d
            ux = dx * inv
            uy = dy * inv
            uz = dz * inv
            delta = rs - d
            if delta > maxov * min(ri, rj):
                err[0] = ERR_OVERLAP
                err[1] = i
                err[2] = j
            # contact-point velocity of i relative to j: v_i - v_j - (r_i w_i + r_j w_j) x n
            wx = ri * omega_pred[i, 0] + rj * omega_pred[j, 0]
            wy = ri * omega_pred[i, 1] + rj * omega_pred[j, 1]
            wz = ri * omega_pred[i, 2] + rj * omega_pred[j, 2]
            vx = vel_pred[i, 0] - vel_pred[j, 0] - (wy * uz - wz * uy)
            vy = vel_pred[i, 1] - vel_pred[j, 1] - (wz * ux - wx * uz)
            vz = vel_pred[i, 2] - vel_pred[j, 2] - (wx * uy - wy * ux)
            cfx, cfy, cfz, x0, x1, x2 = linear_viscoelastic(
                ux, uy, uz, delta, vx, vy, vz,
                pair_xi[i, k, 0], pair_xi[i, k, 1], pair_xi[i, k, 2],
                kn, cn, kt, ct, mu, clamp, dt_hist)
            pair_xi[i, k, 0] = x0
            pair_xi[i, k, 1] = x1
            pair_xi[i, k, 2] = x2
            fx += cfx
            fy += cfy
            fz += cfz
            # torque on i: (-r_i n) x f
            tx -= uy * cfz - uz * cfy
            ty -= uz * cfx - ux * cfz
            tz -= ux * cfy - uy * cfx
        r = radius[i]
        tx *= r
        ty *= r
        tz *= r
        # floor (normal +z), moving with the tray
        ffz = 0.0
        delta = r - (pos[i, 2] - floor_z)
        if delta > 0.0:
            if delta > maxov * r:
                err[0] = ERR_OVERLAP
                err[1] = i
                err[2] = -1
            wfx, wfy, wfz, wtx, wty, wtz = _wall(
                i, 0, 0.0, 0.0, 1.0, delta, vel_pred, omega_pred, r, floor_vz, wall_xi, p, clamp, dt_hist)
            fx += wfx
            fy += wfy
            fz += wfz
            tx += wtx
            ty += wty
            tz += wtz
            ffz = wfz
        elif wall_xi[i, 0, 0] != 0.0 or wall_xi[i, 0, 1] != 0.0 or wall_xi[i, 0, 2] != 0.0:
            wall_xi[i, 0, 0] = 0.0
            wall_xi[i, 0, 1] = 0.0
            wall_xi[i, 0, 2] = 0.0
        if walls:  # four side walls (normals inwards), moving vertically with the tray
            for w in range(1, 5):
                if w == 1:
                    ux, uy, delta = 1.0, 0.0, r - pos[i, 0]
                elif w == 2:
                    ux, uy, delta = -1.0, 0.0, r - (lx - pos[i, 0])
                elif w == 3:
                    ux, uy, delta = 0.0, 1.0, r - pos[i, 1]
                else:
                    ux, uy, delta = 0.0, -1.0, r - (ly - pos[i, 1])
                if delta > 0.0:
                    if delta > maxov * r:
                        err[0] = ERR_OVERLAP
                        err[1] = i
                        err[2] = -1 - w
                    wfx, wfy, wfz, wtx, wty, wtz = _wall(
                        i, w, ux, uy, 0.0, delta, vel_pred, omega_pred, r, floor_vz, wall_xi, p,
                        clamp, dt_hist)
                    fx += wfx
                    fy += wfy
                    fz += wfz
                    tx += wtx
                    ty += wty
                    tz += wtz
                    ffz += wfz
                else:
                    wall_xi[i, w, 0] = 0.0
                    wall_xi[i, w, 1] = 0.0
                    wall_xi[i, w, 2] = 0.0
        floor_fz[i] = ffz
        if has_ext:
            fx += ext_force[i, 0]
            fy += ext_force[i, 1]
            fz += ext_force[i, 2]
            tx += ext_torque[i, 0]
            ty += ext_torque[i, 1]
            tz += ext_torque[i, 2]
        force[i, 0] = fx
        force[i, 1] = fy
        force[i, 2] = fz
        torque[i, 0] = tx
        torque[i, 1] = ty
        torque[i, 2] = tz
        im = inv_mass[i]
        ii = inv_inertia[i]
        ax = fx * im
        ay = fy * im
        az = fz * im - g
        vel[i, 0] += ax * kick
        vel[i, 1] += ay * kick
        vel[i, 2] += az * kick
        omega[i, 0] += tx * ii * kick
        omega[i, 1] += ty * ii * kick
        omega[i, 2] += tz * ii * kick
        if not (math.isfinite(vel[i, 0] + vel[i, 1] + vel[i, 2] + pos[i, 0] + pos[i, 1] + pos[i, 2])):
            err[0] = ERR_NAN
            err[1] = i
        # the next drift, and where it takes the seed relative to the list's build position
        h = 0.5 * dt
        sx = (vel[i, 0] + ax * h) * dt
        sy = (vel[i, 1] + ay * h) * dt
        sz = (vel[i, 2] + az * h) * dt
        if sx * sx + sy * sy + sz * sz > half_skin2:
            err[0] = ERR_RUNAWAY
            err[1] = i
        ex = pos[i, 0] + sx - pos_build[i, 0]
        ey = pos[i, 1] + sy - pos_build[i, 1]
        ez = pos[i, 2] + sz - pos_build[i, 2]
        if ex * ex + ey * ey + ez * ez > half_skin2:
            err[3] = 1


@njit(cache=True, parallel=True)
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
        ax = force[i, 0] * im * h
        ay = force[i, 1] * im * h
        az = (force[i, 2] * im - g) * h
        bx = torque[i, 0] * ii * h
        by = torque[i, 1] * ii * h
        bz = torque[i, 2] * ii * h
        vel[i, 0] += ax
        vel[i, 1] += ay
        vel[i, 2] += az
        omega[i, 0] += bx
        omega[i, 1] += by
        omega[i, 2] += bz
        vel_pred[i, 0] = vel[i, 0] + ax
        vel_pred[i, 1] = vel[i, 1] + ay
        vel_pred[i, 2] = vel[i, 2] + az
        omega_pred[i, 0] = omega[i, 0] + bx
        omega_pred[i, 1] = omega[i, 1] + by
        omega_pred[i, 2] = omega[i, 2] + bz
        pos[i, 0] += vel[i, 0] * dt
        pos[i, 1] += vel[i, 1] * dt
        pos[i, 2] += vel[i, 2] * dt
