"""The air-suction force law and the suction plate's parameters (DESIGN §1.7).

A hole of throat diameter ``d_h`` (area ``A_h``) with a cone-shaped mouth
(full angle ``alpha``, depth ``c``: mouth diameter ``d_m = d_h + 2 c tan(alpha/2)``)
is under the vacuum ``dP``.

**Seal.** A seed of radius r seated in the mouth seals it on a circle of
diameter ``d_seal = min(d_m, 2 r cos(alpha/2))`` (the cone's contact circle,
or the mouth's rim if that is narrower); the pressure difference acts on
that circle: holding force ``dP * A_seal`` less what leaks.

**Flow.** The air passes two restrictions in series: the throat,
``C_d A_h`` (orifice equation, ``Q = C A sqrt(2 dP / rho)``; Idelchik,
*Handbook of Hydraulic Resistance*, ch. 4: C_d ~ 0.6 sharp-edged, 0.7–0.9
with a conical entrance) and the curtain between the seal circle and a seed
whose surface is a gap ``s`` away from the hole's centre, ``C_g pi d_seal s``
(the curtain area of a poppet valve; Heywood, *Internal Combustion Engine
Fundamentals*, §6.3). So

    A_eff = (1/(C_d A_h)^2 + 1/(C_g pi d_seal s)^2)^(-1/2),  Q = A_eff sqrt(2 dP / rho)
    dP_gap = dP (A_eff / (C_g pi d_seal s))^2,              F_p = dP_gap A_seal

``s -> 0``: ``F_p -> dP A_seal`` (sealed; s is never below the leak gap, the
seed's roughness and out-of-roundness); ``s`` large: ``F_p -> 0`` and ``Q``
tends to the open orifice's flow. The transition is continuous.

**The gap** (``suction.gap_measure``): ``centre`` (the original law) measures ``s`` from the
hole's centre to the seed's surface, ``d - r``; a seed seated on the rim then has ``s < 0``
(held at the leak gap) while it still leaves the curtain ``pi d_seal h`` open for rim
clearances ``h`` up to about 0.1 mm, which OpenFOAM runs of the hole show
(``vibroseed airflow``). ``rim`` measures it from the seal circle,
``s = sqrt(d^2 + (d_seal/2)^2) - r``: the rim clearance on the axis, the root mean square
distance to the rim's points off it.

**A viscous gap** (``suction.gap_viscous``, ``kappa``; 0 by default): a gap of a few tens of
microns passes air at Reynolds numbers of order one, where the curtain's drop is viscous,
``kappa mu Q / (pi d_seal s^2)`` (a slit's Stokes flow, ``Q ~ s^2``), not inertial
(``Q ~ s``); the two drops add (:func:`vibroseed.metering.suction_plate.hole_flow`).

**Drag.** Every seed near a hole is drawn by the hole's sink flow, a point
sink on the plate drawing ``Q`` through a hemisphere,
``|u| = Q / (2 pi (rho^2 + a^2))`` with ``a^2 = A_h / (2 pi)`` (so ``u(0) = Q/A_h``),
with the sphere drag of Schiller & Naumann (1933),
``C_D = 24/Re (1 + 0.15 Re^0.687)`` for Re < 1000 and 0.44 above, on the
seed's velocity relative to the air. At the paper's 3 kPa an open 1 mm hole
draws ``Q ~ 4e-5 m^3/s`` and the Reynolds numbers near it are 10–1000.

**Singulation.** The flow through a hole, and with it the drag on every
other seed, is set by its nearest seed's gap: a seated seed cuts ``Q`` to
the leak, so a second seed is drawn only weakly. This is how multiples
become rare; nothing in the law forbids them.

The sink field can be replaced by one from a file (:func:`load_field`): the
axial and radial air velocity around an open hole on a regular grid (e.g.
exported from a CFD run), for a known flow rate, interpolated bilinearly
and scaled by ``Q(s)`` like the analytic one.

**From CFD** (``suction.air_model``, :func:`with_air_model`): ``law_fitted`` takes the three
uncertain coefficients fitted to an OpenFOAM run of the hole (``vibroseed airflow``; its
``airflow.json`` in ``suction.airflow_file``), ``cfd_field`` those and the run's open-hole
field for the drag.
"""

from __future__ import annotations

import csv
import json
import math
from importlib import resources
from pathlib import Path

import numpy as np

from vibroseed.metering import suction_plate as K
from vibroseed.scenario import GRAVITY, Scenario, ScenarioError, load_scenario, max_radius, min_radius

#: Largest suction hole (throat) diameter, as a fraction of the smallest seed's diameter: a
#: sphere on a sharp circular edge of diameter d sinks r - sqrt(r^2 - d^2/4) into the hole,
#: 0.4 r at d = 0.8 (2 r); beyond it the seed no longer sits on the mouth as the model assumes.
MAX_HOLE_FRACTION = 0.8


def check_plate(s: Scenario) -> None:
    """Refuse a plate the metering model does not describe (:class:`ScenarioError`, naming the
    key): a hole whose throat is not clearly smaller than the smallest seed."""
    d_seed = 2.0 * min_radius(s)
    d = s.suction.hole_diameter
    if d > MAX_HOLE_FRACTION * d_seed:
        raise ScenarioError(
            f"suction.hole_diameter = {d} m: at most {MAX_HOLE_FRACTION} x the smallest seed's diameter, "
            f"{MAX_HOLE_FRACTION * d_seed:.4g} m, is allowed. The metering model seats a seed on the hole's "
            "mouth, outside the throat; a seed that fits the throat is drawn into it (or sinks more than "
            "0.4 radii into it), which the model does not describe"
        )


def seal_diameter(s: Scenario) -> float:
    """d_seal = min(d_m, 2 r cos(alpha/2)) [m] (module docstring)."""
    sc = s.suction
    half = math.radians(sc.cone_angle) / 2.0
    mouth = sc.hole_diameter + 2.0 * sc.cone_depth * math.tan(half)
    return min(mouth, 2.0 * s.seed.radius * math.cos(half))


def pack(s: Scenario, theta0: float = 0.0, grid_flow: float | None = None) -> np.ndarray:
    """The kernel parameter vector ``S`` for a scenario's suction plate.

    The pick-up point is the patch centre; ``theta0`` [rad] is hole 0's angle
    at t = 0 (angles from the pick-up point, in the turning direction); holes act on
    the seeds while over the patch.
    """
    sc = s.suction
    S = np.zeros(K.S_SIZE)
    S[K.S_TYPE] = K.PLATE_VERTICAL if sc.plate == "vertical" else K.PLATE_HORIZONTAL
    S[K.S_RADIUS] = sc.radius
    S[K.S_WIDTH] = sc.width
    S[K.S_HOLES] = sc.holes
    S[K.S_OMEGA] = sc.plate_speed * 2.0 * math.pi / 60.0
    S[K.S_THETA0] = theta0
    S[K.S_XC] = 0.5 * s.tray.length
    S[K.S_YC] = 0.5 * s.tray.width
    S[K.S_ZLOW] = sc.clearance
    S[K.S_THETA_ON] = math.radians(sc.vacuum_start_angle)
    S[K.S_THETA_OFF] = math.radians(sc.cutoff_angle)
    S[K.S_DP] = sc.vacuum
    S[K.S_RHO] = sc.air_density
    S[K.S_MU] = sc.air_viscosity
    area = math.pi * sc.hole_diameter**2 / 4.0
    S[K.S_ORIFICE] = sc.discharge_coefficient * area
    S[K.S_CG] = sc.gap_coefficient
    d_seal = seal_diameter(s)
    S[K.S_DSEAL] = d_seal
    S[K.S_ASEAL] = math.pi * d_seal**2 / 4.0
    S[K.S_LEAK] = sc.leak_gap
    S[K.S_REACH] = sc.drag_reach
    S[K.S_SINK_A2] = area / (2.0 * math.pi)
    S[K.S_EXIT] = handover_angle(s)
    S[K.S_ZSKIP] = sc.clearance - sc.drag_reach - 2.0 * max_radius(s)
    S[K.S_BODY] = 0.0 if sc.body is None else 1.0
    S[K.S_RIM2] = 0.25 * d_seal**2 if sc.gap_measure == "rim" else 0.0
    S[K.S_VISC] = sc.gap_viscous * sc.air_viscosity / (math.pi * d_seal)
    if grid_flow is not None:
        S[K.S_FIELD] = 1.0
        S[K.S_GRID_Q] = grid_flow
    return S


#: plate rotation between the metering run's checks [rad]
CHECK_ANGLE = math.radians(1.0)


def edge_angle(s: Scenario) -> float:
    """Angle [rad] at which a hole's path leaves the patch."""
    sc = s.suction
    a = math.asin(min(1.0, s.tray.length / (2.0 * sc.radius)))
    if sc.plate == "horizontal":
        a = min(a, math.acos(max(-1.0, 1.0 - s.tray.width / (2.0 * sc.radius))))
    return a


def handover_angle(s: Scenario) -> float:
    """Angle [rad] at which a hole's seeds leave the DEM: early enough that every seed within
    3 r of the mouth, and one check's travel, is still over the patch (the plate is modelled
    over the patch only; see vibroseed.metering.metering_run)."""
    sc = s.suction
    back = (3.0 * s.seed.radius + sc.radius * CHECK_ANGLE) / sc.radius
    return max(0.0, edge_angle(s) - back)


def hole_flow(s: Scenario, gap: float) -> tuple[float, float]:
    """(Q [m^3/s], pressure force on the nearest seed [N]) for a seed gap [m]."""
    q, f = K.hole_flow(pack(s), gap)
    return float(q), float(f)


def open_flow(s: Scenario) -> float:
    """Q of an open hole: C_d A_h sqrt(2 dP / rho) [m^3/s]."""
    sc = s.suction
    return sc.discharge_coefficient * math.pi * sc.hole_diameter**2 / 4.0 * math.sqrt(2.0 * sc.vacuum / sc.air_density)


def holding_force(s: Scenario) -> float:
    """Force [N] holding a seated seed (gap at the leak gap)."""
    return hole_flow(s, 0.0)[1]


def holding_vacuum(s: Scenario) -> float:
    """The vacuum [Pa] at which a seated seed hanging under a hole is held exactly against
    its weight: F_p is proportional to dP (A_eff / A_g does not depend on it), so
    dP* = m g dP / F_p(dP)."""
    f = holding_force(s)
    if f <= 0.0:
        return math.inf
    return s.seed_mass * GRAVITY * s.suction.vacuum / f


def load_field(path: str | Path) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """A gridded air field around an open hole from CSV with columns ``axial, radial,
    u_axial, u_radial`` (m, m, m/s, m/s; velocities negative towards the hole/axis), the
    points of a regular grid in any order. Returns (axial, radial, u_axial, u_radial)."""
    p = Path(path)
    if not p.is_file():
        raise ScenarioError(f"suction.field_file = {str(p)!r}: no such file")
    with open(p, newline="") as fh:
        rows = list(csv.DictReader(fh))
    need = ("axial", "radial", "u_axial", "u_radial")
    if not rows or any(k not in rows[0] for k in need):
        raise ScenarioError(f"suction.field_file = {str(p)!r}: expected the columns {', '.join(need)}")
    data = np.array([[float(r[k]) for k in need] for r in rows])
    ax = np.unique(data[:, 0])
    rad = np.unique(data[:, 1])
    if len(ax) < 2 or len(rad) < 2 or len(data) != len(ax) * len(rad):
        raise ScenarioError(f"suction.field_file = {str(p)!r}: the points do not form a full regular grid")
    if not (np.allclose(np.diff(ax), ax[1] - ax[0]) and np.allclose(np.diff(rad), rad[1] - rad[0])):
        raise ScenarioError(f"suction.field_file = {str(p)!r}: grid spacing must be uniform")
    ua = np.zeros((len(ax), len(rad)))
    ur = np.zeros_like(ua)
    ia = np.searchsorted(ax, data[:, 0])
    ir = np.searchsorted(rad, data[:, 1])
    ua[ia, ir] = data[:, 2]
    ur[ia, ir] = data[:, 3]
    return ax, rad, ua, ur


def sink_field(s: Scenario, q: float, axial: np.ndarray, radial: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The analytic sink field on a grid (what :func:`load_field` would read from a CFD run)."""
    S = pack(s)
    ua = np.zeros((len(axial), len(radial)))
    ur = np.zeros_like(ua)
    for i, a in enumerate(axial):
        for j, r in enumerate(radial):
            ua[i, j], ur[i, j] = K.sink_velocity(S, q, a, r)
    return ua, ur


#: ``suction.airflow_file = "builtin"``: the reference run of the paper's hole shipped with
#: vibroseed (``vibroseed airflow --resolution normal``; its folder holds the command)
BUILTIN_AIRFLOW = "builtin"
#: keys whose values a CFD run must share with the scenario it is used for (the hole, the
#: seed whose flow and force were fitted, the air)
AIRFLOW_SHARED_KEYS = (
    ("suction", "hole_diameter"),
    ("suction", "cone_angle"),
    ("suction", "cone_depth"),
    ("suction", "plate_thickness"),
    ("suction", "air_density"),
    ("suction", "air_viscosity"),
    ("seed", "radius"),
)


def airflow_folder(name: str) -> Path:
    """The folder of an ``airflow.json`` (``builtin``: the packaged reference run)."""
    if name == BUILTIN_AIRFLOW:
        return Path(str(resources.files("vibroseed.data") / "airflow" / "paper_hole"))
    return Path(name).parent


def read_airflow(s: Scenario) -> dict:
    """The ``airflow.json`` of ``suction.airflow_file`` with its field's path made absolute,
    checked against the scenario: a run that did not finish, or one of another hole, seed or
    air (:data:`AIRFLOW_SHARED_KEYS`, from the ``scenario.toml`` the run wrote beside it), is a
    :class:`ScenarioError` naming the key. A run at another vacuum is allowed: its field
    scales with ``Q(s)`` and the coefficients are ratios of areas."""
    name = s.suction.airflow_file
    assert name is not None
    folder = airflow_folder(name)
    path = folder / "airflow.json" if name == BUILTIN_AIRFLOW else Path(name)
    if not path.is_file():
        raise ScenarioError(f"suction.airflow_file = {name!r}: no such file")
    try:
        data = json.loads(path.read_text())
    except json.JSONDecodeError as err:
        raise ScenarioError(f"suction.airflow_file = {name!r}: not JSON ({err})") from None
    if data.get("status") != "complete" or "fit" not in data:
        raise ScenarioError(
            f"suction.airflow_file = {name!r}: not a finished 'vibroseed airflow' run (status {data.get('status')!r})"
        )
    if "best" not in data["fit"]:
        raise ScenarioError(
            f"suction.airflow_file = {name!r}: the run has no seed cases, so no fitted gap_coefficient and leak_gap; "
            "rerun 'vibroseed airflow' with --clearances"
        )
    beside = folder / "scenario.toml"
    if not beside.is_file():
        raise ScenarioError(f"suction.airflow_file = {name!r}: the run's scenario.toml is not beside it")
    ran = load_scenario(beside)
    for section, key in AIRFLOW_SHARED_KEYS:
        mine = getattr(getattr(s, section), key)
        theirs = getattr(getattr(ran, section), key)
        if not math.isclose(mine, theirs, rel_tol=1e-9):
            raise ScenarioError(
                f"suction.airflow_file = {name!r} was computed with {section}.{key} = {theirs}, this scenario has "
                f"{mine}: run 'vibroseed airflow' for this scenario"
            )
    data["field_path"] = str(folder / data["field_file"])
    return data


def with_air_model(s: Scenario) -> Scenario:
    """The scenario the metering run uses for ``suction.air_model``: unchanged for ``law``;
    for ``law_fitted`` the discharge and gap coefficients and the leak gap fitted to CFD; for
    ``cfd_field`` those and the CFD field (``field_file``, ``field_flow``)."""
    sc = s.suction
    if sc.air_model == "law":
        return s
    fit = read_airflow(s)
    best = fit["fit"]["best"]
    update = {
        "discharge_coefficient": fit["fit"]["discharge_coefficient"],
        "gap_measure": best,
        "gap_coefficient": fit["fit"][best]["gap_coefficient"],
        "leak_gap": fit["fit"][best]["leak_gap"],
        "gap_viscous": fit["fit"][best]["gap_viscous"],
    }
    if sc.air_model == "cfd_field":
        update.update({"field_file": fit["field_path"], "field_flow": fit["field_flow"]})
    return s.model_copy(update={"suction": sc.model_copy(update=update)})
