"""One batch of contacts through the contact laws, by numba and by Warp, to compare their bits.

A batch (:func:`random_contacts`) is a dict of float64 columns, one row per contact: the normal
``n`` (unit), the overlap ``delta`` [m], the relative surface velocity ``v`` [m/s] and angular
velocity ``w`` [rad/s], the tangential and rolling springs ``xi``, ``xr`` [m], the radii ``ri``,
``rj`` [m] (``rj = 0``: a wall), the partners ``i``, ``j`` (int32, into ``inv_mass`` [1/kg]),
``clamp`` (0/1), the spring's time step ``dt_hist`` [s] and the step ``dt`` [s], and the pair's
``inv_inertia`` [1/(kg m^2)]. :func:`evaluate_numba` and :func:`evaluate_warp` give the same
columns back: the force ``f`` [N], the new springs ``xi``, ``xr``, the normal force ``fn`` [N]
and the rolling torque ``m`` [N m], from :func:`~vibroseed.engine.contact_laws.contact_force`
and :func:`~vibroseed.engine.contact_laws.rolling_torque` as the engine calls them.

:func:`law_table` lists every law the sub-model registry admits (each combination of codes that
``params.pack`` accepts, with random parameters of the right size), so a new sub-model is
checked as soon as its code is known.
"""

import itertools

import numpy as np
from numba import njit

from ..engine import contact_laws as cl
from ..engine import space, walls

#: A batch's columns, in the order the kernels take them.
INPUTS = ("n", "delta", "v", "w", "xi", "xr", "ri", "rj", "i", "j", "inv_mass", "clamp", "dt_hist", "dt", "inv_inertia")
#: Columns of a batch's output, with their widths.
OUTPUTS = {"f": 3, "xi": 3, "fn": 1, "m": 3, "xr": 3}


def law_table(rng: np.random.Generator) -> list[tuple[float, ...]]:
    """Every admissible combination of sub-model codes as a law block, with random parameters
    of the sizes a seed contact has (kn ~ 1e2-1e4 N/m, E* ~ 1e6-1e8 Pa, mu 0.1-0.9, ...)."""
    columns = (cl.PAIR_NORMAL, cl.PAIR_DAMPING, cl.PAIR_TANGENTIAL, cl.PAIR_ROLLING)
    laws = []
    for codes in itertools.product(*(cl.KNOWN_SUBMODELS[c] for c in columns)):
        chosen = dict(zip(columns, codes))
        hertz = chosen[cl.PAIR_NORMAL] == cl.NORMAL_HERTZ
        if not hertz and any(chosen[c] in cl.NEEDS_HERTZ.get(c, ()) for c in columns):
            continue  # params.pack refuses a Hertzian sub-model after hooke
        law = [0.0] * cl.PAIR_SIZE
        for c, code in chosen.items():
            law[c] = float(code)
        stiff = 10.0 ** rng.uniform(6, 8) if hertz else 10.0 ** rng.uniform(2, 4)
        law[cl.PAIR_KN] = stiff  # kn [N/m] or E* [Pa]
        law[cl.PAIR_CN] = (
            rng.uniform(0.05, 1.5) if chosen[cl.PAIR_DAMPING] == cl.DAMPING_HERTZIAN else rng.uniform(1e-3, 1e-1)
        )
        law[cl.PAIR_KT] = stiff * rng.uniform(0.3, 1.0)
        law[cl.PAIR_CT] = (
            rng.uniform(0.05, 1.5) if chosen[cl.PAIR_TANGENTIAL] == cl.TANGENTIAL_MINDLIN else rng.uniform(1e-3, 1e-1)
        )
        law[cl.PAIR_MU] = rng.uniform(0.1, 0.9)
        law[cl.PAIR_MU_R] = rng.uniform(0.01, 0.3)
        law[cl.PAIR_K_R] = 10.0 ** rng.uniform(2, 4)
        law[cl.PAIR_C_R] = rng.uniform(1e-4, 1e-2)
        laws.append(tuple(law))
    return laws


def random_contacts(rng: np.random.Generator, n: int, n_seeds: int = 64) -> dict[str, np.ndarray]:
    """``n`` random contacts among ``n_seeds`` seeds of ~1 mm: overlaps up to 5 % of the radius,
    velocities up to 1 m/s, springs from none to far past the Coulomb cap and with a part along
    the normal (so every branch of the laws runs), a quarter of them walls, a quarter without
    rolling, half of them clamped."""
    normal = rng.normal(size=(n, 3))
    normal /= np.linalg.norm(normal, axis=1, keepdims=True)
    radius = rng.uniform(0.8e-3, 1.2e-3, size=(n, 2))
    wall = rng.random(n) < 0.25
    spring_scale = 10.0 ** rng.uniform(-9, -4, size=(n, 1))
    spring = rng.normal(size=(n, 3)) * spring_scale
    spring[rng.random(n) < 0.1] = 0.0
    rolling_spring = rng.normal(size=(n, 3)) * 10.0 ** rng.uniform(-9, -4, size=(n, 1))
    spin = rng.normal(size=(n, 3)) * 50.0
    spin[rng.random(n) < 0.25] = 0.0
    i = rng.integers(0, n_seeds, size=n).astype(np.int32)
    j = ((i + rng.integers(1, n_seeds, size=n)) % n_seeds).astype(np.int32)
    mass = rng.uniform(1e-6, 5e-6, size=n_seeds)
    inertia = 0.4 * mass[i] * radius[:, 0] ** 2
    return {
        "n": normal,
        "delta": rng.uniform(0.0, 0.05, size=n) * radius[:, 0],
        "v": rng.normal(size=(n, 3)) * 0.3,
        "w": spin,
        "xi": spring,
        "xr": rolling_spring,
        "ri": radius[:, 0].copy(),
        "rj": np.where(wall, 0.0, radius[:, 1]),
        "i": i,
        "j": j,
        "inv_mass": 1.0 / mass,
        "clamp": (rng.random(n) < 0.5).astype(np.int32),
        "dt_hist": np.where(rng.random(n) < 0.1, 0.0, 1e-6),
        "dt": np.full(n, 1e-6),
        "inv_inertia": np.where(wall, 1.0 / inertia, 2.0 / inertia),
    }


def _outputs(n: int) -> dict[str, np.ndarray]:
    return {k: np.zeros((n, w)) if w > 1 else np.zeros(n) for k, w in OUTPUTS.items()}


@njit(cache=True)
def _numba_batch(
    law, nrm, delta, v, w, xi, xr, ri, rj, i, j, inv_mass, clamp, dt_hist, dt, inv_inertia, f, xi_out, fn_out, m, xr_out
):
    for c in range(delta.shape[0]):
        fx, fy, fz, x0, x1, x2, fn = cl.contact_force(
            law, nrm[c, 0], nrm[c, 1], nrm[c, 2], delta[c], v[c, 0], v[c, 1], v[c, 2],
            xi[c, 0], xi[c, 1], xi[c, 2], clamp[c] != 0, dt_hist[c], ri[c], rj[c], inv_mass, i[c], j[c],
        )  # fmt: skip
        r_eff = ri[c] * rj[c] / (ri[c] + rj[c]) if rj[c] > 0.0 else ri[c]
        mx, my, mz, y0, y1, y2 = cl.rolling_torque(
            law, nrm[c, 0], nrm[c, 1], nrm[c, 2], w[c, 0], w[c, 1], w[c, 2], fn, r_eff,
            xr[c, 0], xr[c, 1], xr[c, 2], dt_hist[c], inv_inertia[c], dt[c],
        )  # fmt: skip
        f[c, 0], f[c, 1], f[c, 2] = fx, fy, fz
        xi_out[c, 0], xi_out[c, 1], xi_out[c, 2] = x0, x1, x2
        fn_out[c] = fn
        m[c, 0], m[c, 1], m[c, 2] = mx, my, mz
        xr_out[c, 0], xr_out[c, 1], xr_out[c, 2] = y0, y1, y2


def evaluate_numba(law: tuple[float, ...], batch: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """The batch through the numba-compiled laws (the CPU engine's code)."""
    out = _outputs(batch["delta"].shape[0])
    b = batch
    _numba_batch(
        tuple(float(x) for x in law), b["n"], b["delta"], b["v"], b["w"], b["xi"], b["xr"], b["ri"], b["rj"],
        b["i"], b["j"], b["inv_mass"], b["clamp"], b["dt_hist"], b["dt"], b["inv_inertia"],
        out["f"], out["xi"], out["fn"], out["m"], out["xr"],
    )  # fmt: skip
    return out


_warp_kernel = None


def _build_warp_kernel():
    global _warp_kernel
    if _warp_kernel is not None:
        return _warp_kernel
    from . import laws as wl

    L = wl.compile_laws()
    wp = wl.require_warp()
    f64 = wp.float64
    vec = wp.array2d(dtype=f64)
    col = wp.array(dtype=f64)
    ints = wp.array(dtype=wp.int32)

    def batch(
        law: L.Law, nrm: vec, delta: col, v: vec, w: vec, xi: vec, xr: vec, ri: col, rj: col, i: ints, j: ints,
        inv_mass: col, clamp: ints, dt_hist: col, dt: col, inv_inertia: col,
        f: vec, xi_out: vec, fn_out: col, m: vec, xr_out: vec,
    ):  # fmt: skip
        c = wp.tid()
        fx, fy, fz, x0, x1, x2, fn = L.contact_force(
            law, nrm[c, 0], nrm[c, 1], nrm[c, 2], delta[c], v[c, 0], v[c, 1], v[c, 2],
            xi[c, 0], xi[c, 1], xi[c, 2], clamp[c] != 0, dt_hist[c], ri[c], rj[c], inv_mass, i[c], j[c],
        )  # fmt: skip
        r_eff = ri[c]
        if rj[c] > f64(0.0):
            r_eff = ri[c] * rj[c] / (ri[c] + rj[c])
        mx, my, mz, y0, y1, y2 = L.rolling_torque(
            law, nrm[c, 0], nrm[c, 1], nrm[c, 2], w[c, 0], w[c, 1], w[c, 2], fn, r_eff,
            xr[c, 0], xr[c, 1], xr[c, 2], dt_hist[c], inv_inertia[c], dt[c],
        )  # fmt: skip
        f[c, 0] = fx
        f[c, 1] = fy
        f[c, 2] = fz
        xi_out[c, 0] = x0
        xi_out[c, 1] = x1
        xi_out[c, 2] = x2
        fn_out[c] = fn
        m[c, 0] = mx
        m[c, 1] = my
        m[c, 2] = mz
        xr_out[c, 0] = y0
        xr_out[c, 1] = y1
        xr_out[c, 2] = y2

    kernel = wp.kernel(batch, module="unique")
    kernel.module.options.update(wl.MODULE_OPTIONS)
    _warp_kernel = kernel
    return _warp_kernel


def evaluate_warp(law: tuple[float, ...], batch: dict[str, np.ndarray], device: str = "cpu") -> dict[str, np.ndarray]:
    """The batch through the Warp-compiled laws on ``device`` (``cpu`` or ``cuda:N``)."""
    from . import laws as wl

    wp = wl.require_warp()
    kernel = _build_warp_kernel()
    n = batch["delta"].shape[0]
    names = (
        "n",
        "delta",
        "v",
        "w",
        "xi",
        "xr",
        "ri",
        "rj",
        "i",
        "j",
        "inv_mass",
        "clamp",
        "dt_hist",
        "dt",
        "inv_inertia",
    )
    inputs = [wl.law_vector(law)] + [wp.array(np.ascontiguousarray(batch[k]), device=device) for k in names]
    outs = {k: wp.zeros((n, wdt) if wdt > 1 else n, dtype=wp.float64, device=device) for k, wdt in OUTPUTS.items()}
    wp.launch(kernel, dim=n, inputs=inputs + list(outs.values()), device=device)
    return {k: a.numpy() for k, a in outs.items()}


# -- the wall laws and the minimum image -------------------------------------------------------
#: Columns of :func:`evaluate_walls_numba`'s output per seed and wall: the normal, the overlap
#: [m] and the wall's vertical velocity [m/s] (``wall_contact``), then the floor's overlap and
#: velocity (``floor_contact``, on the same row), then the seed's minimum-image x and y [m]
#: about the origin (``minimum_image`` of its position, with periods ``lx``, ``ly``).
WALL_OUTPUTS = 9


@njit(cache=True)
def _numba_walls(table, pos, radius, tray_z, tray_vz, lx, ly, out):
    for i in range(pos.shape[0]):
        for w in range(table.shape[0]):
            nx, ny, nz, delta, vz = walls.wall_contact(
                table, w, pos[i, 0], pos[i, 1], pos[i, 2], radius[i], tray_z, tray_vz
            )
            fdelta, fvz = walls.floor_contact(table, w, pos[i, 2], radius[i], tray_z, tray_vz)
            mx, my = space.minimum_image(pos[i, 0], pos[i, 1], lx, ly)
            out[i, w, 0], out[i, w, 1], out[i, w, 2], out[i, w, 3], out[i, w, 4] = nx, ny, nz, delta, vz
            out[i, w, 5], out[i, w, 6], out[i, w, 7], out[i, w, 8] = fdelta, fvz, mx, my


def evaluate_walls_numba(table, pos, radius, tray_z, tray_vz, lx, ly) -> np.ndarray:
    """Every seed against every row of the wall table ``table`` (and the minimum image of its
    position) by the numba-compiled functions: ``(seeds, walls, WALL_OUTPUTS)``."""
    out = np.zeros((pos.shape[0], table.shape[0], WALL_OUTPUTS))
    _numba_walls(table, pos, radius, float(tray_z), float(tray_vz), float(lx), float(ly), out)
    return out


_warp_walls_kernel = None


def evaluate_walls_warp(table, pos, radius, tray_z, tray_vz, lx, ly, device: str = "cpu") -> np.ndarray:
    """As :func:`evaluate_walls_numba`, by the Warp-compiled functions on ``device``."""
    global _warp_walls_kernel
    from . import laws as wl

    wp = wl.require_warp()
    if _warp_walls_kernel is None:
        L = wl.compile_laws()
        f64 = wp.float64

        def walls_kernel(
            table: wp.array2d(dtype=f64),
            pos: wp.array2d(dtype=f64),
            radius: wp.array(dtype=f64),
            tray_z: f64,
            tray_vz: f64,
            lx: f64,
            ly: f64,
            out: wp.array3d(dtype=f64),
        ):
            i, w = wp.tid()
            nx, ny, nz, delta, vz = L.wall_contact(
                table, w, pos[i, 0], pos[i, 1], pos[i, 2], radius[i], tray_z, tray_vz
            )
            fdelta, fvz = L.floor_contact(table, w, pos[i, 2], radius[i], tray_z, tray_vz)
            mx, my = L.minimum_image(pos[i, 0], pos[i, 1], lx, ly)
            out[i, w, 0] = nx
            out[i, w, 1] = ny
            out[i, w, 2] = nz
            out[i, w, 3] = delta
            out[i, w, 4] = vz
            out[i, w, 5] = fdelta
            out[i, w, 6] = fvz
            out[i, w, 7] = mx
            out[i, w, 8] = my

        kernel = wp.kernel(walls_kernel, module="unique")
        kernel.module.options.update(wl.MODULE_OPTIONS)
        _warp_walls_kernel = kernel
    n, m = pos.shape[0], table.shape[0]
    out = wp.zeros((n, m, WALL_OUTPUTS), dtype=wp.float64, device=device)
    inputs = [
        wp.array(np.ascontiguousarray(table), dtype=wp.float64, device=device),
        wp.array(np.ascontiguousarray(pos), dtype=wp.float64, device=device),
        wp.array(np.ascontiguousarray(radius), dtype=wp.float64, device=device),
        wp.float64(tray_z),
        wp.float64(tray_vz),
        wp.float64(lx),
        wp.float64(ly),
        out,
    ]
    wp.launch(_warp_walls_kernel, dim=(n, m), inputs=inputs, device=device)
    return out.numpy()
