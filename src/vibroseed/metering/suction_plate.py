"""The suction plate: an external force-and-contact provider of the engine.

The rotating plate, its holes and the forces they exert, plugged into the engine through its
seam for external forces (:mod:`vibroseed.engine.external`): the arrays
:class:`SuctionPlateArrays`, the kernel :func:`suction_forces` registered for them, and the
provider :class:`SuctionPlate` that the engine holds (:meth:`vibroseed.engine.Engine.set_external`).
The physics is documented in :mod:`vibroseed.metering.airflow` and the parameter vector ``S``
is built there. Per step (:func:`suction_forces`):

1. the holes in the bed patch with vacuum on are found from the plate's
   rotation (``active_holes``);
2. for each, the nearest seed in front of it and its gap ``s`` (seed surface
   to the hole's centre, or to its rim: ``suction.gap_measure``) decide the hole's air flow ``Q(s)`` and the
   pressure force on that seed (orifice and seed gap as two restrictions in
   series, :func:`hole_flow`);
3. every seed near an open hole is dragged by the hole's sink flow, scaled by
   ``Q(s)`` (a hole holding a seed passes little air), with the analytic sink
   field or one interpolated from a grid;
4. the plate's surface is a contact wall (the seed–plate law; its own
   tangential spring per seed); over a hole's mouth the seed rests on the
   mouth's rim (the circle of diameter d_seal), which seats it. Where the
   plate's body is a mesh (``S_BODY``; ``suction.body``), the mesh walls make
   these contacts instead, the holes being mouths in the mesh
   (:mod:`vibroseed.engine.mesh_walls`): the same rule on the mesh's surface.

The result goes into ``ext_force``/``ext_torque``, which the force kernel
adds to each seed's contact forces. Files and figures draw the plate from its
:class:`PlateDescription`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numba import njit, prange
from numba.extending import overload

from vibroseed.engine import params as P
from vibroseed.engine.codes import ERR_CODE, ERR_OVERLAP, ERR_PARTNER, ERR_SEED, WALL_PLATE, wall_partner
from vibroseed.engine.contact_laws import contact_force, has_rolling, pair_law, rolling_torque
from vibroseed.engine.external import ExternalProvider, external_forces, is_arrays_of, register_provider
from vibroseed.engine.forces import store_pair
from vibroseed.engine.mesh_walls import rim_offset
from vibroseed.engine.neighbors import XI_COLUMNS, XI_COLUMNS_ROLLING, XI_ROLLING
from vibroseed.engine.space import SPHERE_INERTIA_FACTOR

# plate types
PLATE_NONE = 0
PLATE_VERTICAL = 1  # vertical disc (drum rim) turning about a horizontal axis along y
PLATE_HORIZONTAL = 2  # horizontal plate above the tray turning about a vertical axis

# layout of the suction parameter vector S
S_TYPE = 0
S_RADIUS = 1  # pitch radius of the holes (and the disc's rim radius) [m]
S_WIDTH = 2  # vertical disc: rim width along y [m]
S_HOLES = 3  # number of holes on the pitch circle
S_OMEGA = 4  # angular speed [rad/s]
S_THETA0 = 5  # angle of hole 0 at t = 0 [rad] (0 = over the pick-up point)
S_XC = 6  # pick-up point (where the hole path is lowest / crosses the patch centre) [m]
S_YC = 7
S_ZLOW = 8  # height of the hole mouths at the pick-up point [m]
S_THETA_ON = 9  # vacuum starts [rad] (angles from the pick-up point, in the turning direction)
S_THETA_OFF = 10  # vacuum cut off [rad]
S_DP = 11  # vacuum (pressure difference) [Pa]
S_RHO = 12  # air density [kg/m^3]
S_MU = 13  # air dynamic viscosity [Pa s]
S_ORIFICE = 14  # discharge coefficient times throat area, C_d A_h [m^2]
S_CG = 15  # contraction coefficient of the seed gap curtain
S_DSEAL = 16  # diameter of the circle on which a seed seals the hole [m]
S_ASEAL = 17  # its area [m^2]
S_LEAK = 18  # smallest effective gap of a seated seed [m]
S_REACH = 19  # no drag beyond this distance from a hole [m]
S_SINK_A2 = 20  # a^2 of the regularised sink u = Q / (2 pi (rho^2 + a^2)) [m^2]
S_FIELD = 21  # 0 analytic sink field, 1 gridded field
S_GRID_Q = 22  # flow rate [m^3/s] the gridded field was computed for
S_EXIT = 23  # hand-over angle [rad]: the vacuum ends there, before the path leaves the patch
S_ZSKIP = 24  # seeds below this height reach neither a hole's air flow nor the plate [m]
S_BODY = 25  # 1: the plate's body is a mesh (its surface and mouths touch the seeds there), 0: analytic
S_RIM2 = 26  # the seed's gap is sqrt(d^2 + S_RIM2) - r: 0 from the hole's centre, (d_seal/2)^2 from its rim [m^2]
S_VISC = 27  # viscous resistance of the gap, kappa mu / (pi d_seal) [Pa s / m]; 0 = an inviscid curtain
S_SIZE = 28

#: most holes in the patch at once
MAX_ACTIVE = 32
#: columns of the active-hole buffer
H_X, H_Y, H_Z, H_NX, H_NY, H_NZ, H_ID, H_SEED, H_GAP, H_Q, H_FP, H_THETA, H_VAC = range(13)
H_COLUMNS = 13


@njit(cache=True)
def _wrap_angle(a):
    two_pi = 2.0 * math.pi
    return (a + math.pi) - two_pi * math.floor((a + math.pi) / two_pi) - math.pi


@njit(cache=True)
def hole_pose(S, theta):
    """Hole mouth position, outward normal (into the air/bed side) and velocity at angle theta."""
    R = S[S_RADIUS]
    om = S[S_OMEGA]
    st = math.sin(theta)
    ct = math.cos(theta)
    if S[S_TYPE] == PLATE_VERTICAL:
        # axis along y at (xc, zlow + R); the hole at theta from the bottom
        return (S[S_XC] + R * st, S[S_YC], S[S_ZLOW] + R * (1.0 - ct), st, 0.0, -ct, R * om * ct, 0.0, R * om * st)
    # horizontal plate, vertical axis at (xc, yc + R), holes on its underside
    return (S[S_XC] + R * st, S[S_YC] + R * (1.0 - ct), S[S_ZLOW], 0.0, 0.0, -1.0, R * om * ct, R * om * st, 0.0)


@njit(cache=True)
def active_holes(S, t, lx, ly, holes):
    """Fill ``holes`` with the holes over the patch, on the plate's near half (``H_VAC`` = 1 where the vacuum is on);
    returns their count (at most ``holes.shape[0]``)."""
    n = int(S[S_HOLES])
    k = 0
    for h in range(n):
        theta = _wrap_angle(S[S_THETA0] + S[S_OMEGA] * t - 2.0 * math.pi * h / n)
        x, y, z, nx, ny, nz, vx, vy, vz = hole_pose(S, theta)
        if abs(x - S[S_XC]) > 0.5 * lx or abs(y - S[S_YC]) > 0.5 * ly:
            continue  # beyond the pick-up zone
        if math.cos(theta) <= 0.0:
            continue  # the far half of the plate (a vertical disc's top, 2 R above the bed)
        if k == holes.shape[0]:
            break
        holes[k, H_X] = x
        holes[k, H_Y] = y
        holes[k, H_Z] = z
        holes[k, H_NX] = nx
        holes[k, H_NY] = ny
        holes[k, H_NZ] = nz
        holes[k, H_ID] = h
        holes[k, H_THETA] = theta
        # vacuum within its angles, and only until the hand-over angle: there its seeds leave the
        # DEM (vibroseed.metering.metering_run), before the hole reaches the patch's edge, where its mouth goes
        holes[k, H_VAC] = 1.0 if S[S_THETA_ON] <= theta < min(S[S_THETA_OFF], S[S_EXIT]) else 0.0

        k += 1
    return k


@njit(cache=True)
def hole_flow(S, gap):
    """Air flow Q [m^3/s] through a hole whose nearest seed leaves a gap ``gap`` [m], and the
    pressure force [N] on that seed.

    Orifice (``C_d A_h``) and the curtain between the seal circle and the seed
    (``C_g pi d_seal s``) in series: ``A_eff = (A_o^-2 + A_g^-2)^(-1/2)``,
    ``Q = A_eff sqrt(2 dP / rho)``, and the pressure drop across the gap,
    ``dP_g = dP (A_eff / A_g)^2``, acts on the seal area: ``F = dP_g A_seal``.
    ``s -> 0``: ``F -> dP A_seal`` (sealed; ``s`` is held at least at the
    leak gap). ``s -> inf``: ``Q -> C_d A_h sqrt(2 dP/rho)``, ``F -> 0``.

    With a viscous gap (``S_VISC = kappa mu / (pi d_seal)`` > 0, ``suction.gap_viscous``) the
    gap also drops ``b Q``, ``b = S_VISC / s^2`` (Stokes flow through a slit of width ``s``:
    Hasimoto 1958 gives ``kappa = 32 / pi`` for a slit in a thin wall):
    ``dP = rho Q^2 / (2 A_eff^2) + b Q``, solved for ``Q`` in the form that keeps its digits;
    the seed then takes ``dP`` less the throat's drop ``rho Q^2 / (2 A_o^2)``.
    """
    s = max(gap, S[S_LEAK])
    ao = S[S_ORIFICE]
    ag = S[S_CG] * math.pi * S[S_DSEAL] * s
    aeff = 1.0 / math.sqrt(1.0 / (ao * ao) + 1.0 / (ag * ag))
    if S[S_VISC] == 0.0:
        q = aeff * math.sqrt(2.0 * S[S_DP] / S[S_RHO])
        ratio = aeff / ag
        return q, S[S_DP] * ratio * ratio * S[S_ASEAL]
    # with the gap's viscous drop b Q (b = kappa mu / (pi d_seal s^2)):
    # dP = rho Q^2 / (2 A_eff^2) + b Q, and the gap takes all of it but the throat's share
    a_q = 0.5 * S[S_RHO] / (aeff * aeff)
    b_q = S[S_VISC] / (s * s)
    q = 2.0 * S[S_DP] / (b_q + math.sqrt(b_q * b_q + 4.0 * a_q * S[S_DP]))
    dp_gap = S[S_DP] - 0.5 * S[S_RHO] * q * q / (ao * ao)
    return q, dp_gap * S[S_ASEAL]


@njit(cache=True)
def drag_coefficient(re):
    """Sphere drag: Schiller & Naumann (1933), C_D = 24/Re (1 + 0.15 Re^0.687) for Re < 1000,
    0.44 above (Newton regime)."""
    if re <= 0.0:
        return 0.0
    if re < 1000.0:
        return 24.0 / re * (1.0 + 0.15 * re**0.687)
    return 0.44


@njit(cache=True)
def sink_velocity(S, q, ax, rad):
    """Analytic air velocity (axial, radial) [m/s] at axial distance ``ax`` in front of the hole
    and radial distance ``rad`` from its axis: a point sink on a wall drawing ``q`` through a
    hemisphere, ``|u| = q / (2 pi (rho^2 + a^2))`` towards the hole, regularised by
    ``a^2 = A_h / (2 pi)`` so that ``u(0) = q / A_h``. Negative = towards the hole/axis."""
    r2 = ax * ax + rad * rad
    if r2 == 0.0:
        return -q / (2.0 * math.pi * S[S_SINK_A2]), 0.0
    mag = q / (2.0 * math.pi * (r2 + S[S_SINK_A2]))
    r = math.sqrt(r2)
    return -mag * ax / r, -mag * rad / r


@njit(cache=True)
def grid_velocity(S, q, ax, rad, g_ax, g_rad, g_ua, g_ur):
    """Air velocity from a gridded field (regular axial x radial grid, computed for flow
    ``S[S_GRID_Q]``), bilinearly interpolated and scaled by ``q / S[S_GRID_Q]``; zero outside."""
    na = g_ax.shape[0]
    nr = g_rad.shape[0]
    if ax < g_ax[0] or ax > g_ax[na - 1] or rad < g_rad[0] or rad > g_rad[nr - 1]:
        return 0.0, 0.0
    fa = (ax - g_ax[0]) / (g_ax[1] - g_ax[0])
    fr = (rad - g_rad[0]) / (g_rad[1] - g_rad[0])
    ia = min(int(fa), na - 2)
    ir = min(int(fr), nr - 2)
    wa = fa - ia
    wr = fr - ir
    scale = q / S[S_GRID_Q]
    ua = (
        (1 - wa) * (1 - wr) * g_ua[ia, ir]
        + wa * (1 - wr) * g_ua[ia + 1, ir]
        + (1 - wa) * wr * g_ua[ia, ir + 1]
        + wa * wr * g_ua[ia + 1, ir + 1]
    )
    ur = (
        (1 - wa) * (1 - wr) * g_ur[ia, ir]
        + wa * (1 - wr) * g_ur[ia + 1, ir]
        + (1 - wa) * wr * g_ur[ia, ir + 1]
        + wa * wr * g_ur[ia + 1, ir + 1]
    )
    return ua * scale, ur * scale


@njit(cache=True, inline="always")
def _image(d, l, periodic):
    if periodic:
        if d > 0.5 * l:
            return d - l
        if d < -0.5 * l:
            return d + l
    return d


@njit(cache=True)
def _plate_surface(S, x, y, z, lx, periodic):
    """Distance from a point to the plate's solid, the outward normal, and the plate's
    surface velocity at the nearest point. Vertical disc: a cylinder of radius R and width W
    about an axis along y (edges included), its arc over the patch repeated periodically;
    horizontal plate: the half-space above z_low."""
    om = S[S_OMEGA]
    if S[S_TYPE] == PLATE_VERTICAL:
        R = S[S_RADIUS]
        dz = z - (S[S_ZLOW] + R)
        dy = y - S[S_YC]
        dx = _image(x - S[S_XC], lx, periodic)  # the rim's arc over the patch, repeated
        rho = math.sqrt(dx * dx + dz * dz)
        ux, uz = (dx / rho, dz / rho) if rho > 0.0 else (0.0, -1.0)
        er = rho - R
        ea = abs(dy) - 0.5 * S[S_WIDTH]
        sy = 1.0 if dy >= 0.0 else -1.0
        if er > 0.0 and ea > 0.0:
            d = math.sqrt(er * er + ea * ea)
            nx, ny, nz = ux * er / d, sy * ea / d, uz * er / d
        elif er > ea:
            d = er
            nx, ny, nz = ux, 0.0, uz
        else:
            d = ea
            nx, ny, nz = 0.0, sy, 0.0
        # surface point relative to the axis, and omega x r with omega = -Om e_y
        cx = ux * min(rho, R)
        cz = uz * min(rho, R)
        return d, nx, ny, nz, -om * cz, 0.0, om * cx
    d = S[S_ZLOW] - z
    cx = _image(x - S[S_XC], lx, periodic)
    cy = y - (S[S_YC] + S[S_RADIUS])
    return d, 0.0, 0.0, -1.0, -om * cy, om * cx, 0.0


@njit(cache=True)
def plate_velocity(S, x, y, z):
    """The plate's velocity [m/s] at a point of it [m]: ``Omega x (x - a)`` with ``Omega = -Om e_y``
    about the vertical disc's axis ``a = (xc, ., z_low + R)``, or ``Om e_z`` about the
    horizontal plate's ``a = (xc, yc + R, .)``."""
    om = S[S_OMEGA]
    if S[S_TYPE] == PLATE_VERTICAL:
        return -om * (z - (S[S_ZLOW] + S[S_RADIUS])), 0.0, om * (x - S[S_XC])
    return -om * (y - (S[S_YC] + S[S_RADIUS])), om * (x - S[S_XC]), 0.0


@njit(cache=True, inline="always")
def _forget_plate_spring(plate_xi, i):
    """Seed i's springs on the plate (tangential, and rolling where kept) set to zero, column by
    column (a loop over the columns would become a call to ``memset``, which makes the loop around
    it keep its values on the stack: :func:`vibroseed.engine.forces._forget_wall_spring`)."""
    plate_xi[i, 0] = 0.0
    plate_xi[i, 1] = 0.0
    plate_xi[i, 2] = 0.0
    if plate_xi.shape[1] > XI_COLUMNS:
        plate_xi[i, XI_ROLLING] = 0.0
        plate_xi[i, XI_ROLLING + 1] = 0.0
        plate_xi[i, XI_ROLLING + 2] = 0.0


@njit(cache=True, parallel=True)
def suction_forces(
    pos,
    vel_pred,
    omega_pred,
    radius,
    inv_mass,
    p,
    S,
    t,
    holes,
    g_ax,
    g_rad,
    g_ua,
    g_ur,
    ext_force,
    ext_torque,
    plate_xi,
    dt_hist,
    err,
):
    """Suction and plate-contact force and torque on every seed at time t (see module doc).

    ``holes`` (MAX_ACTIVE x H_COLUMNS) receives the active holes with their nearest seed,
    gap, flow and pressure force; returns how many there are.
    """
    n = pos.shape[0]
    lx = p[P.LX]
    ly = p[P.LY]
    periodic = p[P.PERIODIC] > 0.0
    nh = active_holes(S, t, lx, ly, holes)
    z_low = S[S_ZSKIP]  # all but the top of the bed is skipped
    # the seed's gap from the hole's centre (S_RIM2 = 0: the sum is d^2 exactly) or from the
    # seal circle: sqrt(d^2 + (d_seal/2)^2), the distance from the seed's centre to the rim's
    # points (exact on the axis, their root mean square off it)
    rim2 = S[S_RIM2]
    # nearest seed in front of each hole, its gap, the hole's flow and pressure force
    for k in range(nh):
        best = -1
        best_gap = 1e300
        for i in range(n):
            if pos[i, 2] < z_low:
                continue
            dx = _image(pos[i, 0] - holes[k, H_X], lx, periodic)
            dy = _image(pos[i, 1] - holes[k, H_Y], ly, periodic)
            dz = pos[i, 2] - holes[k, H_Z]
            if dx * holes[k, H_NX] + dy * holes[k, H_NY] + dz * holes[k, H_NZ] <= 0.0:
                continue  # behind the plate's surface plane at the hole
            gap = math.sqrt(dx * dx + dy * dy + dz * dz + rim2) - radius[i]
            if gap < best_gap:
                best_gap = gap
                best = i
        q, fp = hole_flow(S, best_gap)
        vac = holes[k, H_VAC]
        holes[k, H_SEED] = best
        holes[k, H_GAP] = best_gap
        holes[k, H_Q] = q * vac
        holes[k, H_FP] = fp * vac if best >= 0 else 0.0
    rho_air = S[S_RHO]
    mu_air = S[S_MU]
    reach = S[S_REACH]
    gridded = S[S_FIELD] > 0.0
    law = pair_law(p, P.SEED_PLATE_LAW)
    clamp = p[P.CLAMP] > 0.0
    maxov = p[P.MAX_OVERLAP]
    half_mouth = 0.5 * S[S_DSEAL]
    rolling = has_rolling(law)
    # the plate's angular velocity [rad/s]: -Om e_y (vertical disc) or Om e_z (horizontal plate)
    plate_wy = -S[S_OMEGA] if S[S_TYPE] == PLATE_VERTICAL else 0.0
    plate_wz = 0.0 if S[S_TYPE] == PLATE_VERTICAL else S[S_OMEGA]
    body = S[S_BODY] > 0.0  # the plate's surface and mouths are a mesh: its contacts are the mesh walls'
    for i in prange(n):
        if pos[i, 2] < z_low:
            if plate_xi[i, 0] != 0.0 or plate_xi[i, 1] != 0.0 or plate_xi[i, 2] != 0.0 or rolling:
                _forget_plate_spring(plate_xi, i)
            ext_force[i, 0] = 0.0
            ext_force[i, 1] = 0.0
            ext_force[i, 2] = 0.0
            ext_torque[i, 0] = 0.0
            ext_torque[i, 1] = 0.0
            ext_torque[i, 2] = 0.0
            continue
        r = radius[i]
        fx = 0.0
        fy = 0.0
        fz = 0.0
        tx = 0.0
        ty = 0.0
        tz = 0.0
        seat = -1  # the hole whose mouth the seed sits over (it rests on the mouth's rim)

        seat_rx = 0.0
        seat_ry = 0.0
        seat_rz = 0.0
        seat_ax = 0.0
        seat_rad = 0.0
        for k in range(nh):
            dx = _image(pos[i, 0] - holes[k, H_X], lx, periodic)
            dy = _image(pos[i, 1] - holes[k, H_Y], ly, periodic)
            dz = pos[i, 2] - holes[k, H_Z]
            d2 = dx * dx + dy * dy + dz * dz
            if d2 > reach * reach or d2 == 0.0:
                continue
            hx = holes[k, H_NX]
            hy = holes[k, H_NY]
            hz = holes[k, H_NZ]
            ax = dx * hx + dy * hy + dz * hz
            if ax <= 0.0:
                continue
            d = math.sqrt(d2)
            if int(holes[k, H_SEED]) == i:  # the pressure force, towards the hole's centre
                f = holes[k, H_FP] / d
                fx -= f * dx
                fy -= f * dy
                fz -= f * dz
            # sink-flow drag: air velocity at the seed centre, in (axial, radial) parts
            rx = dx - ax * hx
            ry = dy - ax * hy
            rz = dz - ax * hz
            rad = math.sqrt(rx * rx + ry * ry + rz * rz)
            if rad < half_mouth and ax < r:
                seat = k
                seat_rx = rx
                seat_ry = ry
                seat_rz = rz
                seat_ax = ax
                seat_rad = rad
            if gridded:
                ua, ur = grid_velocity(S, holes[k, H_Q], ax, rad, g_ax, g_rad, g_ua, g_ur)
            else:
                ua, ur = sink_velocity(S, holes[k, H_Q], ax, rad)
            uxa = ua * hx
            uya = ua * hy
            uza = ua * hz
            if rad > 0.0:
                uxa += ur * rx / rad
                uya += ur * ry / rad
                uza += ur * rz / rad
            wx = uxa - vel_pred[i, 0]
            wy = uya - vel_pred[i, 1]
            wz = uza - vel_pred[i, 2]
            w = math.sqrt(wx * wx + wy * wy + wz * wz)
            if w > 0.0:
                re = rho_air * w * 2.0 * r / mu_air
                c = 0.5 * rho_air * drag_coefficient(re) * math.pi * r * r * w
                fx += c * wx
                fy += c * wy
                fz += c * wz
        if body:
            store_pair(i, ext_force, ext_torque, fx, fy, fz, tx, ty, tz)
            continue
        # the plate's surface as a contact wall; over a hole's mouth, the mouth's rim instead
        if seat >= 0:
            hx = holes[seat, H_NX]
            hy = holes[seat, H_NY]
            hz = holes[seat, H_NZ]
            # seed centre minus the nearest rim point: axial part + (rad - a) along the radial unit
            ex, ey, ez, lx_, ly_, lz_ = rim_offset(seat_ax, seat_rx, seat_ry, seat_rz, seat_rad, half_mouth, hx, hy, hz)
            dist = math.sqrt(ex * ex + ey * ey + ez * ez)
            nx = ex / dist
            ny = ey / dist
            nz = ez / dist
            # the plate's velocity at the rim point touched
            swx, swy, swz = plate_velocity(
                S,
                holes[seat, H_X] + half_mouth * lx_,
                holes[seat, H_Y] + half_mouth * ly_,
                holes[seat, H_Z] + half_mouth * lz_,
            )
        else:
            dist, nx, ny, nz, swx, swy, swz = _plate_surface(S, pos[i, 0], pos[i, 1], pos[i, 2], lx, periodic)
        delta = r - dist
        if delta > 0.0:
            if delta > maxov * r:
                err[ERR_CODE] = ERR_OVERLAP
                err[ERR_SEED] = i
                err[ERR_PARTNER] = wall_partner(WALL_PLATE)
            wx = r * omega_pred[i, 0]
            wy = r * omega_pred[i, 1]
            wz = r * omega_pred[i, 2]
            vx = vel_pred[i, 0] - swx - (wy * nz - wz * ny)
            vy = vel_pred[i, 1] - swy - (wz * nx - wx * nz)
            vz = vel_pred[i, 2] - swz - (wx * ny - wy * nx)
            cfx, cfy, cfz, x0, x1, x2, fn = contact_force(
                law,
                nx,
                ny,
                nz,
                delta,
                vx,
                vy,
                vz,
                plate_xi[i, 0],
                plate_xi[i, 1],
                plate_xi[i, 2],
                clamp,
                dt_hist,
                r,
                0.0,  # the plate: a wall
                inv_mass,
                i,
                i,
            )
            plate_xi[i, 0] = x0
            plate_xi[i, 1] = x1
            plate_xi[i, 2] = x2
            fx += cfx
            fy += cfy
            fz += cfz
            tx -= r * (ny * cfz - nz * cfy)
            ty -= r * (nz * cfx - nx * cfz)
            tz -= r * (nx * cfy - ny * cfx)
            if rolling:  # against the plate's own rotation
                mx, my, mz, y0, y1, y2 = rolling_torque(
                    law,
                    nx,
                    ny,
                    nz,
                    omega_pred[i, 0],
                    omega_pred[i, 1] - plate_wy,
                    omega_pred[i, 2] - plate_wz,
                    fn,
                    r,
                    plate_xi[i, XI_ROLLING],
                    plate_xi[i, XI_ROLLING + 1],
                    plate_xi[i, XI_ROLLING + 2],
                    dt_hist,
                    inv_mass[i] / (SPHERE_INERTIA_FACTOR * r * r),
                    p[P.DT],
                )
                plate_xi[i, XI_ROLLING] = y0
                plate_xi[i, XI_ROLLING + 1] = y1
                plate_xi[i, XI_ROLLING + 2] = y2
                tx += mx
                ty += my
                tz += mz
        else:
            _forget_plate_spring(plate_xi, i)
        store_pair(i, ext_force, ext_torque, fx, fy, fz, tx, ty, tz)
    return nh


@dataclass(frozen=True)
class PlateDescription:
    """The suction plate as files and figures draw it: its public description, read from the
    parameter vector ``S`` (:func:`vibroseed.metering.airflow.pack`) by :meth:`from_params`.

    ``kind`` is ``"vertical"`` (a disc turning about a horizontal axis along y, its rim over
    the tray) or ``"horizontal"`` (a plate above the tray turning about a vertical axis).
    Lengths [m], angles [rad] from the pick-up point in the turning direction, ``omega``
    [rad/s]. ``params`` is the vector itself, for :func:`hole_pose` and for files that store it.
    """

    kind: str
    radius: float  # pitch radius of the holes (a vertical disc's rim radius) [m]
    width: float  # a vertical disc's rim width along y [m]
    holes: int  # holes on the pitch circle
    omega: float  # angular speed [rad/s]
    theta0: float  # angle of hole 0 at t = 0 [rad]
    xc: float  # pick-up point [m]
    yc: float
    z_low: float  # height of the hole mouths at the pick-up point [m]
    theta_on: float  # vacuum on from this angle [rad]
    theta_off: float  # vacuum cut off at this angle [rad]
    params: np.ndarray

    @classmethod
    def from_params(cls, S) -> PlateDescription | None:
        """The plate of the parameter vector ``S``, or None if ``S`` describes no plate."""
        S = np.asarray(S, dtype=np.float64)
        if S[S_TYPE] == PLATE_NONE:
            return None
        return cls(
            "vertical" if S[S_TYPE] == PLATE_VERTICAL else "horizontal",
            float(S[S_RADIUS]),
            float(S[S_WIDTH]),
            int(S[S_HOLES]),
            float(S[S_OMEGA]),
            float(S[S_THETA0]),
            float(S[S_XC]),
            float(S[S_YC]),
            float(S[S_ZLOW]),
            float(S[S_THETA_ON]),
            float(S[S_THETA_OFF]),
            S.copy(),
        )

    def hole_angles(self, t: float) -> np.ndarray:
        """Each hole's angle [rad] at time t [s], wrapped into [-pi, pi)."""
        th = self.theta0 + self.omega * t - 2.0 * math.pi * np.arange(self.holes) / self.holes
        return (th + math.pi) % (2.0 * math.pi) - math.pi

    def hole_positions(self, t: float) -> np.ndarray:
        """``(holes, 3)`` hole mouth positions [m] at time t [s]."""
        return np.array([hole_pose(self.params, a)[:3] for a in self.hole_angles(t)])

    def vacuum_on(self, t: float) -> np.ndarray:
        """1 for each hole under vacuum at time t [s] (within its angles), else 0."""
        th = self.hole_angles(t)
        return ((th >= self.theta_on) & (th <= self.theta_off)).astype(np.int64)


class SuctionPlateArrays(NamedTuple):
    """What the suction plate's kernel reads and writes each step (the engine passes it to
    :func:`vibroseed.engine.external.external_forces`, which selects :func:`suction_forces` by this type)."""

    params: np.ndarray  # the plate's parameter vector S (S_*)
    holes: np.ndarray  # (MAX_ACTIVE, H_COLUMNS) the active holes of this step
    grid_axial: np.ndarray  # gridded air field: axial coordinates [m]
    grid_radial: np.ndarray  # radial coordinates [m]
    grid_u_axial: np.ndarray  # axial air velocity [m/s]
    grid_u_radial: np.ndarray  # radial air velocity [m/s]
    ext_force: np.ndarray  # (N, 3) force on each seed [N]
    ext_torque: np.ndarray  # (N, 3) torque on each seed [N m]
    plate_xi: np.ndarray  # (N, 3) tangential spring of each seed on the plate [m]


@overload(external_forces, jit_options={"cache": True})
def _suction_plate_forces(ext, pos, vel_pred, omega_pred, radius, inv_mass, p, t, tray_z, tray_v, dt_hist, err):
    if not is_arrays_of(ext, SuctionPlateArrays):
        return None

    def impl(ext, pos, vel_pred, omega_pred, radius, inv_mass, p, t, tray_z, tray_v, dt_hist, err):
        suction_forces(
            pos,
            vel_pred,
            omega_pred,
            radius,
            inv_mass,
            p,
            ext.params,
            t,
            ext.holes,
            ext.grid_axial,
            ext.grid_radial,
            ext.grid_u_axial,
            ext.grid_u_radial,
            ext.ext_force,
            ext.ext_torque,
            ext.plate_xi,
            dt_hist,
            err,
        )

    return impl


#: the gridded air field's arrays when the analytic sink field is used (never read)
_NO_GRID = (np.zeros(2), np.zeros(2), np.zeros((2, 2)), np.zeros((2, 2)))

#: the provider's keys in the engine's state (the names vibroseed 0.2 used, so its checkpoints load)
_STATE_KEYS = ("suction_params", "holes", "ext_force", "ext_torque", "plate_xi")


@register_provider
class SuctionPlate(ExternalProvider):
    """The suction plate installed in an engine of ``n`` seeds: parameter vector ``params``
    (:func:`vibroseed.metering.airflow.pack`) and optionally a gridded air field
    ``grid = (axial, radial, u_axial, u_radial)`` ([m], [m], [m/s], [m/s]); without one the
    analytic sink field is used. ``rolling``: the seed–plate law has rolling resistance, so each
    seed keeps a rolling spring on the plate too (:func:`vibroseed.engine.params.has_rolling`)."""

    name = "suction_plate"

    def __init__(self, n: int, params, grid=None, rolling: bool = False):
        params = np.ascontiguousarray(params, dtype=np.float64)
        if params.shape != (S_SIZE,) or params[S_TYPE] == PLATE_NONE:
            raise ValueError(f"SuctionPlate: params must be a plate's vector of {S_SIZE} values (airflow.pack)")
        grid = _NO_GRID if grid is None else grid
        self._arrays = SuctionPlateArrays(
            params.copy(),
            np.zeros((MAX_ACTIVE, H_COLUMNS)),
            *(np.ascontiguousarray(a, dtype=np.float64).copy() for a in grid),
            np.zeros((n, 3)),
            np.zeros((n, 3)),
            np.zeros((n, XI_COLUMNS_ROLLING if rolling else XI_COLUMNS)),
        )

    @property
    def arrays(self) -> SuctionPlateArrays:
        return self._arrays

    def check_engine(self, eng) -> None:
        """The seeds' plate springs must have room for a rolling spring when the seed–plate
        law has rolling resistance."""
        need = XI_COLUMNS_ROLLING if P.has_rolling(eng.params, P.SEED_PLATE_LAW) else XI_COLUMNS
        if self._arrays.plate_xi.shape[1] < need:
            raise ValueError(
                "SuctionPlate: the seed-plate law has rolling resistance; make the plate with rolling=True"
            )

    def explain_overlap(self, eng, seeds: tuple[int, ...]) -> str | None:
        """The plate's doing when seeds touch it: the tray presses the bed against the plate."""
        lx, periodic = eng.params[P.LX], bool(eng.params[P.PERIODIC])
        S = self._arrays.params
        if S[S_BODY] > 0.0:
            return None  # the plate's body is a mesh: the mesh walls explain it
        touching = [
            i
            for i in range(eng.n)
            if _plate_surface(S, eng.pos[i, 0], eng.pos[i, 1], eng.pos[i, 2], lx, periodic)[0] < eng.radius[i]
        ]
        if not touching:
            return None
        return (
            f"{len(touching)} seeds touch the suction plate: the bed reaches the plate and the tray presses "
            "it against the plate. Raise suction.clearance (the hole mouth's height above the floor), or "
            "lower bed.seeds or vibration.amplitude"
        )

    @property
    def params(self) -> np.ndarray:
        """The parameter vector S (a view: the kernels read it)."""
        return self._arrays.params

    def state(self) -> dict[str, np.ndarray]:
        a = self._arrays
        st = dict(zip(_STATE_KEYS, (a.params, a.holes, a.ext_force, a.ext_torque, a.plate_xi), strict=True))
        for q, g in enumerate((a.grid_axial, a.grid_radial, a.grid_u_axial, a.grid_u_radial)):
            st[f"grid{q}"] = g
        return {k: v.copy() for k, v in st.items()}

    @classmethod
    def from_state(cls, st: dict) -> SuctionPlate:
        plate = cls.__new__(cls)
        c = [np.ascontiguousarray(st[k]).copy() for k in _STATE_KEYS]
        if len(c[0]) < S_SIZE:  # a vector saved before it had S_BODY (and later slots): an analytic plate
            c[0] = np.concatenate([c[0], np.zeros(S_SIZE - len(c[0]))])
        grid = [np.ascontiguousarray(st[f"grid{q}"]).copy() for q in range(4)]
        plate._arrays = SuctionPlateArrays(c[0], c[1], *grid, c[2], c[3], c[4])
        return plate

    def forget(self, seeds: np.ndarray) -> None:
        self._arrays.plate_xi[seeds] = 0.0
        self._arrays.ext_force[seeds] = 0.0
        self._arrays.ext_torque[seeds] = 0.0

    @property
    def description(self) -> PlateDescription:
        return PlateDescription.from_params(self._arrays.params)
