"""Contact laws: every contact force of the engine, as plain scalar functions (one module).

A contact is four sub-models, as in LAMMPS' GRANULAR package (``granular_model``,
``gran_sub_mod_*``): **normal** (the elastic normal force, given as a stiffness ``k(delta)``
with ``f = k delta``), **damping** (the normal dashpot's coefficient ``eta``, with
``f_d = -eta v_n``), **tangential** (the tangential spring and dashpot on the contact's history
``xi``, capped by Coulomb friction) and **rolling** (a torque resisting the relative rolling of the
two bodies, :func:`rolling_torque`). A pair
type's choice of sub-models and their parameters is its *law*: a block of the engine's
parameter vector (``PAIR_*`` columns below; :func:`vibroseed.engine.params.pack` writes the
blocks, :func:`pair_law` reads one as a tuple of scalars), the same for seed–seed, seed–wall
and seed–plate contacts, and :func:`contact_force` is the one dispatcher every call site uses.

Adding a sub-model is one code below (and in :data:`KNOWN_SUBMODELS`), one law function, one
branch in its selector (:func:`normal_stiffness`, :func:`damping_coefficient`,
:func:`tangential_coefficients`), and one row in the Python registry
(:mod:`vibroseed.scenario.contact_models`).

The bodies are scalar arithmetic with explicit fused multiply-adds (:func:`fma`) and
``sqrt``, no numpy and no arrays, so that a second compiler compiles the same source: NVIDIA
Warp, for the GPU engine (:mod:`vibroseed.gpu.laws` binds the names of the *vocabulary* below to
Warp's and compiles every law function from this file; the tests check that the two compilers
give the same bits). Every function is inlined into its callers: a call would
make the caller spill and reload every value it holds in a register. The FMAs shorten the
chain of dependent operations and round once instead of twice; every kernel gets the same
operations, so the sweep and the two-pass reference agree bit for bit, and no fast-math flag
is needed (the NaN guard still sees NaN).

Sign conventions: ``n`` points from the partner to seed i; ``v`` is the velocity of i's surface
relative to the partner's at the contact point; forces act on seed i. SI units.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from numba import njit, types
from numba.extending import intrinsic

# -- the vocabulary of the law bodies ----------------------------------------------------------
# Besides arithmetic, comparisons, ``abs``, ``min`` and this module's constants, the bodies use
# only these names and the annotations below (which numba ignores). :mod:`vibroseed.gpu.laws`
# binds them to Warp's: every scalar float64, a law a vector of PAIR_SIZE float64, the
# sub-model codes float64, every float literal written ``f64(...)`` (Warp reads a bare ``0.0``
# as float32) and every negation ``neg(x)`` (Warp's unary minus is ``0 - x``, which turns -0 into
# +0; ``neg`` flips the sign bit under both compilers).
Real = float  # a float64 scalar [SI]
Law = tuple  # a law block (:func:`pair_law`): PAIR_SIZE float64 values
Flag = bool  # a switch of the caller's (``clamp``)
Index = int  # a seed's index
Masses = Sequence[float]  # the seeds' inverse masses [1/kg], indexed by seed
Table = Sequence[Sequence[float]]  # a float64 table, indexed [row, column] (the walls')
f64 = float  # a float64 literal
sqrt = math.sqrt
NAN = math.nan  # what a sub-model code no selector knows gives (refused when the law is packed)
FOUR_THIRDS = 4.0 / 3.0  # Hertz's 4/3

# -- sub-model codes (a law's PAIR_NORMAL, PAIR_DAMPING, PAIR_TANGENTIAL, PAIR_ROLLING) --------
NORMAL_HOOKE = 0  # f = kn delta (paper eq. 1; LAMMPS "hooke")
NORMAL_HERTZ = 1  # f = 4/3 E* sqrt(R*) delta^(3/2) (Hertz 1882; LAMMPS "hertz/material")
DAMPING_VELOCITY = 0  # eta = cn, constant (paper eq. 1; LAMMPS "damping velocity")
DAMPING_HERTZIAN = 1  # eta = gamma_n sqrt(m* E* a), a = sqrt(R* delta) (EDEM, LAMMPS tsuji / coeff_restitution)
TANGENTIAL_LINEAR_HISTORY = 0  # kt, ct on the history, Coulomb cap (LAMMPS "linear_history")
TANGENTIAL_MINDLIN = 1  # kt = 8 G* a, eta_t = gamma_t sqrt(m* G* a) on the history (LAMMPS "mindlin")
ROLLING_NONE = 0  # no rolling resistance (LAMMPS "rolling none")
ROLLING_CONSTANT = 1  # constant directional torque mu_r R* |f_n| against the rolling (EDEM's standard rolling friction)
ROLLING_SDS = 2  # spring-dashpot-slider on the rolling history (elastic-plastic "type C"; LAMMPS "rolling sds")

# -- columns of a law (a pair type's block of the parameter vector) ----------------------------
PAIR_NORMAL = 0  # normal sub-model code
PAIR_DAMPING = 1  # damping sub-model code
PAIR_TANGENTIAL = 2  # tangential sub-model code
PAIR_ROLLING = 3  # rolling sub-model code
PAIR_KN = 4  # normal stiffness kn [N/m]
PAIR_CN = 5  # normal damping cn [N s/m]
PAIR_KT = 6  # tangential stiffness kt [N/m]
PAIR_CT = 7  # tangential damping ct [N s/m]
PAIR_MU = 8  # Coulomb friction coefficient [-]
PAIR_MU_R = 9  # rolling friction coefficient mu_r [-] (the rolling torque is at most mu_r R* |f_n|)
PAIR_K_R = 10  # rolling stiffness k_r [N/m] on the rolling history (``sds``)
PAIR_C_R = 11  # rolling damping c_r [N s/m] on the rolling velocity (``sds``)
PAIR_SIZE = 12
#: The Hertzian sub-models (``hertz``, ``hertzian`` damping, ``mindlin``) read the same four
#: parameter columns under these names: the effective Young's modulus E* [Pa] and shear
#: modulus G* [Pa], and the dimensionless damping factors of ``eta_n = gamma_n sqrt(m* E* a)`` and
#: ``eta_t = gamma_t sqrt(m* G* a)`` (a = sqrt(R* delta) the contact radius [m], m* the pair's
#: effective mass [kg]); the Python side turns a restitution into them by the chosen definition
#: (:mod:`vibroseed.scenario.contact_models`).
PAIR_E_EFF = PAIR_KN
PAIR_GAMMA_N = PAIR_CN
PAIR_G_EFF = PAIR_KT
PAIR_GAMMA_T = PAIR_CT

# -- pair types: which block a contact reads -----------------------------------------------
PAIR_SEED_SEED = 0
PAIR_SEED_WALL = 1  # the tray's floor (and any wall not given another law)
PAIR_SEED_PLATE = 2  # the suction plate
PAIR_SEED_SIDE_WALL = 3  # the tray's side walls
N_PAIR_TYPES = 4


#: The codes a law holds as float64 (its code columns), which the GPU engine's compiler binds
#: as float64 constants (:mod:`vibroseed.gpu.laws`).
FLOAT_CODES = (
    "NORMAL_HOOKE",
    "NORMAL_HERTZ",
    "DAMPING_VELOCITY",
    "DAMPING_HERTZIAN",
    "TANGENTIAL_LINEAR_HISTORY",
    "TANGENTIAL_MINDLIN",
    "ROLLING_NONE",
    "ROLLING_CONSTANT",
    "ROLLING_SDS",
)

#: The sub-model codes the selectors below know, per code column (``params.pack`` refuses
#: any other): a new sub-model adds its code here.
KNOWN_SUBMODELS = {
    PAIR_NORMAL: (NORMAL_HOOKE, NORMAL_HERTZ),
    PAIR_DAMPING: (DAMPING_VELOCITY, DAMPING_HERTZIAN),
    PAIR_TANGENTIAL: (TANGENTIAL_LINEAR_HISTORY, TANGENTIAL_MINDLIN),
    PAIR_ROLLING: (ROLLING_NONE, ROLLING_CONSTANT, ROLLING_SDS),
}
#: Sub-models that read the contact radius and the effective mass, which only a Hertzian normal
#: sub-model computes (``params.pack`` refuses them after ``hooke``).
NEEDS_HERTZ = {PAIR_DAMPING: (DAMPING_HERTZIAN,), PAIR_TANGENTIAL: (TANGENTIAL_MINDLIN,)}


def linear_law(
    kn: float,
    cn: float,
    kt: float,
    ct: float,
    mu: float,
    rolling: int = ROLLING_NONE,
    mu_r: float = 0.0,
    k_r: float = 0.0,
    c_r: float = 0.0,
) -> tuple[float, ...]:
    """The law block of the paper's linear model (hooke, velocity damping, linear history):
    ``kn`` [N/m], ``cn`` [N s/m], ``kt`` [N/m], ``ct`` [N s/m], ``mu`` [-]; rolling resistance
    as in :func:`hertz_mindlin_law` (none by default, as in the paper)."""
    law = [0.0] * PAIR_SIZE
    law[PAIR_NORMAL] = NORMAL_HOOKE
    law[PAIR_DAMPING] = DAMPING_VELOCITY
    law[PAIR_TANGENTIAL] = TANGENTIAL_LINEAR_HISTORY
    law[PAIR_ROLLING] = rolling
    law[PAIR_MU_R], law[PAIR_K_R], law[PAIR_C_R] = mu_r, k_r, c_r
    law[PAIR_KN], law[PAIR_CN], law[PAIR_KT], law[PAIR_CT], law[PAIR_MU] = kn, cn, kt, ct, mu
    return tuple(float(x) for x in law)


def hertz_mindlin_law(
    e_eff: float,
    gamma_n: float,
    g_eff: float,
    gamma_t: float,
    mu: float,
    rolling: int = ROLLING_NONE,
    mu_r: float = 0.0,
    k_r: float = 0.0,
    c_r: float = 0.0,
) -> tuple[float, ...]:
    """The law block of Hertz–Mindlin (no slip): ``hertz`` normal, ``hertzian`` damping,
    ``mindlin`` tangential; ``e_eff`` = E* [Pa], ``g_eff`` = G* [Pa], the damping factors
    ``gamma_n``, ``gamma_t`` [-] (see :data:`PAIR_E_EFF`) and ``mu`` [-]; and the rolling
    sub-model ``rolling`` (a ``ROLLING_*`` code) with ``mu_r`` [-], ``k_r`` [N/m], ``c_r``
    [N s/m] (:func:`rolling_torque`)."""
    law = [0.0] * PAIR_SIZE
    law[PAIR_NORMAL] = NORMAL_HERTZ
    law[PAIR_DAMPING] = DAMPING_HERTZIAN
    law[PAIR_TANGENTIAL] = TANGENTIAL_MINDLIN
    law[PAIR_ROLLING] = rolling
    law[PAIR_MU_R], law[PAIR_K_R], law[PAIR_C_R] = mu_r, k_r, c_r
    law[PAIR_E_EFF], law[PAIR_GAMMA_N], law[PAIR_G_EFF], law[PAIR_GAMMA_T], law[PAIR_MU] = (
        e_eff,
        gamma_n,
        g_eff,
        gamma_t,
        mu,
    )
    return tuple(float(x) for x in law)


@intrinsic
def fma(typingctx, a, b, c):
    """``a * b + c`` [float64] rounded once (IEEE 754 fused multiply-add: the ``llvm.fma``
    intrinsic, one instruction on processors with FMA, else the C library's exact ``fma``).
    Written out where the law wants one, so its bits do not depend on what a compiler chose
    to contract."""
    sig = types.float64(types.float64, types.float64, types.float64)

    def codegen(context, builder, signature, args):
        return builder.fma(*args)  # the call has cast the arguments to the signature's float64

    return sig, codegen


@njit(cache=True, error_model="numpy", inline="always")
def neg(x: Real) -> Real:
    """``-x``: the sign bit flipped (so ``neg(0.0)`` is ``-0.0``)."""
    return -x


@njit(cache=True, error_model="numpy", inline="always")
def dot3(ax: Real, ay: Real, az: Real, bx: Real, by: Real, bz: Real) -> Real:
    """``a . b`` with two fused multiply-adds."""
    return fma(az, bz, fma(ay, by, ax * bx))


@njit(cache=True, error_model="numpy", inline="always")
def pair_law(p, base):
    """The law starting at ``p[base]`` (a pair type's block, ``PAIR_SIZE`` values) as a tuple of
    scalars, read once by a caller that evaluates many contacts of that pair type."""
    return (
        p[base + PAIR_NORMAL],
        p[base + PAIR_DAMPING],
        p[base + PAIR_TANGENTIAL],
        p[base + PAIR_ROLLING],
        p[base + PAIR_KN],
        p[base + PAIR_CN],
        p[base + PAIR_KT],
        p[base + PAIR_CT],
        p[base + PAIR_MU],
        p[base + PAIR_MU_R],
        p[base + PAIR_K_R],
        p[base + PAIR_C_R],
    )


# -- normal sub-models -----------------------------------------------------------------------
@njit(cache=True, error_model="numpy", inline="always")
def normal_stiffness(law: Law, delta: Real, a: Real) -> Real:
    """The elastic normal force over the overlap, ``k(delta)`` [N/m], of the law's normal
    sub-model: ``hooke``, ``f = kn delta`` (paper eq. 1); ``hertz``, ``k = 4/3 E* a`` with the
    contact radius ``a = sqrt(R* delta)`` [m], so ``f = 4/3 E* sqrt(R*) delta^(3/2)`` (Hertz,
    J. reine angew. Math. 92, 1882; Johnson, Contact Mechanics, 1985, eq. 4.23)."""
    if law[PAIR_NORMAL] == NORMAL_HOOKE:
        return law[PAIR_KN]
    if law[PAIR_NORMAL] == NORMAL_HERTZ:
        return FOUR_THIRDS * law[PAIR_E_EFF] * a
    return NAN  # no such sub-model (refused when the law is packed)


# -- damping sub-models ----------------------------------------------------------------------
@njit(cache=True, error_model="numpy", inline="always")
def damping_coefficient(law: Law, delta: Real, a: Real, root_ma: Real) -> Real:
    """The normal dashpot's coefficient ``eta`` [N s/m], ``f_d = -eta v_n``, of the law's damping
    sub-model: ``velocity``, ``eta = cn`` (paper eq. 1); ``hertzian``,
    ``eta = gamma_n sqrt(m* E* a)`` (m* [kg] the pair's effective mass), computed as
    ``gamma_n sqrt(E*) root_ma`` with ``root_ma = sqrt(m* a)`` [kg^1/2 m^1/2], the root the
    tangential dashpot shares (``sqrt(E*)`` is the law's, computed once per row): EDEM's
    ``2 sqrt(5/6) |beta| sqrt(S_n m*)`` with ``S_n = 2 E* a``, and LAMMPS' ``tsuji`` and
    ``coeff_restitution`` are this form with other factors (Tsuji et al., Powder Technol. 71,
    1992)."""
    if law[PAIR_DAMPING] == DAMPING_VELOCITY:
        return law[PAIR_CN]
    if law[PAIR_DAMPING] == DAMPING_HERTZIAN:
        return law[PAIR_GAMMA_N] * sqrt(law[PAIR_E_EFF]) * root_ma
    return NAN


# -- tangential sub-models -------------------------------------------------------------------
@njit(cache=True, error_model="numpy", inline="always")
def tangential_coefficients(law: Law, delta: Real, a: Real, root_ma: Real):
    """The tangential spring's stiffness [N/m] and dashpot [N s/m] of the law's tangential
    sub-model: ``linear_history``, ``kt`` and ``ct``; ``mindlin`` (no slip),
    ``kt = 8 G* a`` and ``eta_t = gamma_t sqrt(m* G* a)``, as ``gamma_t sqrt(G*) root_ma``
    (``root_ma = sqrt(m* a)``, see :func:`damping_coefficient`) (Mindlin, J. Appl. Mech. 16, 1949;
    EDEM's ``S_t = 8 G* a``, ``2 sqrt(5/6) |beta| sqrt(S_t m*)``), on the total tangential
    displacement like LAMMPS' ``mindlin``."""
    if law[PAIR_TANGENTIAL] == TANGENTIAL_LINEAR_HISTORY:
        return law[PAIR_KT], law[PAIR_CT]
    if law[PAIR_TANGENTIAL] == TANGENTIAL_MINDLIN:
        return f64(8.0) * law[PAIR_G_EFF] * a, law[PAIR_GAMMA_T] * sqrt(law[PAIR_G_EFF]) * root_ma
    return NAN, NAN


@njit(cache=True, error_model="numpy", inline="always")
def tangential_history(
    nx: Real,
    ny: Real,
    nz: Real,
    vn: Real,
    vx: Real,
    vy: Real,
    vz: Real,
    xi0: Real,
    xi1: Real,
    xi2: Real,
    fn: Real,
    kt: Real,
    ct: Real,
    mu: Real,
    dt_hist: Real,
):
    """Tangential force on seed i and the updated spring, on the contact's history.

    ``f_t = -(kt xi + ct v_t)`` limited to ``mu |f_n|`` (Coulomb). The spring ``xi`` [m] is
    first turned into the current tangent plane (its length kept), then grown by ``v_t dt``;
    when the contact slides it is cut back so that ``kt |xi| = mu |f_n|`` (Cundall & Strack,
    Géotechnique 29, 1979). Returns ``(ftx, fty, ftz, xi0, xi1, xi2)`` [N, m].
    """
    tx = fma(neg(vn), nx, vx)
    ty = fma(neg(vn), ny, vy)
    tz = fma(neg(vn), nz, vz)
    # rotate the stored spring into the tangent plane, keeping its length
    xin = dot3(xi0, xi1, xi2, nx, ny, nz)
    if xin != f64(0.0):
        old2 = dot3(xi0, xi1, xi2, xi0, xi1, xi2)
        xi0 = fma(neg(xin), nx, xi0)
        xi1 = fma(neg(xin), ny, xi1)
        xi2 = fma(neg(xin), nz, xi2)
        new2 = dot3(xi0, xi1, xi2, xi0, xi1, xi2)
        if new2 > f64(0.0):
            s = sqrt(old2 / new2)
            xi0 *= s
            xi1 *= s
            xi2 *= s
    xi0 = fma(tx, dt_hist, xi0)
    xi1 = fma(ty, dt_hist, xi1)
    xi2 = fma(tz, dt_hist, xi2)
    ftx = neg(fma(kt, xi0, ct * tx))
    fty = neg(fma(kt, xi1, ct * ty))
    ftz = neg(fma(kt, xi2, ct * tz))
    ft2 = dot3(ftx, fty, ftz, ftx, fty, ftz)
    fmax = mu * abs(fn)
    if ft2 > fmax * fmax:
        ft = sqrt(ft2)
        s = fmax / ft
        ftx *= s
        fty *= s
        ftz *= s
        xim = sqrt(dot3(xi0, xi1, xi2, xi0, xi1, xi2))
        if kt > f64(0.0) and xim > f64(0.0):
            s = fmax / (kt * xim)
            xi0 *= s
            xi1 *= s
            xi2 *= s
    return ftx, fty, ftz, xi0, xi1, xi2


# -- the dispatcher --------------------------------------------------------------------------
@njit(cache=True, error_model="numpy", inline="always")
def contact_force(
    law: Law,
    nx: Real,
    ny: Real,
    nz: Real,
    delta: Real,
    vx: Real,
    vy: Real,
    vz: Real,
    xi0: Real,
    xi1: Real,
    xi2: Real,
    clamp: Flag,
    dt_hist: Real,
    ri: Real,
    rj: Real,
    inv_mass: Masses,
    i: Index,
    j: Index,
):
    """Force on seed i of one contact under ``law`` (:func:`pair_law`), and its updated
    tangential spring: ``f_n = k(delta) delta - eta v_n`` along ``n`` (clamped at >= 0 if
    ``clamp``: no pull at the end of a contact), plus the tangential force on the history
    (:func:`tangential_history`). The linear law (``hooke``, ``velocity``, ``linear_history``)
    is the paper's eq. 1. Units: m, m/s, N; ``dt_hist`` [s] grows the spring (0: forces only).

    ``ri``, ``rj`` [m] are the radii (``rj = 0``: a wall, flat and fixed), ``inv_mass`` the
    seeds' inverse masses [1/kg] and ``i``, ``j`` the two seeds (``j`` unread for a wall): only
    a Hertzian law reads them, for the effective radius ``R* = ri rj / (ri + rj)`` and mass
    ``m* = 1 / (1/m_i + 1/m_j)`` (a wall: ``R* = ri``, ``m* = m_i``); a linear law never loads
    them.

    Returns ``(fx, fy, fz, xi0, xi1, xi2, fn)``, ``fn`` [N] the normal force (for
    :func:`rolling_torque`; a caller without rolling resistance drops it).
    """
    a = f64(0.0)  # the contact radius [m]
    root_ma = f64(0.0)  # sqrt(m* a) [kg^1/2 m^1/2], shared by the two Hertzian dashpots
    if law[PAIR_NORMAL] == NORMAL_HERTZ:
        if rj > f64(0.0):
            a = sqrt(ri * rj / (ri + rj) * delta)
            root_ma = sqrt(a / (inv_mass[i] + inv_mass[j]))
        else:
            a = sqrt(ri * delta)
            root_ma = sqrt(a / inv_mass[i])
    vn = dot3(vx, vy, vz, nx, ny, nz)
    fn = fma(normal_stiffness(law, delta, a), delta, neg(damping_coefficient(law, delta, a, root_ma) * vn))
    if clamp and fn < f64(0.0):
        fn = f64(0.0)
    kt, ct = tangential_coefficients(law, delta, a, root_ma)
    ftx, fty, ftz, xi0, xi1, xi2 = tangential_history(
        nx, ny, nz, vn, vx, vy, vz, xi0, xi1, xi2, fn, kt, ct, law[PAIR_MU], dt_hist
    )
    return fma(fn, nx, ftx), fma(fn, ny, fty), fma(fn, nz, ftz), xi0, xi1, xi2, fn


# -- rolling sub-models ----------------------------------------------------------------------
@njit(cache=True, error_model="numpy", inline="always")
def has_rolling(law: Law) -> Flag:
    """Whether the law has a rolling sub-model (its callers keep a rolling history then)."""
    return law[PAIR_ROLLING] != ROLLING_NONE


@njit(cache=True, error_model="numpy", inline="always")
def rolling_torque(
    law: Law,
    nx: Real,
    ny: Real,
    nz: Real,
    wx: Real,
    wy: Real,
    wz: Real,
    fn: Real,
    r_eff: Real,
    xr0: Real,
    xr1: Real,
    xr2: Real,
    dt_hist: Real,
    inv_inertia: Real,
    dt: Real,
):
    """Rolling resistance torque on seed i [N m] of the law's rolling sub-model, and the updated
    rolling spring ``xr`` [m].

    ``w`` [rad/s] is the relative angular velocity ``omega_i - omega_j`` (a wall: ``omega_i``),
    ``fn`` [N] the contact's normal force, ``r_eff`` [m] the effective radius ``R*`` (a wall:
    ``r_i``). The rolling velocity is ``v_r = R* w x n`` (Wang et al., Particuology 23, 2015,
    eq. 31; LAMMPS' ``granular`` rolling models), and the torque ``M = R* n x f_r`` acts on i,
    ``-M`` on j, with a rolling force ``f_r`` of magnitude at most ``mu_r |f_n|``:

    * ``constant`` (constant directional torque, EDEM's standard rolling friction, LIGGGHTS
      ``cdt``): ``f_r = -mu_r |f_n| v_r / |v_r|``, so ``M = -mu_r R* |f_n| w_t / |w_t|`` with
      ``w_t`` the tangential part of ``w``; no history (``xr`` is returned unchanged). Its
      magnitude is at most ``|w_t| / (inv_inertia dt)``, the torque that stops the relative
      rolling within one step ``dt`` [s] (``inv_inertia`` [1/(kg m^2)]: ``1/I_i + 1/I_j``, a
      wall ``1/I_i``): the sign flip of the model would otherwise turn a body at rest back and
      forth by ``M dt / I`` every step.
    * ``sds`` (spring-dashpot-slider, the elastic-plastic "type C" of Ai et al., Powder
      Technol. 206, 2011; LAMMPS ``rolling sds``): the rolling history ``xr`` grows by
      ``v_r dt`` in the tangent plane, ``f_r = -(k_r xr + c_r v_r)`` capped at ``mu_r |f_n|``
      with the spring cut back to the cap: :func:`tangential_history` on ``v_r``.

    Returns ``(mx, my, mz, xr0, xr1, xr2)``.
    """
    vrx = r_eff * (wy * nz - wz * ny)
    vry = r_eff * (wz * nx - wx * nz)
    vrz = r_eff * (wx * ny - wy * nx)
    if law[PAIR_ROLLING] == ROLLING_CONSTANT:
        vr = sqrt(dot3(vrx, vry, vrz, vrx, vry, vrz))
        if not vr > f64(0.0):
            return f64(0.0), f64(0.0), f64(0.0), xr0, xr1, xr2
        # the torque M on the rolling w_t = v_r / R*: at most what stops it within the step
        cap = vr / (r_eff * inv_inertia * dt * r_eff)  # |M| / R*
        s = neg(min(law[PAIR_MU_R] * abs(fn), cap)) / vr
        frx = s * vrx
        fry = s * vry
        frz = s * vrz
    elif law[PAIR_ROLLING] == ROLLING_SDS:
        frx, fry, frz, xr0, xr1, xr2 = tangential_history(
            nx,
            ny,
            nz,
            f64(0.0),
            vrx,
            vry,
            vrz,
            xr0,
            xr1,
            xr2,
            fn,
            law[PAIR_K_R],
            law[PAIR_C_R],
            law[PAIR_MU_R],
            dt_hist,
        )
    else:
        return f64(0.0), f64(0.0), f64(0.0), xr0, xr1, xr2
    mx = r_eff * (ny * frz - nz * fry)
    my = r_eff * (nz * frx - nx * frz)
    mz = r_eff * (nx * fry - ny * frx)
    return mx, my, mz, xr0, xr1, xr2
