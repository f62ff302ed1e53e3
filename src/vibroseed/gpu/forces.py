"""The force sweep on NVIDIA Warp: the seeds' contacts, walls, gravity and the kick.

The kernels are :mod:`vibroseed.engine.forces`' two-pass reference, written for Warp, on the
same arrays (the packed neighbour list of :mod:`vibroseed.engine.neighbors`, the wall table,
the parameter vector): the contact, wall and rolling laws are the CPU engine's own functions
(:mod:`vibroseed.gpu.laws`), and every sum runs in the CPU engine's order, so one sweep gives
the CPU engine's bits.

* :func:`pair_rows` (a thread per seed i): each contact of row i (partners ``j > i``) is
  evaluated once; its force on i, ``n x f``, spring and (with rolling resistance) rolling torque
  and spring go to its slot.
* :func:`gather_kick` (a thread per seed): the seed sums its own slots in row order, then its
  lower row's (partners ``j < i``, increasing j) with the force negated, adds the walls of the
  table, an external force, gravity, kicks and (``drift``) makes the next step's drift; it
  writes its displacement since the list's build for the rebuild test.
* :func:`rebuild_test` (one thread): the box of the displacements and ``err[REBUILD_DUE]``
  (min and max are exact: the same decision in any order).

No floating-point atomics: each thread writes only its seed's and its own slots' memory. Unlike
the CPU engine's sweep the kernels keep no per-seed flags (the CPU engine's ``flags`` only let a
seed skip reads whose result it knows): a seed's lower row is always read, and a wall spring out
of contact is always zeroed, which is the state the flags describe. So the arrays shared with
the CPU engine end a sweep with the same bits, the flags aside.

The sweep is a building block of the Warp engine (issue 25): it runs on the CPU engine's state,
and ``tests/test_warp_engine.py`` checks it against :func:`vibroseed.engine.forces.contacts_and_kick`.
"""

import numpy as np

from ..engine import params as P
from ..engine.codes import ERR_CODE, ERR_NAN, ERR_OVERLAP, ERR_PARTNER, ERR_RUNAWAY, ERR_SEED, REBUILD_DUE
from ..engine.contact_laws import PAIR_SIZE
from ..engine.neighbors import C_CX, C_CY, C_CZ, C_FX, C_FY, C_FZ, C_MX, C_MY, C_MZ, C_XI, C_XR, XI_ROLLING
from ..engine.walls import FLOOR, WALL_KIND, WALL_LAW, WALL_MOTION, WITH_TRAY
from . import laws as wl
from . import require_warp

wp = require_warp()
wp.set_module_options(wl.MODULE_OPTIONS)  # this module's kernels: no contracted FMA, no adjoints
L = wl.compile_laws()

f64 = wp.float64
Vec = wp.array2d(dtype=f64)
Col = wp.array(dtype=f64)

# parameter-vector slots and codes, as Warp reads them (ints: indices; float64: compared with the vector)
CLAMP, PERIODIC, LX, LY, MAX_OVERLAP, DT, GRAVITY, SKIN = (
    P.CLAMP,
    P.PERIODIC,
    P.LX,
    P.LY,
    P.MAX_OVERLAP,
    P.DT,
    P.GRAVITY,
    P.SKIN,
)
SEED_SEED_LAW, TRAY_MODE = P.SEED_SEED_LAW, P.TRAY_MODE
TRAY_DYNAMIC = wp.constant(f64(P.TRAY_DYNAMIC))
FLOOR_KIND = wp.constant(f64(FLOOR))
MOVES_WITH_TRAY = wp.constant(f64(WITH_TRAY))


@wp.func
def pair_law(p: Col, base: wp.int32):
    """The law starting at ``p[base]`` as Warp's law vector (the numba engine's ``pair_law``)."""
    v = L.Law()
    for k in range(PAIR_SIZE):
        v[k] = p[base + k]
    return v


@wp.func
def seed_wall(
    i: wp.int32,
    w: wp.int32,
    ux: f64,
    uy: f64,
    uz: f64,
    delta: f64,
    vel: Vec,
    omega: Vec,
    r: f64,
    inv_mass: Col,
    inv_inertia: Col,
    wall_vz: f64,
    wall_xi: wp.array3d(dtype=f64),
    p: Col,
    law_start: wp.int32,
    clamp: wp.bool,
    dt_hist: f64,
    rolling: wp.bool,
):
    """One seed–wall contact, as :func:`vibroseed.engine.forces._wall`: force and torque on i."""
    law = pair_law(p, law_start)
    wx = r * omega[i, 0]
    wy = r * omega[i, 1]
    wz = r * omega[i, 2]
    vx = vel[i, 0] - (wy * uz - wz * uy)
    vy = vel[i, 1] - (wz * ux - wx * uz)
    vz = vel[i, 2] - wall_vz - (wx * uy - wy * ux)
    fx, fy, fz, x0, x1, x2, fn = L.contact_force(
        law,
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
        f64(0.0),
        inv_mass,
        i,
        i,
    )
    wall_xi[w, i, 0] = x0
    wall_xi[w, i, 1] = x1
    wall_xi[w, i, 2] = x2
    nr = L.neg(r)
    tx = nr * (uy * fz - uz * fy)
    ty = nr * (uz * fx - ux * fz)
    tz = nr * (ux * fy - uy * fx)
    if rolling and L.has_rolling(law):
        mx, my, mz, y0, y1, y2 = L.rolling_torque(
            law,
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
            inv_inertia[i],
            p[DT],
        )
        wall_xi[w, i, XI_ROLLING] = y0
        wall_xi[w, i, XI_ROLLING + 1] = y1
        wall_xi[w, i, XI_ROLLING + 2] = y2
        tx += mx
        ty += my
        tz += mz
    return fx, fy, fz, tx, ty, tz


@wp.func
def forget_wall_spring(wall_xi: wp.array3d(dtype=f64), w: wp.int32, i: wp.int32, rolling: wp.bool):
    """Seed i's springs on wall w set to zero (the contact is open)."""
    wall_xi[w, i, 0] = f64(0.0)
    wall_xi[w, i, 1] = f64(0.0)
    wall_xi[w, i, 2] = f64(0.0)
    if rolling:
        wall_xi[w, i, XI_ROLLING] = f64(0.0)
        wall_xi[w, i, XI_ROLLING + 1] = f64(0.0)
        wall_xi[w, i, XI_ROLLING + 2] = f64(0.0)


@wp.kernel
def pair_rows(
    pos: Vec,
    vel_pred: Vec,
    omega_pred: Vec,
    radius: Col,
    inv_mass: Col,
    inv_inertia: Col,
    up_start: wp.array(dtype=wp.int64),
    up_j: wp.array(dtype=wp.int32),
    slot_on: wp.array(dtype=wp.uint8),
    contact: Vec,
    p: Col,
    dt_hist: f64,
    err: wp.array(dtype=wp.int64),
    rolling: wp.bool,
):
    """Row i of the seed–seed contacts, as :func:`vibroseed.engine.forces._pair_row`."""
    i = wp.tid()
    clamp = p[CLAMP] > f64(0.0)
    periodic = p[PERIODIC] > f64(0.0)
    lx = p[LX]
    ly = p[LY]
    maxov = p[MAX_OVERLAP]
    law = pair_law(p, SEED_SEED_LAW)
    roll = rolling and L.has_rolling(law)
    dt = p[DT]
    ri = radius[i]
    for s in range(wp.int32(up_start[i]), wp.int32(up_start[i + 1])):
        j = up_j[s]
        dx = pos[i, 0] - pos[j, 0]
        dy = pos[i, 1] - pos[j, 1]
        dz = pos[i, 2] - pos[j, 2]
        if periodic:
            dx, dy = L.minimum_image(dx, dy, lx, ly)
        rj = radius[j]
        rs = ri + rj
        r2 = dx * dx + dy * dy + dz * dz
        if r2 >= rs * rs:
            if slot_on[s] != wp.uint8(0):  # the contact opened: its spring is forgotten
                slot_on[s] = wp.uint8(0)
                if roll:
                    contact[s, C_XR] = f64(0.0)
                    contact[s, C_XR + 1] = f64(0.0)
                    contact[s, C_XR + 2] = f64(0.0)
            continue
        if slot_on[s] == wp.uint8(0):  # a new contact starts with a relaxed spring
            slot_on[s] = wp.uint8(1)
            contact[s, C_XI] = f64(0.0)
            contact[s, C_XI + 1] = f64(0.0)
            contact[s, C_XI + 2] = f64(0.0)
        d = wp.sqrt(r2)
        inv = f64(1.0) / d
        ux = dx * inv
        uy = dy * inv
        uz = dz * inv
        delta = rs - d
        if delta > maxov * wp.min(ri, rj):
            err[ERR_CODE] = wp.int64(ERR_OVERLAP)
            err[ERR_SEED] = wp.int64(i)
            err[ERR_PARTNER] = wp.int64(j)
        wx = ri * omega_pred[i, 0] + rj * omega_pred[j, 0]
        wy = ri * omega_pred[i, 1] + rj * omega_pred[j, 1]
        wz = ri * omega_pred[i, 2] + rj * omega_pred[j, 2]
        vx = vel_pred[i, 0] - vel_pred[j, 0] - (wy * uz - wz * uy)
        vy = vel_pred[i, 1] - vel_pred[j, 1] - (wz * ux - wx * uz)
        vz = vel_pred[i, 2] - vel_pred[j, 2] - (wx * uy - wy * ux)
        cfx, cfy, cfz, x0, x1, x2, fn = L.contact_force(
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
            i,
            j,
        )
        contact[s, C_XI] = x0
        contact[s, C_XI + 1] = x1
        contact[s, C_XI + 2] = x2
        contact[s, C_FX] = cfx
        contact[s, C_FY] = cfy
        contact[s, C_FZ] = cfz
        contact[s, C_CX] = uy * cfz - uz * cfy
        contact[s, C_CY] = uz * cfx - ux * cfz
        contact[s, C_CZ] = ux * cfy - uy * cfx
        if roll:
            mx, my, mz, y0, y1, y2 = L.rolling_torque(
                law,
                ux,
                uy,
                uz,
                omega_pred[i, 0] - omega_pred[j, 0],
                omega_pred[i, 1] - omega_pred[j, 1],
                omega_pred[i, 2] - omega_pred[j, 2],
                fn,
                ri * rj / rs,
                contact[s, C_XR],
                contact[s, C_XR + 1],
                contact[s, C_XR + 2],
                dt_hist,
                inv_inertia[i] + inv_inertia[j],
                dt,
            )
            contact[s, C_XR] = y0
            contact[s, C_XR + 1] = y1
            contact[s, C_XR + 2] = y2
            contact[s, C_MX] = mx
            contact[s, C_MY] = my
            contact[s, C_MZ] = mz


@wp.kernel
def gather_kick(
    pos: Vec,
    vel: Vec,
    omega: Vec,
    vel_pred: Vec,
    omega_pred: Vec,
    radius: Col,
    inv_mass: Col,
    inv_inertia: Col,
    up_start: wp.array(dtype=wp.int64),
    slot_on: wp.array(dtype=wp.uint8),
    contact: Vec,
    lo_start: wp.array(dtype=wp.int64),
    lo_slot: wp.array(dtype=wp.int32),
    wall_xi: wp.array3d(dtype=f64),
    walls: Vec,
    force: Vec,
    torque: Vec,
    floor_fz: Col,
    p: Col,
    floor_z: f64,
    floor_vz: f64,
    kick: f64,
    dt_hist: f64,
    drift: wp.bool,
    pos_build: Vec,
    err: wp.array(dtype=wp.int64),
    ext_force: Vec,
    ext_torque: Vec,
    rolling: wp.bool,
    displacement: Vec,
):
    """Seed i's total force and torque, walls, kick and drift, as
    :func:`vibroseed.engine.forces._own_sum` then ``_gather_kick``; its displacement since the
    list's build goes to ``displacement[i]`` (for :func:`rebuild_test`)."""
    i = wp.tid()
    clamp = p[CLAMP] > f64(0.0)
    g = p[GRAVITY]
    dt = p[DT]
    h = f64(0.5) * dt
    maxov = p[MAX_OVERLAP]
    half_skin = f64(0.5) * p[SKIN]
    half_skin2 = half_skin * half_skin
    r = radius[i]
    # the own row, in row order (force and -n x f; rolling torques M / r)
    fx = f64(0.0)
    fy = f64(0.0)
    fz = f64(0.0)
    tx = f64(0.0)
    ty = f64(0.0)
    tz = f64(0.0)
    mx = f64(0.0)
    my = f64(0.0)
    mz = f64(0.0)
    for s in range(wp.int32(up_start[i]), wp.int32(up_start[i + 1])):
        if slot_on[s] != wp.uint8(0):
            fx += contact[s, C_FX]
            fy += contact[s, C_FY]
            fz += contact[s, C_FZ]
            tx -= contact[s, C_CX]
            ty -= contact[s, C_CY]
            tz -= contact[s, C_CZ]
            if rolling:
                mx += contact[s, C_MX]
                my += contact[s, C_MY]
                mz += contact[s, C_MZ]
    if rolling:
        tx += mx / r
        ty += my / r
        tz += mz / r
    # the lower row: the partners' slots, the force negated
    lmx = f64(0.0)
    lmy = f64(0.0)
    lmz = f64(0.0)
    for q in range(wp.int32(lo_start[i]), wp.int32(lo_start[i + 1])):
        s = lo_slot[q]
        if slot_on[s] != wp.uint8(0):
            fx -= contact[s, C_FX]
            fy -= contact[s, C_FY]
            fz -= contact[s, C_FZ]
            tx -= contact[s, C_CX]
            ty -= contact[s, C_CY]
            tz -= contact[s, C_CZ]
            if rolling:
                lmx -= contact[s, C_MX]
                lmy -= contact[s, C_MY]
                lmz -= contact[s, C_MZ]
    tx *= r
    ty *= r
    tz *= r
    if rolling:
        tx += lmx
        ty += lmy
        tz += lmz
    # the walls of the table: the floor (row 0) first, then any other
    ffz = f64(0.0)
    w0 = 0
    if walls.shape[0] > 0:
        if walls[0, WALL_KIND] == FLOOR_KIND:
            w0 = 1
            delta, wall_vz = L.floor_contact(walls, 0, pos[i, 2], r, floor_z, floor_vz)
            if delta > f64(0.0):
                if delta > maxov * r:
                    err[ERR_CODE] = wp.int64(ERR_OVERLAP)
                    err[ERR_SEED] = wp.int64(i)
                    err[ERR_PARTNER] = wp.int64(-1)  # wall_partner(0)
                wfx, wfy, wfz, wtx, wty, wtz = seed_wall(
                    i,
                    0,
                    f64(0.0),
                    f64(0.0),
                    f64(1.0),
                    delta,
                    vel_pred,
                    omega_pred,
                    r,
                    inv_mass,
                    inv_inertia,
                    wall_vz,
                    wall_xi,
                    p,
                    wp.int32(walls[0, WALL_LAW]),
                    clamp,
                    dt_hist,
                    rolling,
                )
                fx += wfx
                fy += wfy
                fz += wfz
                tx += wtx
                ty += wty
                tz += wtz
                if walls[0, WALL_MOTION] == MOVES_WITH_TRAY:
                    ffz += wfz
            else:
                forget_wall_spring(wall_xi, 0, i, rolling)
    for w in range(w0, walls.shape[0]):
        ux, uy, uz, delta, wall_vz = L.wall_contact(walls, w, pos[i, 0], pos[i, 1], pos[i, 2], r, floor_z, floor_vz)
        if delta > f64(0.0):
            if delta > maxov * r:
                err[ERR_CODE] = wp.int64(ERR_OVERLAP)
                err[ERR_SEED] = wp.int64(i)
                err[ERR_PARTNER] = wp.int64(-1 - w)  # wall_partner(w)
            wfx, wfy, wfz, wtx, wty, wtz = seed_wall(
                i,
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
                wp.int32(walls[w, WALL_LAW]),
                clamp,
                dt_hist,
                rolling,
            )
            fx += wfx
            fy += wfy
            fz += wfz
            tx += wtx
            ty += wty
            tz += wtz
            if walls[w, WALL_MOTION] == MOVES_WITH_TRAY:
                ffz += wfz
        else:
            forget_wall_spring(wall_xi, w, i, rolling)
    if (not drift) or p[TRAY_MODE] == TRAY_DYNAMIC:
        floor_fz[i] = ffz
    if ext_force.shape[0] != 0:
        fx += ext_force[i, 0]
        fy += ext_force[i, 1]
        fz += ext_force[i, 2]
        tx += ext_torque[i, 0]
        ty += ext_torque[i, 1]
        tz += ext_torque[i, 2]
    if not drift:
        force[i, 0] = fx
        force[i, 1] = fy
        force[i, 2] = fz
        torque[i, 0] = tx
        torque[i, 1] = ty
        torque[i, 2] = tz
    im = inv_mass[i]
    ii = inv_inertia[i]
    ax = fx * im * kick
    ay = fy * im * kick
    az = (fz * im - g) * kick
    bx = tx * ii * kick
    by = ty * ii * kick
    bz = tz * ii * kick
    px = pos[i, 0]
    py = pos[i, 1]
    pz = pos[i, 2]
    vx = vel[i, 0] + ax
    vy = vel[i, 1] + ay
    vz = vel[i, 2] + az
    wx = omega[i, 0] + bx
    wy = omega[i, 1] + by
    wz = omega[i, 2] + bz
    if not wp.isfinite(vx + vy + vz + px + py + pz):
        err[ERR_CODE] = wp.int64(ERR_NAN)
        err[ERR_SEED] = wp.int64(i)
    sx = f64(0.0)
    sy = f64(0.0)
    sz = f64(0.0)
    ex = f64(0.0)
    ey = f64(0.0)
    ez = f64(0.0)
    if drift:  # the next step's first half (as engine.forces._half_kick_predict_drift)
        vx += ax
        vy += ay
        vz += az
        wx += bx
        wy += by
        wz += bz
        vel_pred[i, 0] = vx + ax
        vel_pred[i, 1] = vy + ay
        vel_pred[i, 2] = vz + az
        omega_pred[i, 0] = wx + bx
        omega_pred[i, 1] = wy + by
        omega_pred[i, 2] = wz + bz
        sx = vx * dt
        sy = vy * dt
        sz = vz * dt
        px += sx
        py += sy
        pz += sz
        pos[i, 0] = px
        pos[i, 1] = py
        pos[i, 2] = pz
        ex = px - pos_build[i, 0]
        ey = py - pos_build[i, 1]
        ez = pz - pos_build[i, 2]
    else:  # where the next drift would take the seed
        hx = fx * im * h
        hy = fy * im * h
        hz = (fz * im - g) * h
        sx = (vx + hx) * dt
        sy = (vy + hy) * dt
        sz = (vz + hz) * dt
        ex = px + sx - pos_build[i, 0]
        ey = py + sy - pos_build[i, 1]
        ez = pz + sz - pos_build[i, 2]
    vel[i, 0] = vx
    vel[i, 1] = vy
    vel[i, 2] = vz
    omega[i, 0] = wx
    omega[i, 1] = wy
    omega[i, 2] = wz
    if sx * sx + sy * sy + sz * sz > half_skin2:
        err[ERR_CODE] = wp.int64(ERR_RUNAWAY)
        err[ERR_SEED] = wp.int64(i)
    displacement[i, 0] = ex
    displacement[i, 1] = ey
    displacement[i, 2] = ez


@wp.kernel
def rebuild_test(displacement: Vec, p: Col, err: wp.array(dtype=wp.int64)):
    """``err[REBUILD_DUE] = 1`` when the box of the displacements may have brought a pair from
    outside the list into contact (:func:`vibroseed.engine.forces._flag_rebuild`). One thread: a
    placeholder for a parallel min-max reduction (exact in any order)."""
    inf = f64(wp.inf)
    xlo = inf
    ylo = inf
    zlo = inf
    xhi = L.neg(inf)
    yhi = L.neg(inf)
    zhi = L.neg(inf)
    for k in range(displacement.shape[0]):
        xlo = wp.min(xlo, displacement[k, 0])
        xhi = wp.max(xhi, displacement[k, 0])
        ylo = wp.min(ylo, displacement[k, 1])
        yhi = wp.max(yhi, displacement[k, 1])
        zlo = wp.min(zlo, displacement[k, 2])
        zhi = wp.max(zhi, displacement[k, 2])
    hx = f64(0.5) * (xhi - xlo)
    hy = f64(0.5) * (yhi - ylo)
    hz = f64(0.5) * (zhi - zlo)
    half_skin = f64(0.5) * p[SKIN]
    if not (hx * hx + hy * hy + hz * hz <= half_skin * half_skin):
        err[REBUILD_DUE] = wp.int64(1)


#: The arrays a sweep reads and writes, by the names of the CPU engine's state
#: (:meth:`vibroseed.engine.Engine.state`), with their dtypes.
STATE_ARRAYS = {
    "pos": np.float64,
    "vel": np.float64,
    "omega": np.float64,
    "_vel_pred": np.float64,
    "_omega_pred": np.float64,
    "force": np.float64,
    "torque": np.float64,
    "floor_fz": np.float64,
    "wall_xi": np.float64,
    "slot_on": np.uint8,
    "contact": np.float64,
    "err": np.int64,
}


def sweep_engine_state(engine, state: dict, drift: bool, device: str = "cpu") -> dict:
    """One force sweep of the CPU engine ``engine``'s bed from ``state`` (copies of the arrays
    of :data:`STATE_ARRAYS`), by the Warp kernels on ``device``: the arrays after the sweep, as
    :func:`vibroseed.engine.forces.contacts_and_kick` leaves them (``kick = dt/2``, the spring
    grown by ``dt``; the tray at the engine's height and velocity)."""
    e = engine

    def arr(a):
        a = np.ascontiguousarray(a)
        return wp.array(a, dtype=wp.dtype_from_numpy(a.dtype), device=device)

    w = {k: arr(state[k]) for k in STATE_ARRAYS}
    n = e.n
    dt = e.dt
    displacement = wp.zeros((n, 3), dtype=wp.float64, device=device)
    statics = {
        "radius": arr(e.radius),
        "inv_mass": arr(e.inv_mass),
        "inv_inertia": arr(e.inv_inertia),
        "up_start": arr(e.up_start),
        "up_j": arr(e.up_j),
        "lo_start": arr(e.lo_start),
        "lo_slot": arr(e.lo_slot),
        "walls": arr(e.walls),
        "p": arr(e.params),
        "pos_build": arr(e.pos_build),
        "ext_force": arr(e.ext_force.reshape(-1, 3)),
        "ext_torque": arr(e.ext_torque.reshape(-1, 3)),
    }
    S = statics
    rolling = bool(e.rolling)
    wp.launch(
        pair_rows,
        dim=n,
        inputs=[
            w["pos"], w["_vel_pred"], w["_omega_pred"], S["radius"], S["inv_mass"], S["inv_inertia"],
            S["up_start"], S["up_j"], w["slot_on"], w["contact"], S["p"], dt, w["err"], rolling,
        ],
        device=device,
    )  # fmt: skip
    wp.launch(
        gather_kick,
        dim=n,
        inputs=[
            w["pos"], w["vel"], w["omega"], w["_vel_pred"], w["_omega_pred"], S["radius"], S["inv_mass"],
            S["inv_inertia"], S["up_start"], w["slot_on"], w["contact"], S["lo_start"], S["lo_slot"], w["wall_xi"],
            S["walls"], w["force"], w["torque"], w["floor_fz"], S["p"], e.tray_z, e.tray_velocity, 0.5 * dt, dt,
            drift, S["pos_build"], w["err"], S["ext_force"], S["ext_torque"], rolling, displacement,
        ],
        device=device,
    )  # fmt: skip
    wp.launch(rebuild_test, dim=1, inputs=[displacement, S["p"], w["err"]], device=device)
    return {k: a.numpy() for k, a in w.items()}


@wp.kernel
def kick_drift(
    pos: Vec,
    vel: Vec,
    omega: Vec,
    vel_pred: Vec,
    omega_pred: Vec,
    force: Vec,
    torque: Vec,
    inv_mass: Col,
    inv_inertia: Col,
    g: f64,
    dt: f64,
):
    """The first half of velocity Verlet, as :func:`vibroseed.engine.forces.kick_drift`."""
    i = wp.tid()
    h = f64(0.5) * dt
    im = inv_mass[i]
    ii = inv_inertia[i]
    ax = force[i, 0] * im * h
    ay = force[i, 1] * im * h
    az = (force[i, 2] * im - g) * h
    bx = torque[i, 0] * ii * h
    by = torque[i, 1] * ii * h
    bz = torque[i, 2] * ii * h
    vx = vel[i, 0] + ax
    vy = vel[i, 1] + ay
    vz = vel[i, 2] + az
    wx = omega[i, 0] + bx
    wy = omega[i, 1] + by
    wz = omega[i, 2] + bz
    vel[i, 0] = vx
    vel[i, 1] = vy
    vel[i, 2] = vz
    omega[i, 0] = wx
    omega[i, 1] = wy
    omega[i, 2] = wz
    vel_pred[i, 0] = vx + ax
    vel_pred[i, 1] = vy + ay
    vel_pred[i, 2] = vz + az
    omega_pred[i, 0] = wx + bx
    omega_pred[i, 1] = wy + by
    omega_pred[i, 2] = wz + bz
    pos[i, 0] = pos[i, 0] + vx * dt
    pos[i, 1] = pos[i, 1] + vy * dt
    pos[i, 2] = pos[i, 2] + vz * dt


@wp.kernel
def serial_sum(values: Col, out: Col):
    """``out[0]``: the sum of ``values`` in index order, by one thread (the CPU engine's
    ``integrate._sum``: the same bits; the dynamic tray's load)."""
    s = f64(0.0)
    for k in range(values.shape[0]):
        s += values[k]
    out[0] = s
