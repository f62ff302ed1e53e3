"""Triangle-mesh walls with prescribed motion: an external force provider (issue 24).

A :class:`MeshWall` is a rigid triangle mesh (a tray with sloped sides, a guide, a hopper, a
drum) with its own contact law and its own motion: a translation along any direction as a sine
(amplitude, frequency, phase), a rotation about any axis through any point at a constant speed,
their superposition, and optionally the tray's vertical motion on top (a mesh tray vibrates
with the tray, like the analytic floor). :class:`MeshWalls`, the provider, holds the meshes of a
scenario and adds their contact forces to the seeds through the engine's external-force seam
(:mod:`vibroseed.engine.external`); a bed without meshes never runs this code.

Each step, for each mesh:

1. its pose at ``t`` (:func:`mesh_poses`): rotation ``R``, translation ``T``, their rates;
2. each seed's centre in the mesh's own frame, ``b = p0 + R^T (x - p0 - T)`` (a mesh that does
   not turn: ``b = x - T``), which finds its cell of the mesh's grid
   (:func:`~vibroseed.engine.triangles.triangle_grid`, built once: the mesh is rigid);
3. the closest point of every triangle listed there (:mod:`vibroseed.engine.triangles`), the
   touched features, and the rules that keep one contact per real contact;
4. the contact law on each, with the wall's exact velocity at the contact point,
   ``V_T + Omega x R (q - p0)``; force on the seed, torque ``-r u x f`` (and the rolling
   resistance against ``omega - Omega``).

A contact's tangential (and rolling) history is kept in one of :data:`MAX_MESH_CONTACTS` slots
per seed, matched from step to step by its normal (the slot on the same mesh whose last normal is
nearest, within 60 degrees): a seed sliding from one triangle onto the next, or over an edge,
keeps its spring. Forces are summed per seed in the grid's fixed triangle order, so results are
the same for any thread count.

The overlap of a seed with a flat mesh is computed as the analytic plane's: for a horizontal
mesh at rest on the tray, ``r - ((z - z_tray) - z_mesh)`` with the same tray height, so the
mesh floor and the analytic floor give the same forces (``tests/test_mesh_walls.py``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property
from typing import NamedTuple

import numba
import numpy as np
from numba import njit, prange
from numba.extending import overload

from . import params as P
from .codes import (
    ERR_CODE,
    ERR_ESCAPED,
    ERR_MESH,
    ERR_OVERLAP,
    ERR_PARTNER,
    ERR_SEED,
    ERR_SIZE,
    WALL_MESH,
    wall_partner,
)
from .contact_laws import PAIR_SIZE, contact_force, dot3, has_rolling, pair_law, rolling_torque
from .external import ExternalProvider, external_forces, is_arrays_of, register_provider
from .forces import store_pair
from .space import SPHERE_INERTIA_FACTOR
from .tray import prescribed_motion
from .triangles import (
    GEOMETRY_SIZE,
    KIND_EDGE,
    KIND_FACE,
    KIND_VERTEX,
    MeshError,
    closest_point_of,
    feature_kind,
    grid_cell,
    mesh_topology,
    triangle_grid,
)

# -- a mesh's motion: columns of the motion table (one row per mesh) --------------------------
MO_DX, MO_DY, MO_DZ = 0, 1, 2  # translation direction (unit vector)
MO_AMP = 3  # translation amplitude A [m]: T(t) = d A sin(w t + phase)
MO_OMEGA = 4  # translation angular frequency w = 2 pi f [rad/s]
MO_PHASE = 5  # translation phase [rad]
MO_AX, MO_AY, MO_AZ = 6, 7, 8  # rotation axis (unit vector)
MO_PX, MO_PY, MO_PZ = 9, 10, 11  # a point on the rotation axis [m]
MO_SPIN = 12  # rotation speed [rad/s] about the axis (right-hand rule)
MO_TRAY = 13  # 1: carried vertically by the tray's prescribed motion as well
MO_TABLE0 = 14  # first row of the mesh's motion table in the shared table (as many as MO_TABLE1: none)
MO_TABLE1 = 15  # one past its last row
MO_REPEAT = 16  # 1: the table repeats with its duration as the period; 0: it holds its end poses
MOTION_COLUMNS = 17

# -- a motion table's rows: a pose at a time, with the tangents of its cubic Hermite pieces ---
TB_T = 0  # time [s]
TB_X, TB_Y, TB_Z = 1, 2, 3  # translation [m]
TB_VX, TB_VY, TB_VZ = 4, 5, 6  # its tangent (the rate at the knot) [m/s]
TB_QW, TB_QX, TB_QY, TB_QZ = 7, 8, 9, 10  # orientation, a unit quaternion (about the motion's point)
TB_DQW, TB_DQX, TB_DQY, TB_DQZ = 11, 12, 13, 14  # its tangent [1/s]
TABLE_COLUMNS = 15

# -- a mesh's pose at time t (computed once per step): columns of the pose table --------------
PO_R = 0  # rotation matrix R, 9 values row-major (R[a, b] at PO_R + 3 a + b)
PO_TX, PO_TY, PO_TZ = 9, 10, 11  # translation T(t) [m]
PO_VX, PO_VY, PO_VZ = 12, 13, 14  # its rate dT/dt [m/s]
PO_WX, PO_WY, PO_WZ = 15, 16, 17  # angular velocity Omega [rad/s]
PO_SPINS = 18  # 1 if the mesh turns
POSE_COLUMNS = 19

# -- grids: one row per mesh ------------------------------------------------------------------
# columns 0 .. GEOMETRY_SIZE - 1: triangles.triangle_grid's geometry (triangles.G_*)
GR_CELL0 = GEOMETRY_SIZE  # the mesh's first cell in the shared cell_start
GR_TRI0 = GEOMETRY_SIZE + 1  # the mesh's first triangle in the shared triangle arrays
GR_EDGE0 = GEOMETRY_SIZE + 2  # its first edge
GR_VERT0 = GEOMETRY_SIZE + 3  # its first vertex
GRID_COLUMNS = GEOMETRY_SIZE + 4

#: triangles a seed's list may hold per mesh (more: the seed tests its grid cell's triangles)
TRI_LIST_SIZE = 32
#: a list's count when it must be built again, and when the triangles did not fit
LIST_STALE = -1
LIST_OVERFLOW = -2
#: each seed lists the triangles within its radius plus this fraction of the largest radius, and
#: keeps the list until it has moved that far in the mesh's frame
LIST_SKIN_FRACTION = 0.05

#: contact slots per seed (all meshes together): a seed in a box corner touches three faces
MAX_MESH_CONTACTS = 6
#: candidate features one seed may touch at once (after merging repeats), per mesh
MAX_CANDIDATES = 32
#: the slot of a new contact inherits the history of an old one whose normal is within 60 degrees
MATCH_COS = 0.5
#: a feature's normal cone, with this tolerance [-] for directions on its boundary (flat edges)
CONE_TOL = 1e-9
#: two contacts whose points are closer than this fraction of the seed radius are one
SAME_POINT = 1e-9

# -- each triangle's bounding circle (in its plane), for a quick rejection -------------------
TS_X, TS_Y, TS_Z = 0, 1, 2  # its centroid [m], body frame
TS_RHO2 = 3  # the largest squared distance from the centroid to a vertex [m^2]
TRI_SPHERE_COLUMNS = 4

# -- a mesh's mouths: holes in its surface (a suction plate's), one row each ----------------
MT_CX, MT_CY, MT_CZ = 0, 1, 2  # the mouth's centre on the surface [m], body frame
MT_NX, MT_NY, MT_NZ = 3, 4, 5  # its axis (unit), out of the solid into the seeds' side
MT_RADIUS = 6  # the radius of its rim, on which a seed seats [m]
MOUTH_COLUMNS = 7
#: the kind of a candidate on a mouth's rim (after triangles.KIND_FACE, KIND_EDGE, KIND_VERTEX)
KIND_RIM = 3

# candidate columns (a scratch row per block of seeds)
CA_TRI, CA_KIND, CA_ID, CA_QX, CA_QY, CA_QZ, CA_UX, CA_UY, CA_UZ, CA_DIST, CA_KEEP = range(11)
CANDIDATE_COLUMNS = 11
# old-slot columns (a scratch row per block of seeds)
OS_MESH, OS_NX, OS_NY, OS_NZ, OS_XI, OS_USED = 0, 1, 2, 3, 4, 10
OLD_COLUMNS = 11
#: history columns of a slot: tangential spring, then rolling spring [m]
SLOT_XI_COLUMNS = 6


@njit(cache=True, error_model="numpy", inline="always")
def _hermite(table, j, col, h, s):
    """Column ``col`` of the cubic Hermite piece from row j to j + 1 (its tangent in ``col + d``,
    d = 3 for the translation, 4 for the quaternion) at ``s`` in [0, 1]: value and rate."""
    d = 3 if col < TB_QW else 4
    s2 = s * s
    s3 = s2 * s
    a0 = table[j, col]
    a1 = table[j + 1, col]
    m0 = table[j, col + d]
    m1 = table[j + 1, col + d]
    value = (2.0 * s3 - 3.0 * s2 + 1.0) * a0 + (s3 - 2.0 * s2 + s) * h * m0 + (3.0 * s2 - 2.0 * s3) * a1
    value += (s3 - s2) * h * m1
    rate = (6.0 * s2 - 6.0 * s) / h * a0 + (3.0 * s2 - 4.0 * s + 1.0) * m0 + (6.0 * s - 6.0 * s2) / h * a1
    rate += (3.0 * s2 - 2.0 * s) * m1
    return value, rate


@njit(cache=True, error_model="numpy")
def table_pose(table, k0, k1, repeat, t):
    """The pose of a motion table (rows ``k0 .. k1 - 1``) at time ``t`` [s]: its translation [m]
    and rate [m/s], the unit quaternion of its orientation and its angular velocity [rad/s],
    ``(x, y, z, vx, vy, vz, qw, qx, qy, qz, wx, wy, wz)``.

    Cubic Hermite pieces between the rows (C1: position and velocity continuous); the quaternion's
    four components are interpolated so and normalised, and the angular velocity is
    ``2 (dq/dt q*)``'s vector part of the normalised quaternion. Before the first row and after
    the last the table holds its end poses at rest, unless ``repeat``: then it repeats with its
    duration as the period.
    """
    t0 = table[k0, TB_T]
    t1 = table[k1 - 1, TB_T]
    moving = 1.0
    if repeat:
        span = t1 - t0
        t = t0 + (t - t0) - span * math.floor((t - t0) / span)
    elif t <= t0:
        t = t0
        moving = 0.0
    elif t >= t1:
        t = t1
        moving = 0.0
    lo = k0
    hi = k1 - 1
    while hi - lo > 1:  # the piece [lo, lo + 1] holding t
        mid = (lo + hi) // 2
        if table[mid, TB_T] <= t:
            lo = mid
        else:
            hi = mid
    h = table[lo + 1, TB_T] - table[lo, TB_T]
    s = (t - table[lo, TB_T]) / h
    x, vx = _hermite(table, lo, TB_X, h, s)
    y, vy = _hermite(table, lo, TB_Y, h, s)
    z, vz = _hermite(table, lo, TB_Z, h, s)
    qw, dw = _hermite(table, lo, TB_QW, h, s)
    qx, dx = _hermite(table, lo, TB_QX, h, s)
    qy, dy = _hermite(table, lo, TB_QY, h, s)
    qz, dz = _hermite(table, lo, TB_QZ, h, s)
    nq = math.sqrt(qw * qw + qx * qx + qy * qy + qz * qz)
    qw /= nq
    qx /= nq
    qy /= nq
    qz /= nq
    dot = qw * dw + qx * dx + qy * dy + qz * dz
    dw = (dw - qw * dot) / nq
    dx = (dx - qx * dot) / nq
    dy = (dy - qy * dot) / nq
    dz = (dz - qz * dot) / nq
    # omega = 2 vec(dq q*) = 2 (w dq_v - dw q_v - dq_v x q_v)
    wx = 2.0 * (qw * dx - dw * qx - (dy * qz - dz * qy))
    wy = 2.0 * (qw * dy - dw * qy - (dz * qx - dx * qz))
    wz = 2.0 * (qw * dz - dw * qz - (dx * qy - dy * qx))
    return (
        x, y, z, moving * vx, moving * vy, moving * vz, qw, qx, qy, qz, moving * wx, moving * wy, moving * wz
    )  # fmt: skip


@njit(cache=True, error_model="numpy")
def mesh_poses(motion, tray_z, tray_v, t, pose, table):
    """Each mesh's pose at time ``t`` [s] into ``pose`` (``POSE_*`` columns): ``R`` from
    Rodrigues' formula for the angle ``spin t`` about the axis, ``T = d A sin(w t + phase)``
    (plus the tray's height ``tray_z`` [m] for a mesh carried by the tray), and their rates
    (the tray's velocity ``tray_v`` [m/s])."""
    for m in range(motion.shape[0]):
        spin = motion[m, MO_SPIN]
        kx = motion[m, MO_AX]
        ky = motion[m, MO_AY]
        kz = motion[m, MO_AZ]
        th = spin * t
        c = math.cos(th)
        s = math.sin(th)
        q = 1.0 - c
        pose[m, PO_R + 0] = c + q * kx * kx
        pose[m, PO_R + 1] = q * kx * ky - s * kz
        pose[m, PO_R + 2] = q * kx * kz + s * ky
        pose[m, PO_R + 3] = q * ky * kx + s * kz
        pose[m, PO_R + 4] = c + q * ky * ky
        pose[m, PO_R + 5] = q * ky * kz - s * kx
        pose[m, PO_R + 6] = q * kz * kx - s * ky
        pose[m, PO_R + 7] = q * kz * ky + s * kx
        pose[m, PO_R + 8] = c + q * kz * kz
        amp = motion[m, MO_AMP]
        w = motion[m, MO_OMEGA]
        ph = w * t + motion[m, MO_PHASE]
        st = amp * math.sin(ph)
        vt = amp * w * math.cos(ph)
        pose[m, PO_TX] = motion[m, MO_DX] * st
        pose[m, PO_TY] = motion[m, MO_DY] * st
        pose[m, PO_TZ] = motion[m, MO_DZ] * st
        pose[m, PO_VX] = motion[m, MO_DX] * vt
        pose[m, PO_VY] = motion[m, MO_DY] * vt
        pose[m, PO_VZ] = motion[m, MO_DZ] * vt
        if motion[m, MO_TRAY] > 0.0:
            pose[m, PO_TZ] += tray_z
            pose[m, PO_VZ] += tray_v
        pose[m, PO_WX] = spin * kx
        pose[m, PO_WY] = spin * ky
        pose[m, PO_WZ] = spin * kz
        pose[m, PO_SPINS] = 1.0 if spin != 0.0 else 0.0
        k0 = int(motion[m, MO_TABLE0])
        k1 = int(motion[m, MO_TABLE1])
        if k1 > k0:  # a motion table: its orientation (no spin with it) and its translation on top
            x, y, z, vx, vy, vz, qw, qx, qy, qz, wx, wy, wz = table_pose(table, k0, k1, motion[m, MO_REPEAT] > 0.0, t)
            pose[m, PO_R + 0] = 1.0 - 2.0 * (qy * qy + qz * qz)
            pose[m, PO_R + 1] = 2.0 * (qx * qy - qz * qw)
            pose[m, PO_R + 2] = 2.0 * (qx * qz + qy * qw)
            pose[m, PO_R + 3] = 2.0 * (qx * qy + qz * qw)
            pose[m, PO_R + 4] = 1.0 - 2.0 * (qx * qx + qz * qz)
            pose[m, PO_R + 5] = 2.0 * (qy * qz - qx * qw)
            pose[m, PO_R + 6] = 2.0 * (qx * qz - qy * qw)
            pose[m, PO_R + 7] = 2.0 * (qy * qz + qx * qw)
            pose[m, PO_R + 8] = 1.0 - 2.0 * (qx * qx + qy * qy)
            pose[m, PO_TX] += x
            pose[m, PO_TY] += y
            pose[m, PO_TZ] += z
            pose[m, PO_VX] += vx
            pose[m, PO_VY] += vy
            pose[m, PO_VZ] += vz
            pose[m, PO_WX] = wx
            pose[m, PO_WY] = wy
            pose[m, PO_WZ] = wz
            pose[m, PO_SPINS] = 1.0


@njit(cache=True, error_model="numpy", inline="always")
def _to_body(pose, motion, m, x, y, z):
    """A world point [m] in mesh m's own frame: ``p0 + R^T (x - p0 - T)``, or ``x - T``."""
    wx = x - pose[m, PO_TX]
    wy = y - pose[m, PO_TY]
    wz = z - pose[m, PO_TZ]
    if pose[m, PO_SPINS] == 0.0:
        return wx, wy, wz
    px = motion[m, MO_PX]
    py = motion[m, MO_PY]
    pz = motion[m, MO_PZ]
    wx -= px
    wy -= py
    wz -= pz
    bx = px + pose[m, PO_R + 0] * wx + pose[m, PO_R + 3] * wy + pose[m, PO_R + 6] * wz
    by = py + pose[m, PO_R + 1] * wx + pose[m, PO_R + 4] * wy + pose[m, PO_R + 7] * wz
    bz = pz + pose[m, PO_R + 2] * wx + pose[m, PO_R + 5] * wy + pose[m, PO_R + 8] * wz
    return bx, by, bz


@njit(cache=True, error_model="numpy", inline="always")
def _rotate(pose, m, ux, uy, uz):
    """A body-frame vector in the world frame: ``R u`` (unchanged for a mesh that does not turn)."""
    if pose[m, PO_SPINS] == 0.0:
        return ux, uy, uz
    return (
        pose[m, PO_R + 0] * ux + pose[m, PO_R + 1] * uy + pose[m, PO_R + 2] * uz,
        pose[m, PO_R + 3] * ux + pose[m, PO_R + 4] * uy + pose[m, PO_R + 5] * uz,
        pose[m, PO_R + 6] * ux + pose[m, PO_R + 7] * uy + pose[m, PO_R + 8] * uz,
    )


@njit(cache=True, error_model="numpy", inline="always")
def _add_candidate(cand, nc, t, kind, fid, qx, qy, qz, ux, uy, uz, dist):
    """Candidate ``nc`` (unless the same edge or vertex is already one); returns the count."""
    if kind != KIND_FACE:
        for k in range(nc):
            if cand[k, CA_KIND] == kind and cand[k, CA_ID] == fid:
                return nc
    if nc >= cand.shape[0]:
        return nc + 1  # too many: the caller reports it
    cand[nc, CA_TRI] = t
    cand[nc, CA_KIND] = kind
    cand[nc, CA_ID] = fid
    cand[nc, CA_QX] = qx
    cand[nc, CA_QY] = qy
    cand[nc, CA_QZ] = qz
    cand[nc, CA_UX] = ux
    cand[nc, CA_UY] = uy
    cand[nc, CA_UZ] = uz
    cand[nc, CA_DIST] = dist
    cand[nc, CA_KEEP] = 1.0
    return nc + 1


@njit(cache=True, error_model="numpy", inline="always")
def _seated_mouth(mouths, k0, k1, bx, by, bz, r):
    """The mouth (rows ``k0 .. k1 - 1``) a seed of radius ``r`` centred at ``b`` (body frame) sits
    in, or -1: its centre in front of the surface by less than ``r`` and within the rim's radius
    of the axis (the last such mouth, as :func:`vibroseed.metering.suction_plate.suction_forces`)."""
    seat = -1
    for k in range(k0, k1):
        dx = bx - mouths[k, MT_CX]
        dy = by - mouths[k, MT_CY]
        dz = bz - mouths[k, MT_CZ]
        ax = dot3(dx, dy, dz, mouths[k, MT_NX], mouths[k, MT_NY], mouths[k, MT_NZ])
        if ax <= 0.0 or ax >= r:
            continue
        rx = dx - ax * mouths[k, MT_NX]
        ry = dy - ax * mouths[k, MT_NY]
        rz = dz - ax * mouths[k, MT_NZ]
        if rx * rx + ry * ry + rz * rz < mouths[k, MT_RADIUS] * mouths[k, MT_RADIUS]:
            seat = k
    return seat


@njit(cache=True, error_model="numpy", inline="always")
def rim_offset(ax, rx, ry, rz, rad, a, nx, ny, nz):
    """A point's offset [m] from the nearest point of a rim, the circle of radius ``a`` [m] about
    the axis ``n`` (unit) through the rim's centre, the point being ``ax`` along the axis and
    ``(rx, ry, rz)``, of length ``rad``, from it: ``e = ax n + (rad - a) l`` with ``l`` the radial
    unit; returns ``(ex, ey, ez, lx, ly, lz)``. On the axis every rim point is nearest: one
    perpendicular to the axis is taken."""
    if rad > 0.0:
        lx = rx / rad
        ly = ry / rad
        lz = rz / rad
    else:
        lx, ly, lz = (1.0, 0.0, 0.0) if abs(nx) < 0.9 else (0.0, 0.0, 1.0)
    return ax * nx + (rad - a) * lx, ax * ny + (rad - a) * ly, ax * nz + (rad - a) * lz, lx, ly, lz


@njit(cache=True, error_model="numpy", inline="always")
def _rim_candidate(cand, mouths, k, bx, by, bz, r):
    """The contact of a seed seated in mouth ``k`` with the mouth's rim (a circle of radius ``a``
    about the axis ``n`` through ``c``), written as candidate 0; returns 1, or 0 if the seed does
    not reach the rim. The seed's centre is ``ax`` along the axis and ``rad`` from it (radial unit
    ``l``); the rim's nearest point is ``q = c + a l``, and the normal is ``(b - q) / |b - q|``."""
    nx = mouths[k, MT_NX]
    ny = mouths[k, MT_NY]
    nz = mouths[k, MT_NZ]
    a = mouths[k, MT_RADIUS]
    dx = bx - mouths[k, MT_CX]
    dy = by - mouths[k, MT_CY]
    dz = bz - mouths[k, MT_CZ]
    ax = dot3(dx, dy, dz, nx, ny, nz)
    rx = dx - ax * nx
    ry = dy - ax * ny
    rz = dz - ax * nz
    rad = math.sqrt(rx * rx + ry * ry + rz * rz)
    ex, ey, ez, lx, ly, lz = rim_offset(ax, rx, ry, rz, rad, a, nx, ny, nz)
    dist = math.sqrt(ex * ex + ey * ey + ez * ez)
    if dist >= r:
        return 0
    cand[0, CA_TRI] = -1.0
    cand[0, CA_KIND] = KIND_RIM
    cand[0, CA_ID] = k
    cand[0, CA_QX] = mouths[k, MT_CX] + a * lx
    cand[0, CA_QY] = mouths[k, MT_CY] + a * ly
    cand[0, CA_QZ] = mouths[k, MT_CZ] + a * lz
    cand[0, CA_UX] = ex / dist
    cand[0, CA_UY] = ey / dist
    cand[0, CA_UZ] = ez / dist
    cand[0, CA_DIST] = dist
    cand[0, CA_KEEP] = 1.0
    return 1


@njit(cache=True, error_model="numpy", inline="always")
def _same_point(cand, k, j, tol):
    dx = cand[k, CA_QX] - cand[j, CA_QX]
    dy = cand[k, CA_QY] - cand[j, CA_QY]
    dz = cand[k, CA_QZ] - cand[j, CA_QZ]
    return dx * dx + dy * dy + dz * dz <= tol * tol


@njit(cache=True, error_model="numpy", inline="always")
def _filter(cand, nc, tris, edge_vert, edge_tri, edge_out, vert_start, vert_nbr, verts, r):
    """Mark in ``CA_KEEP`` the candidates that are real contacts (module doc of
    :mod:`vibroseed.engine.triangles`): faces first, then edges, then vertices, each dropped
    when a kept contact lies at the same point, when a touched face owns it, or when its normal
    is outside the feature's normal cone. Every id is global."""
    tol = SAME_POINT * r
    for kind in (KIND_FACE, KIND_EDGE, KIND_VERTEX):
        for k in range(nc):
            if cand[k, CA_KIND] != kind:
                continue
            ux = cand[k, CA_UX]
            uy = cand[k, CA_UY]
            uz = cand[k, CA_UZ]
            keep = True
            for j in range(nc):  # a kept contact at the same point, or a touched face owning it
                if j == k or cand[j, CA_KEEP] == 0.0 or cand[j, CA_KIND] > kind:
                    continue
                if cand[j, CA_KIND] == kind and j > k:
                    continue
                if _same_point(cand, k, j, tol):
                    keep = False
                    break
                if kind == KIND_EDGE and cand[j, CA_KIND] == KIND_FACE:
                    e = int(cand[k, CA_ID])
                    tj = int(cand[j, CA_TRI])
                    if edge_tri[e, 0] == tj or edge_tri[e, 1] == tj:
                        keep = False
                        break
                if kind == KIND_VERTEX:
                    vid = int(cand[k, CA_ID])
                    if cand[j, CA_KIND] == KIND_FACE:
                        tj = int(cand[j, CA_TRI])
                        if tris[tj, 0] == vid or tris[tj, 1] == vid or tris[tj, 2] == vid:
                            keep = False
                            break
                    elif cand[j, CA_KIND] == KIND_EDGE:
                        e = int(cand[j, CA_ID])
                        if edge_vert[e, 0] == vid or edge_vert[e, 1] == vid:
                            keep = False
                            break
            if keep and kind == KIND_EDGE:
                e = int(cand[k, CA_ID])
                for side in range(2):
                    if edge_tri[e, side] >= 0:
                        o = 3 * side
                        if dot3(ux, uy, uz, edge_out[e, o], edge_out[e, o + 1], edge_out[e, o + 2]) < -CONE_TOL:
                            keep = False
            if keep and kind == KIND_VERTEX:
                vid = int(cand[k, CA_ID])
                for q in range(vert_start[vid], vert_start[vid + 1]):
                    nb = vert_nbr[q]
                    ex = verts[nb, 0] - verts[vid, 0]
                    ey = verts[nb, 1] - verts[vid, 1]
                    ez = verts[nb, 2] - verts[vid, 2]
                    if dot3(ux, uy, uz, ex, ey, ez) > CONE_TOL * math.sqrt(ex * ex + ey * ey + ez * ez):
                        keep = False
                        break
            cand[k, CA_KEEP] = 1.0 if keep else 0.0


@njit(cache=True, error_model="numpy", inline="always")
def _out_of_reach(tri, verts, tris, normal, tri_sphere, bx, by, bz, reach):
    """Whether triangle ``tri`` is surely farther than ``reach`` [m] from ``b`` (body frame), by
    its plane and by its bounding circle (the sphere of radius ``reach`` cuts the plane in a disc
    of radius^2 ``reach^2 - sd^2`` about the centre's foot, the triangle lies in the disc of
    radius^2 ``rho^2`` about its centroid; they meet only if the centres are within ``rho + c``,
    and ``(rho + c)^2 <= 2 (rho^2 + c^2)``); and the signed distance ``sd`` of ``b`` to the plane."""
    a = tris[tri, 0]
    sd = dot3(normal[tri, 0], normal[tri, 1], normal[tri, 2], bx - verts[a, 0], by - verts[a, 1], bz - verts[a, 2])
    if abs(sd) >= reach:
        return True, sd
    ex = bx - tri_sphere[tri, TS_X]
    ey = by - tri_sphere[tri, TS_Y]
    ez = bz - tri_sphere[tri, TS_Z]
    return ex * ex + ey * ey + ez * ez - sd * sd > 2.0 * (tri_sphere[tri, TS_RHO2] + reach * reach - sd * sd), sd


@njit(cache=True, error_model="numpy", inline="always")
def _build_tri_list(lst, q0, q1, cell_tri, verts, tris, normal, tri_sphere, bx, by, bz, reach):
    """Seed's list of the triangles ``cell_tri[q0:q1]`` (its cell's, in their order) nearer than
    ``reach`` [m] (its radius and the skin) to ``b``; returns the count, or ``LIST_OVERFLOW``."""
    n = 0
    for q in range(q0, q1):
        tri = cell_tri[q]
        far, _ = _out_of_reach(tri, verts, tris, normal, tri_sphere, bx, by, bz, reach)
        if far:
            continue
        qx, qy, qz, _ = closest_point_of(tri, verts, tris, bx, by, bz)
        if (bx - qx) ** 2 + (by - qy) ** 2 + (bz - qz) ** 2 >= reach * reach:
            continue
        if n == lst.shape[0]:
            return LIST_OVERFLOW
        lst[n] = tri
        n += 1
    return n


@njit(cache=True, error_model="numpy", inline="always")
def _mesh_candidates(
    cand,
    q0,
    q1,
    cell_tri,
    verts,
    tris,
    normal,
    tri_sphere,
    tri_edge,
    edge_vert,
    edge_tri,
    edge_out,
    vert_start,
    vert_nbr,
    bx,
    by,
    bz,
    r,
    i,
    err,
):
    """The contacts of a seed of radius ``r`` centred at ``b`` (body frame) with the triangles
    ``cell_tri[q0:q1]`` of its cell: the closest point on each, one candidate per touched face,
    edge or vertex, marked by :func:`_filter`; returns their count (``ERR_MESH`` if too many)."""
    nc = 0
    for q in range(q0, q1):
        tri = cell_tri[q]
        far, sd = _out_of_reach(tri, verts, tris, normal, tri_sphere, bx, by, bz, r)
        if far:
            continue
        qx, qy, qz, feat = closest_point_of(tri, verts, tris, bx, by, bz)
        kind = feature_kind(feat)
        if kind == KIND_FACE:
            s = 1.0 if sd >= 0.0 else -1.0
            nx = normal[tri, 0]
            ny = normal[tri, 1]
            nz = normal[tri, 2]
            nc = _add_candidate(cand, nc, tri, kind, tri, qx, qy, qz, s * nx, s * ny, s * nz, abs(sd))
            continue
        dx = bx - qx
        dy = by - qy
        dz = bz - qz
        d2 = dx * dx + dy * dy + dz * dz
        if d2 >= r * r or d2 == 0.0:
            continue
        dist = math.sqrt(d2)
        if kind == KIND_EDGE:
            fid = tri_edge[tri, feat - 1]
        else:
            fid = tris[tri, feat - 4]
        nc = _add_candidate(cand, nc, tri, kind, fid, qx, qy, qz, dx / dist, dy / dist, dz / dist, dist)
    if nc > cand.shape[0]:
        err[ERR_CODE] = ERR_MESH
        err[ERR_SEED] = i
        err[ERR_PARTNER] = wall_partner(WALL_MESH)
        nc = cand.shape[0]
    if nc > 1 or (nc == 1 and cand[0, CA_KIND] != KIND_FACE):  # one face: nothing to filter
        _filter(cand, nc, tris, edge_vert, edge_tri, edge_out, vert_start, vert_nbr, verts, r)
    return nc


@njit(cache=True, error_model="numpy", parallel=True)
def mesh_forces(
    pos,
    vel_pred,
    omega_pred,
    radius,
    inv_mass,
    p,
    t,
    tray_z,
    tray_v,
    dt_hist,
    err,
    motion,
    pose,
    table,
    grid,
    cell_start,
    cell_tri,
    verts,
    tris,
    normal,
    tri_sphere,
    tri_edge,
    edge_vert,
    edge_tri,
    edge_out,
    vert_start,
    vert_nbr,
    laws,
    mouths,
    mouth_start,
    tri_list,
    tri_count,
    tri_ref,
    list_skin,
    slot_mesh,
    slot_normal,
    slot_xi,
    cand_scratch,
    old_scratch,
    guard,
    ext_set,
    ext_force,
    ext_torque,
    tray_fz,
):
    """Contact force and torque of every mesh on every seed at time ``t`` (module docstring), the
    tray at height ``tray_z`` [m] moving at ``tray_v`` [m/s]; ``tray_fz``: the vertical force [N]
    of the meshes carried by the tray on each seed (their reaction on a dynamic tray).

    Triangle, edge and vertex arrays of all meshes are concatenated; a mesh's grid row holds
    its offsets; every triangle, edge and vertex id is global. ``laws``: one law block
    (``PAIR_SIZE`` values) per mesh. ``mouths`` (``MOUTH_COLUMNS``): the holes in the meshes'
    surfaces, mesh m's rows ``mouth_start[m] .. mouth_start[m + 1] - 1``; a seed seated in one
    touches its rim and none of that mesh's triangles. ``slot_*``: each seed's contact slots (mesh or -1, last
    world normal, springs). ``*_scratch``: one row per block of seeds. ``guard[0]`` [m]: a seed
    below this height above the tray's (``guard[0] + tray_z``) has fallen through a mesh tray
    (``ERR_ESCAPED``). ``ext_set``: the seeds
    whose force may be nonzero (a seed far from every mesh writes its zero force once).
    """
    mesh_poses(motion, tray_z, tray_v, t, pose, table)
    n = pos.shape[0]
    n_mesh = motion.shape[0]
    clamp = p[P.CLAMP] > 0.0
    maxov = p[P.MAX_OVERLAP]
    skin = list_skin[0]
    # blocks of consecutive seeds, one per scratch row (any number of threads gives the same bits)
    nb = cand_scratch.shape[0]
    for b in prange(nb):
        cand = cand_scratch[b]
        old = old_scratch[b]
        for i in range(b * n // nb, (b + 1) * n // nb):
            if pos[i, 2] < guard[0] + tray_z:
                err[ERR_CODE] = ERR_ESCAPED
                err[ERR_SEED] = i
                err[ERR_PARTNER] = wall_partner(WALL_MESH)
            # most seeds are in no mesh's listed cells and had no mesh contact: one quick look
            near = False
            for m in range(n_mesh):
                bx, by, bz = _to_body(pose, motion, m, pos[i, 0], pos[i, 1], pos[i, 2])
                cell = grid_cell(grid[m], bx, by, bz)
                if cell >= 0:
                    c0 = int(grid[m, GR_CELL0]) + cell
                    if cell_start[c0 + 1] > cell_start[c0]:
                        near = True
                        break
            if not near:
                for k in range(MAX_MESH_CONTACTS):  # its contacts, if any, ended (slots fill from 0)
                    if slot_mesh[i, k] < 0:
                        break
                    slot_mesh[i, k] = -1
                if ext_set[i] != 0:  # its force is not already zero
                    store_pair(i, ext_force, ext_torque, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
                    tray_fz[i] = 0.0
                    ext_set[i] = 0
                continue
            r = radius[i]
            # the seed's contacts of the last step, to match by their normals
            n_old = 0
            for k in range(MAX_MESH_CONTACTS):
                if slot_mesh[i, k] >= 0:
                    old[n_old, OS_MESH] = slot_mesh[i, k]
                    old[n_old, OS_NX] = slot_normal[i, k, 0]
                    old[n_old, OS_NY] = slot_normal[i, k, 1]
                    old[n_old, OS_NZ] = slot_normal[i, k, 2]
                    for c in range(SLOT_XI_COLUMNS):
                        old[n_old, OS_XI + c] = slot_xi[i, k, c]
                    old[n_old, OS_USED] = 0.0
                    n_old += 1
                    slot_mesh[i, k] = -1
            n_new = 0
            fx = 0.0
            fy = 0.0
            fz = 0.0
            fz_tray = 0.0
            tx = 0.0
            ty = 0.0
            tz = 0.0
            for m in range(n_mesh):
                g = grid[m]
                bx, by, bz = _to_body(pose, motion, m, pos[i, 0], pos[i, 1], pos[i, 2])
                cell = grid_cell(g, bx, by, bz)
                if cell < 0:
                    continue
                c0 = int(g[GR_CELL0]) + cell
                seat = _seated_mouth(mouths, mouth_start[m], mouth_start[m + 1], bx, by, bz, r)
                if seat >= 0:  # in a hole's mouth: the rim, not the surface around it
                    nc = _rim_candidate(cand, mouths, seat, bx, by, bz, r)
                else:
                    # the seed's list of the triangles near it, built again once it has moved a skin
                    cnt = tri_count[i, m]
                    if cnt != LIST_STALE:
                        dx = bx - tri_ref[i, m, 0]
                        dy = by - tri_ref[i, m, 1]
                        dz = bz - tri_ref[i, m, 2]
                        if dx * dx + dy * dy + dz * dz > skin * skin:
                            cnt = LIST_STALE
                    if cnt == LIST_STALE:
                        cnt = _build_tri_list(
                            tri_list[i, m],
                            cell_start[c0],
                            cell_start[c0 + 1],
                            cell_tri,
                            verts,
                            tris,
                            normal,
                            tri_sphere,
                            bx,
                            by,
                            bz,
                            r + skin,
                        )
                        tri_count[i, m] = cnt
                        tri_ref[i, m, 0] = bx
                        tri_ref[i, m, 1] = by
                        tri_ref[i, m, 2] = bz
                    if cnt >= 0:
                        ids = tri_list[i, m]
                        q0 = 0
                        q1 = cnt
                    else:  # too many triangles near it for a list: its cell's
                        ids = cell_tri
                        q0 = cell_start[c0]
                        q1 = cell_start[c0 + 1]
                    nc = _mesh_candidates(
                        cand,
                        q0,
                        q1,
                        ids,
                        verts,
                        tris,
                        normal,
                        tri_sphere,
                        tri_edge,
                        edge_vert,
                        edge_tri,
                        edge_out,
                        vert_start,
                        vert_nbr,
                        bx,
                        by,
                        bz,
                        r,
                        i,
                        err,
                    )
                law = pair_law(laws, m * PAIR_SIZE)
                rolling = has_rolling(law)
                for k in range(nc):
                    if cand[k, CA_KEEP] == 0.0:
                        continue
                    delta = r - cand[k, CA_DIST]
                    if delta > maxov * r:
                        err[ERR_CODE] = ERR_OVERLAP
                        err[ERR_SEED] = i
                        err[ERR_PARTNER] = wall_partner(WALL_MESH)
                    ux, uy, uz = _rotate(pose, m, cand[k, CA_UX], cand[k, CA_UY], cand[k, CA_UZ])
                    # the wall's velocity at the contact point: V_T + Omega x R (q - p0)
                    wvx = pose[m, PO_VX]
                    wvy = pose[m, PO_VY]
                    wvz = pose[m, PO_VZ]
                    if pose[m, PO_SPINS] != 0.0:
                        lx, ly, lz = _rotate(
                            pose,
                            m,
                            cand[k, CA_QX] - motion[m, MO_PX],
                            cand[k, CA_QY] - motion[m, MO_PY],
                            cand[k, CA_QZ] - motion[m, MO_PZ],
                        )
                        wvx += pose[m, PO_WY] * lz - pose[m, PO_WZ] * ly
                        wvy += pose[m, PO_WZ] * lx - pose[m, PO_WX] * lz
                        wvz += pose[m, PO_WX] * ly - pose[m, PO_WY] * lx
                    # the history: the old slot on this mesh with the nearest normal
                    best = -1
                    best_cos = MATCH_COS
                    for o in range(n_old):
                        if old[o, OS_USED] != 0.0 or old[o, OS_MESH] != m:
                            continue
                        cs = dot3(ux, uy, uz, old[o, OS_NX], old[o, OS_NY], old[o, OS_NZ])
                        if cs > best_cos:
                            best_cos = cs
                            best = o
                    x0 = 0.0
                    x1 = 0.0
                    x2 = 0.0
                    y0 = 0.0
                    y1 = 0.0
                    y2 = 0.0
                    if best >= 0:
                        old[best, OS_USED] = 1.0
                        x0 = old[best, OS_XI]
                        x1 = old[best, OS_XI + 1]
                        x2 = old[best, OS_XI + 2]
                        y0 = old[best, OS_XI + 3]
                        y1 = old[best, OS_XI + 4]
                        y2 = old[best, OS_XI + 5]
                    wx = r * omega_pred[i, 0]
                    wy = r * omega_pred[i, 1]
                    wz = r * omega_pred[i, 2]
                    vx = vel_pred[i, 0] - wvx - (wy * uz - wz * uy)
                    vy = vel_pred[i, 1] - wvy - (wz * ux - wx * uz)
                    vz = vel_pred[i, 2] - wvz - (wx * uy - wy * ux)
                    cfx, cfy, cfz, x0, x1, x2, fn = contact_force(
                        law, ux, uy, uz, delta, vx, vy, vz, x0, x1, x2, clamp, dt_hist, r, 0.0, inv_mass, i, i
                    )
                    fx += cfx
                    fy += cfy
                    fz += cfz
                    if motion[m, MO_TRAY] > 0.0:
                        fz_tray += cfz
                    tx -= r * (uy * cfz - uz * cfy)
                    ty -= r * (uz * cfx - ux * cfz)
                    tz -= r * (ux * cfy - uy * cfx)
                    if rolling:
                        mx, my, mz, y0, y1, y2 = rolling_torque(
                            law,
                            ux,
                            uy,
                            uz,
                            omega_pred[i, 0] - pose[m, PO_WX],
                            omega_pred[i, 1] - pose[m, PO_WY],
                            omega_pred[i, 2] - pose[m, PO_WZ],
                            fn,
                            r,
                            y0,
                            y1,
                            y2,
                            dt_hist,
                            inv_mass[i] / (SPHERE_INERTIA_FACTOR * r * r),
                            p[P.DT],
                        )
                        tx += mx
                        ty += my
                        tz += mz
                    if n_new >= MAX_MESH_CONTACTS:
                        err[ERR_CODE] = ERR_MESH
                        err[ERR_SEED] = i
                        err[ERR_PARTNER] = wall_partner(WALL_MESH)
                        continue
                    slot_mesh[i, n_new] = m
                    slot_normal[i, n_new, 0] = ux
                    slot_normal[i, n_new, 1] = uy
                    slot_normal[i, n_new, 2] = uz
                    slot_xi[i, n_new, 0] = x0
                    slot_xi[i, n_new, 1] = x1
                    slot_xi[i, n_new, 2] = x2
                    slot_xi[i, n_new, 3] = y0
                    slot_xi[i, n_new, 4] = y1
                    slot_xi[i, n_new, 5] = y2
                    n_new += 1
            store_pair(i, ext_force, ext_torque, fx, fy, fz, tx, ty, tz)
            tray_fz[i] = fz_tray
            ext_set[i] = 1


class MeshWallArrays(NamedTuple):
    """What the mesh kernel reads and writes each step (:func:`mesh_forces`)."""

    motion: np.ndarray  # (M, MOTION_COLUMNS)
    pose: np.ndarray  # (M, POSE_COLUMNS) scratch: the poses of this step
    table: np.ndarray  # (rows, TABLE_COLUMNS) the motion tables of all meshes (one dummy row if none)
    grid: np.ndarray  # (M, GRID_COLUMNS)
    cell_start: np.ndarray  # (cells + 1,) all meshes' grid rows
    cell_tri: np.ndarray  # triangle ids (global) of the rows
    verts: np.ndarray  # (V, 3) [m] body frame
    tris: np.ndarray  # (T, 3) global vertex ids
    normal: np.ndarray  # (T, 3)
    tri_sphere: np.ndarray  # (T, TRI_SPHERE_COLUMNS) each triangle's centroid and bounding radius^2
    tri_edge: np.ndarray  # (T, 3) edge ids of ab, bc, ca
    edge_vert: np.ndarray  # (E, 2) vertex ids
    edge_tri: np.ndarray  # (E, 2) triangle ids, -1: an open edge
    edge_out: np.ndarray  # (E, 6) the edge's normal cone (triangles.mesh_topology)
    vert_start: np.ndarray  # (V + 1,) row starts of each vertex's neighbours
    vert_nbr: np.ndarray  # vertex ids
    laws: np.ndarray  # (M * PAIR_SIZE,) the law of each mesh
    mouths: np.ndarray  # (K, MOUTH_COLUMNS) the holes in the meshes' surfaces, body frame (one dummy row if none)
    mouth_start: np.ndarray  # (M + 1,) mesh m's mouths are rows mouth_start[m] .. mouth_start[m + 1] - 1
    tri_list: np.ndarray  # (N, M, TRI_LIST_SIZE) int64: each seed's triangles near it, per mesh (global ids)
    tri_count: np.ndarray  # (N, M) int64: their count, LIST_STALE or LIST_OVERFLOW
    tri_ref: np.ndarray  # (N, M, 3) [m]: the seed's centre in the mesh's frame when its list was built
    list_skin: np.ndarray  # (1,) [m]: the lists' skin
    slot_mesh: np.ndarray  # (N, MAX_MESH_CONTACTS) int64, -1: free
    slot_normal: np.ndarray  # (N, MAX_MESH_CONTACTS, 3)
    slot_xi: np.ndarray  # (N, MAX_MESH_CONTACTS, SLOT_XI_COLUMNS) [m]
    cand_scratch: np.ndarray  # (blocks, MAX_CANDIDATES, CANDIDATE_COLUMNS): a block of seeds each
    old_scratch: np.ndarray  # (blocks, MAX_MESH_CONTACTS, OLD_COLUMNS)
    guard: np.ndarray  # (1,) [m]: a seed this far below the tray's height fell through a mesh tray (-inf: none)
    ext_set: np.ndarray  # (N,) uint8: 1 where ext_force, ext_torque may be nonzero (0: zero, not rewritten)
    ext_force: np.ndarray  # (N, 3) [N]
    ext_torque: np.ndarray  # (N, 3) [N m]
    tray_fz: np.ndarray  # (N,) [N]: the vertical force of the meshes carried by the tray on each seed


@overload(external_forces, jit_options={"cache": True})
def _mesh_wall_forces(ext, pos, vel_pred, omega_pred, radius, inv_mass, p, t, tray_z, tray_v, dt_hist, err):
    if not is_arrays_of(ext, MeshWallArrays):
        return None

    def impl(ext, pos, vel_pred, omega_pred, radius, inv_mass, p, t, tray_z, tray_v, dt_hist, err):
        mesh_forces(
            pos,
            vel_pred,
            omega_pred,
            radius,
            inv_mass,
            p,
            t,
            tray_z,
            tray_v,
            dt_hist,
            err,
            ext.motion,
            ext.pose,
            ext.table,
            ext.grid,
            ext.cell_start,
            ext.cell_tri,
            ext.verts,
            ext.tris,
            ext.normal,
            ext.tri_sphere,
            ext.tri_edge,
            ext.edge_vert,
            ext.edge_tri,
            ext.edge_out,
            ext.vert_start,
            ext.vert_nbr,
            ext.laws,
            ext.mouths,
            ext.mouth_start,
            ext.tri_list,
            ext.tri_count,
            ext.tri_ref,
            ext.list_skin,
            ext.slot_mesh,
            ext.slot_normal,
            ext.slot_xi,
            ext.cand_scratch,
            ext.old_scratch,
            ext.guard,
            ext.ext_set,
            ext.ext_force,
            ext.ext_torque,
            ext.tray_fz,
        )

    return impl


# -- the Python side --------------------------------------------------------------------------
def motion_table(rows: np.ndarray, repeat: bool = False, name: str = "mesh") -> np.ndarray:
    """A motion table for the kernel from its rows ``(t [s], x, y, z [m], rx, ry, rz [rad])``: the
    translation and the orientation (a rotation vector, axis times angle, about the motion's
    point) at each time. Adds the unit quaternions (signs kept continuous) and the tangents of
    the cubic Hermite pieces (Catmull-Rom: the chord through the two neighbours; at the ends the
    one-sided chord, or with ``repeat`` the wrapped neighbours, the table then having to end in
    the pose it starts in)."""
    from scipy.spatial.transform import Rotation

    rows = np.asarray(rows, dtype=np.float64)
    if rows.ndim != 2 or rows.shape[1] != 7 or len(rows) < 2:
        raise ValueError(f"{name}: a motion table has rows (t, x, y, z, rx, ry, rz), at least two; got {rows.shape}")
    t = rows[:, 0]
    if not np.all(np.diff(t) > 0.0):
        raise ValueError(f"{name}: the motion table's times must increase strictly")
    q = Rotation.from_rotvec(rows[:, 4:7]).as_quat()[:, [3, 0, 1, 2]]  # scalar first
    for k in range(1, len(q)):
        if np.dot(q[k], q[k - 1]) < 0.0:
            q[k] = -q[k]
    if repeat:
        same = np.allclose(rows[0, 1:4], rows[-1, 1:4], atol=1e-9) and abs(abs(np.dot(q[0], q[-1])) - 1.0) < 1e-9
        if not same:
            raise ValueError(f"{name}: a repeating motion table must end in the pose it starts in")
    x = np.column_stack([rows[:, 1:4], q])  # the interpolated values: translation and quaternion
    m = np.zeros_like(x)
    m[1:-1] = (x[2:] - x[:-2]) / (t[2:] - t[:-2])[:, None]
    if repeat and len(t) > 2:
        span = t[-1] - t[0]
        prev, nxt = x[-2].copy(), x[1].copy()
        if np.dot(prev[3:], x[0, 3:]) < 0.0:
            prev[3:] = -prev[3:]
        m[0] = (nxt - prev) / (t[1] - (t[-2] - span))
        m[-1] = m[0] * (1.0 if np.dot(x[-1, 3:], x[0, 3:]) > 0.0 else -1.0)
        m[-1, :3] = m[0, :3]
    else:
        m[0] = (x[1] - x[0]) / (t[1] - t[0])
        m[-1] = (x[-1] - x[-2]) / (t[-1] - t[-2])
    out = np.zeros((len(t), TABLE_COLUMNS))
    out[:, TB_T] = t
    out[:, [TB_X, TB_Y, TB_Z]] = x[:, :3]
    out[:, [TB_VX, TB_VY, TB_VZ]] = m[:, :3]
    out[:, [TB_QW, TB_QX, TB_QY, TB_QZ]] = x[:, 3:]
    out[:, [TB_DQW, TB_DQX, TB_DQY, TB_DQZ]] = m[:, 3:]
    return out


@dataclass(frozen=True)
class MeshMotion:
    """A mesh's prescribed motion: ``x(t) = p0 + R(spin t) (x0 - p0) + d A sin(2 pi f t + phase)``
    (+ the tray's height when ``with_tray``). SI units: m, Hz, rad, rad/s."""

    direction: tuple[float, float, float] = (0.0, 0.0, 1.0)
    amplitude: float = 0.0
    frequency: float = 0.0
    phase: float = 0.0
    axis: tuple[float, float, float] = (0.0, 0.0, 1.0)
    point: tuple[float, float, float] = (0.0, 0.0, 0.0)
    spin: float = 0.0
    with_tray: bool = False
    #: a motion table (:func:`motion_table`'s rows), its orientation about ``point`` and its
    #: translation added to the sine's; ``repeat``: it repeats with its duration as the period
    table: np.ndarray | None = field(default=None, compare=False)
    repeat: bool = False

    def __post_init__(self):
        if self.table is not None and self.spin != 0.0:
            raise ValueError(
                "mesh motion: a motion table and a rotation speed do not combine; put the rotation in the table"
            )
        for label, vec in (("direction", self.direction), ("axis", self.axis)):
            if not np.isclose(np.linalg.norm(vec), 1.0, rtol=0.0, atol=1e-12):
                raise ValueError(f"mesh motion: {label} {vec} must be a unit vector")
        if self.amplitude < 0.0 or self.frequency < 0.0:
            raise ValueError(f"mesh motion: amplitude {self.amplitude} and frequency {self.frequency} must be >= 0")

    def row(self) -> np.ndarray:
        r = np.zeros(MOTION_COLUMNS)
        r[[MO_DX, MO_DY, MO_DZ]] = self.direction
        r[MO_AMP] = self.amplitude
        r[MO_OMEGA] = 2.0 * math.pi * self.frequency
        r[MO_PHASE] = self.phase
        r[[MO_AX, MO_AY, MO_AZ]] = self.axis
        r[[MO_PX, MO_PY, MO_PZ]] = self.point
        r[MO_SPIN] = self.spin
        r[MO_TRAY] = 1.0 if self.with_tray else 0.0
        r[MO_REPEAT] = 1.0 if self.repeat else 0.0
        return r  # MO_TABLE0, MO_TABLE1: set where the tables are joined (MeshWalls)

    def kernel_table(self) -> np.ndarray:
        """The table's rows for the kernel (none: no rows)."""
        if self.table is None:
            return np.zeros((0, TABLE_COLUMNS))
        return motion_table(self.table, self.repeat)

    def peak_speed(self, extent: float, tray_speed: float = 0.0) -> float:
        """The fastest a point of the mesh moves [m/s], the farthest point ``extent`` [m] from the
        axis (for a table: from its point), a table sampled 50 times per piece."""
        v = self.amplitude * 2.0 * math.pi * self.frequency + abs(self.spin) * extent
        if self.table is not None:
            tab = self.kernel_table()
            ts = np.linspace(tab[0, TB_T], tab[-1, TB_T], 50 * len(tab) + 1)
            poses = np.array([table_pose(tab, 0, len(tab), False, float(x)) for x in ts])
            v += float(np.max(np.linalg.norm(poses[:, 3:6], axis=1) + np.linalg.norm(poses[:, 10:13], axis=1) * extent))
        return v + (tray_speed if self.with_tray else 0.0)


def mouth_rows(centres, axes, radius) -> np.ndarray:
    """Mouth rows for :class:`MeshWall`: holes in a mesh's surface at ``centres`` ``(K, 3)`` [m],
    with ``axes`` ``(K, 3)`` pointing out of the solid (normalised here) and rims of ``radius``
    [m] (one for all, or one each)."""
    centres = np.asarray(centres, dtype=np.float64).reshape(-1, 3)
    axes = np.asarray(axes, dtype=np.float64).reshape(-1, 3)
    norm = np.linalg.norm(axes, axis=1)
    if len(axes) != len(centres) or not np.all(norm > 0.0):
        raise ValueError("mouths: one nonzero axis per centre")
    rows = np.zeros((len(centres), MOUTH_COLUMNS))
    rows[:, [MT_CX, MT_CY, MT_CZ]] = centres
    rows[:, [MT_NX, MT_NY, MT_NZ]] = axes / norm[:, None]
    rows[:, MT_RADIUS] = radius
    if not np.all(rows[:, MT_RADIUS] > 0.0):
        raise ValueError(f"mouths: the rim radius must be > 0, got {radius}")
    return rows


@dataclass(frozen=True)
class MeshWall:
    """One rigid mesh: vertices ``(V, 3)`` [m] where it is at ``t = 0``, triangles ``(T, 3)``,
    its contact ``law`` (a law block of ``PAIR_SIZE`` values, :mod:`vibroseed.engine.params`),
    its motion, a name for messages, and the holes in its surface, ``mouths`` (``(K,
    MOUTH_COLUMNS)``, :func:`mouth_rows`; a suction plate's holes where they are at ``t = 0``)."""

    name: str
    vertices: np.ndarray
    faces: np.ndarray
    law: tuple[float, ...]
    motion: MeshMotion = field(default_factory=MeshMotion)
    mouths: np.ndarray = field(default_factory=lambda: np.zeros((0, MOUTH_COLUMNS)), compare=False)

    def __post_init__(self):
        if len(self.law) != PAIR_SIZE:
            raise ValueError(f"mesh {self.name!r}: a law block has {PAIR_SIZE} values, not {len(self.law)}")
        if np.shape(self.mouths)[1:] != (MOUTH_COLUMNS,):
            raise ValueError(f"mesh {self.name!r}: mouths are rows of {MOUTH_COLUMNS} values (mouth_rows)")

    @cached_property
    def topology(self) -> dict[str, np.ndarray]:
        """The mesh's edges, normal cones and vertex neighbours (:func:`mesh_topology`), built once."""
        return mesh_topology(self.vertices, self.faces, self.name)


@dataclass(frozen=True)
class MeshDescription:
    """What files and figures draw of the meshes: each mesh's name, vertices where it is at
    ``t = 0`` [m], triangles and motion row (``MO_*``)."""

    names: tuple[str, ...]
    vertices: tuple[np.ndarray, ...]
    faces: tuple[np.ndarray, ...]
    motion: np.ndarray

    table: np.ndarray = field(default_factory=lambda: np.zeros((1, TABLE_COLUMNS)))

    def posed(self, t: float, tray_z: float = 0.0) -> list[tuple[str, np.ndarray, np.ndarray]]:
        """Each mesh as ``(name, vertices (V, 3) [m], triangles)`` at time ``t`` [s], the tray at
        height ``tray_z`` [m] (a prescribed tray's height at t): the kernel's own pose
        (:func:`mesh_poses`)."""
        pose = np.zeros((len(self.motion), POSE_COLUMNS))
        mesh_poses(np.ascontiguousarray(self.motion), 0.0, 0.0, float(t), pose, self.table)  # tray added below
        out = []
        for m, (name, v, f, mo) in enumerate(zip(self.names, self.vertices, self.faces, self.motion)):
            rot = pose[m, PO_R : PO_R + 9].reshape(3, 3)
            p0 = mo[[MO_PX, MO_PY, MO_PZ]] if pose[m, PO_SPINS] else np.zeros(3)
            shift = pose[m, [PO_TX, PO_TY, PO_TZ]].copy()
            if mo[MO_TRAY] > 0.0:
                shift[2] += tray_z
            out.append((name, p0 + (v - p0) @ rot.T + shift, f))
        return out


def bounding_circles(verts: np.ndarray, tris: np.ndarray) -> np.ndarray:
    """Each triangle's centroid and the largest squared distance from it to a vertex
    (``TRI_SPHERE_COLUMNS``): the circle in its plane that holds it."""
    tv = np.asarray(verts, dtype=np.float64)[np.asarray(tris, dtype=np.int64)]  # (T, 3, 3)
    centre = tv.mean(axis=1)
    rho2 = np.max(np.sum((tv - centre[:, None, :]) ** 2, axis=2), axis=1)
    out = np.zeros((len(tv), TRI_SPHERE_COLUMNS))
    out[:, [TS_X, TS_Y, TS_Z]] = centre
    out[:, TS_RHO2] = rho2 * (1.0 + 1e-12)  # a hair larger: rounding never drops a touched triangle
    return np.ascontiguousarray(out)


def _join_mouths(groups: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """The mouths of each mesh as one array (a dummy row if none) and each mesh's first row."""
    counts = [len(g) for g in groups]
    start = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
    rows = [np.asarray(g, dtype=np.float64).reshape(-1, MOUTH_COLUMNS) for g in groups]
    rows.append(np.zeros((1, MOUTH_COLUMNS)))
    return np.ascontiguousarray(np.concatenate(rows)), start


@register_provider
class MeshWalls(ExternalProvider):
    """The meshes of a scenario installed in an engine of ``n`` seeds; ``reach`` [m]: the largest
    seed radius (the grids list every triangle within it of a cell); ``guard`` [m]: a seed below
    this height has fallen through the meshes and stops the run (a mesh tray's lowest point, less
    the vibration and a seed)."""

    name = "mesh_walls"

    def __init__(self, n: int, meshes: list[MeshWall], reach: float, guard: float = -math.inf):
        if not meshes:
            raise ValueError("MeshWalls: no meshes")
        self.meshes = list(meshes)
        self.names = [m.name for m in meshes]
        skin = LIST_SKIN_FRACTION * reach
        verts, tris, normal, tri_edge, edge_vert, edge_tri, edge_out = [], [], [], [], [], [], []
        vert_start, vert_nbr, cell_start, cell_tri, grid = [], [], [], [], []
        v0 = t0 = e0 = c0 = 0
        for mesh in meshes:
            topo = mesh.topology
            geom, cs, ct = triangle_grid(mesh.vertices, mesh.faces, 1.001 * (reach + skin))
            grid.append([*geom, c0, t0, e0, v0])
            verts.append(np.asarray(mesh.vertices, dtype=np.float64))
            tris.append(np.asarray(mesh.faces, dtype=np.int64) + v0)
            normal.append(topo["normal"])
            tri_edge.append(topo["tri_edge"] + e0)
            edge_vert.append(topo["edge_vert"] + v0)
            edge_tri.append(np.where(topo["edge_tri"] >= 0, topo["edge_tri"] + t0, -1))
            edge_out.append(topo["edge_out"])
            vs = topo["vert_start"] + (vert_start[-1][-1] if vert_start else 0)
            vert_start.append(vs if not vert_start else vs[1:])
            vert_nbr.append(topo["vert_nbr"] + v0)
            base = cell_start[-1][-1] if cell_start else 0
            cell_start.append(cs + base if not cell_start else (cs + base)[1:])
            cell_tri.append(ct + t0)
            c0 += len(cs) - 1
            t0 += len(mesh.faces)
            e0 += len(topo["edge_vert"])
            v0 += len(mesh.vertices)
        threads = numba.config.NUMBA_NUM_THREADS
        cat = np.concatenate
        motion = np.array([m.motion.row() for m in meshes])
        tables, k = [], 0
        for row, mesh in zip(motion, meshes):
            tab = mesh.motion.kernel_table()
            row[MO_TABLE0], row[MO_TABLE1] = k, k + len(tab)
            tables.append(tab)
            k += len(tab)
        tables.append(np.zeros((1, TABLE_COLUMNS)))  # a row, so the array is never empty
        mouths, mouth_start = _join_mouths([m.mouths for m in meshes])
        self._arrays = MeshWallArrays(
            motion,
            np.zeros((len(meshes), POSE_COLUMNS)),
            np.ascontiguousarray(cat(tables)),
            np.array(grid, dtype=np.float64),
            cat(cell_start).astype(np.int64),
            cat(cell_tri).astype(np.int64),
            np.ascontiguousarray(cat(verts)),
            np.ascontiguousarray(cat(tris)),
            np.ascontiguousarray(cat(normal)),
            bounding_circles(cat(verts), cat(tris)),
            np.ascontiguousarray(cat(tri_edge)),
            np.ascontiguousarray(cat(edge_vert)),
            np.ascontiguousarray(cat(edge_tri)),
            np.ascontiguousarray(cat(edge_out)),
            cat(vert_start).astype(np.int64),
            cat(vert_nbr).astype(np.int64),
            np.concatenate([np.asarray(m.law, dtype=np.float64) for m in meshes]),
            mouths,
            mouth_start,
            np.zeros((n, len(meshes), TRI_LIST_SIZE), dtype=np.int64),
            np.full((n, len(meshes)), LIST_STALE, dtype=np.int64),
            np.zeros((n, len(meshes), 3)),
            np.array([skin]),
            -np.ones((n, MAX_MESH_CONTACTS), dtype=np.int64),
            np.zeros((n, MAX_MESH_CONTACTS, 3)),
            np.zeros((n, MAX_MESH_CONTACTS, SLOT_XI_COLUMNS)),
            np.zeros((threads, MAX_CANDIDATES, CANDIDATE_COLUMNS)),
            np.zeros((threads, MAX_MESH_CONTACTS, OLD_COLUMNS)),
            np.array([guard], dtype=np.float64),
            np.zeros(n, dtype=np.uint8),
            np.zeros((n, 3)),
            np.zeros((n, 3)),
            np.zeros(n),
        )

    @property
    def arrays(self) -> MeshWallArrays:
        return self._arrays

    def set_mouths(self, name: str, mouths: np.ndarray) -> None:
        """Give mesh ``name`` the holes ``mouths`` (:func:`mouth_rows`, body frame), in place of
        any it had; before the provider is combined with another (``CombinedProviders`` holds
        the arrays it was made with)."""
        a = self._arrays
        m = self.names.index(name)
        groups = [a.mouths[a.mouth_start[k] : a.mouth_start[k + 1]] for k in range(len(self.names))]
        groups[m] = np.asarray(mouths, dtype=np.float64).reshape(-1, MOUTH_COLUMNS)
        joined, start = _join_mouths(groups)
        self._arrays = a._replace(mouths=joined, mouth_start=start)

    def state(self) -> dict[str, np.ndarray]:
        a = self._arrays
        st = {f"mesh_{k}": np.asarray(getattr(a, k)).copy() for k in MeshWallArrays._fields}
        st["mesh_names"] = np.array([n.encode() for n in self.names], dtype="S")
        return st

    @classmethod
    def from_state(cls, st: dict) -> MeshWalls:
        walls = cls.__new__(cls)
        walls.meshes = []
        walls.names = [bytes(x).decode() for x in np.asarray(st["mesh_names"])]
        st = dict(st)
        if "mesh_tri_sphere" not in st:  # a state saved before the bounding circles
            st["mesh_tri_sphere"] = bounding_circles(st["mesh_verts"], st["mesh_tris"])
        if "mesh_tray_fz" not in st:  # a state saved before the dynamic tray carried meshes
            st["mesh_tray_fz"] = np.zeros(len(st["mesh_slot_mesh"]))
        if "mesh_tri_list" not in st:  # a state saved before the seeds' triangle lists: built at the next step
            n, m = len(st["mesh_slot_mesh"]), len(walls.names)
            st["mesh_tri_list"] = np.zeros((n, m, TRI_LIST_SIZE), dtype=np.int64)
            st["mesh_tri_count"] = np.full((n, m), LIST_STALE, dtype=np.int64)
            st["mesh_tri_ref"] = np.zeros((n, m, 3))
            st["mesh_list_skin"] = np.array([0.0])
        if "mesh_mouths" not in st:  # a state saved before meshes had mouths
            st["mesh_mouths"], st["mesh_mouth_start"] = _join_mouths([np.zeros((0, MOUTH_COLUMNS))] * len(walls.names))
        walls._arrays = MeshWallArrays(*(np.ascontiguousarray(st[f"mesh_{k}"]).copy() for k in MeshWallArrays._fields))
        return walls

    @property
    def description(self) -> MeshDescription:
        a = self._arrays
        g = a.grid
        v_ends = [*g[1:, GR_VERT0].astype(int), len(a.verts)]
        t_ends = [*g[1:, GR_TRI0].astype(int), len(a.tris)]
        verts, faces = [], []
        for m in range(len(g)):
            v0, t0 = int(g[m, GR_VERT0]), int(g[m, GR_TRI0])
            verts.append(a.verts[v0 : v_ends[m]].copy())
            faces.append(a.tris[t0 : t_ends[m]] - v0)
        return MeshDescription(tuple(self.names), tuple(verts), tuple(faces), a.motion.copy(), a.table.copy())

    def forget(self, seeds: np.ndarray) -> None:
        a = self._arrays
        a.slot_mesh[seeds] = -1
        a.slot_xi[seeds] = 0.0
        a.tri_count[seeds] = LIST_STALE
        a.ext_set[seeds] = 0
        a.ext_force[seeds] = 0.0
        a.ext_torque[seeds] = 0.0
        a.tray_fz[seeds] = 0.0

    def evaluate(self, pos, vel, omega, radius, mass, p, t: float, dt_hist: float = 0.0) -> tuple[np.ndarray, ...]:
        """The meshes' forces [N] and torques [N m] on seeds at ``pos`` [m] moving at ``vel``
        [m/s], ``omega`` [rad/s] at time ``t`` [s], outside an engine (``dt_hist`` > 0 grows the
        springs as a step would); returns copies of both and the error slots."""
        err = np.zeros(ERR_SIZE, dtype=np.int64)
        f64 = lambda x: np.ascontiguousarray(x, dtype=np.float64)  # noqa: E731
        seeds = (f64(pos), f64(vel), f64(omega), f64(radius), 1.0 / f64(mass))
        tray_z, tray_v, _ = prescribed_motion(f64(p), t)  # (a dynamic tray: at rest at 0)
        mesh_forces(*seeds, f64(p), t, tray_z, tray_v, dt_hist, err, *self._arrays)
        return self._arrays.ext_force.copy(), self._arrays.ext_torque.copy(), err

    def contacts(self, i: int) -> list[tuple[str, np.ndarray]]:
        """Seed i's mesh contacts at the last step: ``(mesh name, world normal)`` each."""
        a = self._arrays
        return [(self.names[int(m)], a.slot_normal[i, k].copy()) for k, m in enumerate(a.slot_mesh[i]) if m >= 0]

    def explain_overlap(self, eng, seeds: tuple[int, ...]) -> str | None:
        touching = sorted({name for i in seeds for name, _ in self.contacts(i)})
        if not touching:
            return None
        return (
            f"seed {seeds[0]} overlaps the mesh {', '.join(touching)} too deeply: the mesh moves too fast for the "
            "step or its contact is too soft; reduce run.timestep or the mesh's speed, or stiffen its material"
        )


__all__ = [
    "MeshDescription",
    "MeshError",
    "MeshMotion",
    "MeshWall",
    "MeshWallArrays",
    "MeshWalls",
    "mesh_forces",
    "mesh_poses",
    "motion_table",
    "mouth_rows",
    "rim_offset",
    "table_pose",
]
