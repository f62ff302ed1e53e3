"""``vibroseed airflow``: the scenario's suction hole in OpenFOAM, the air field it writes for
``suction.field_file``, and the suction law beside CFD with a seed at several gaps.

1. **The open hole** (no seed): its flow ``Q_open`` gives the throat's discharge coefficient
   ``C_d = Q_open / (A_h sqrt(2 dP / rho))``; its velocity field, resampled on a regular
   (axial, radial) grid out to ``suction.drag_reach``, is written as ``field.csv`` with the flow
   it was computed for (``airflow.json``: ``field_file`` and ``field_flow``, the two keys a
   scenario sets to use it).
2. **A seed on the axis** at each rim clearance ``h`` (the distance from the mouth's rim to
   the seed's surface; 0 is seated): the flow ``Q(h)`` and the axial force on the seed
   (pressure and viscous parts), beside the law's ``Q(s)`` and ``F(s)``
   (:func:`vibroseed.metering.airflow.hole_flow`) at the law's gap ``s`` for that position,
   the seed's surface to the hole's centre. These rows are ``law_vs_cfd.csv``; the law's
   uncertain coefficients fitted to them are in ``airflow.json`` (:func:`fit_law`).

Each case keeps its folder (``open/``, ``seed_00/``...) with its logs, to open in ParaView
(``case.foam``) or to change and rerun.
"""

from __future__ import annotations

import csv
import math
import shutil
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from vibroseed.metering import airflow as law
from vibroseed.openfoam.case import Controls, control_dict, write_case
from vibroseed.openfoam.mesh import HoleShape, Layout, MeshError, SeedPlace, open_hole, seeded_hole
from vibroseed.openfoam.readback import RunRecord, assess_run, latest_time, read_run, velocity_grid
from vibroseed.openfoam.runner import OpenFoamError, check_mesh, find_openfoam, openfoam_version, run_tool
from vibroseed.scenario import Scenario

SUMMARY_NAME = "airflow.json"
FIELD_NAME = "field.csv"
LAW_NAME = "law_vs_cfd.csv"
#: cell size at the mouth, as a fraction of the throat's radius
RESOLUTIONS = {"coarse": 1.0 / 5.0, "normal": 1.0 / 12.0, "fine": 1.0 / 24.0}
#: far field and plenum, in throat radii (the far field at least 4 drag reaches away)
FAR_RADII = 40.0
PLENUM_RADII = 8.0
#: the seed's force is steady when it changes by less than the tolerance times the larger of its
#: size and this share of the sealed pull, dP pi r_m^2 (a far seed's force is a small
#: difference of pressures that settles slowly; 0.5 % of the sealed pull is a tenth of the
#: paper's seed weight)
FORCE_SCALE_SHARE = 0.005
#: the field grid's points along each direction
GRID_POINTS = 101
#: default rim clearances of the seed [m]: seated (a leak) to far
DEFAULT_CLEARANCES = (5e-6, 2e-5, 5e-5, 1e-4, 2e-4, 5e-4, 1e-3)

Progress = Callable[[float, str], None]


def hole_shape(s: Scenario) -> HoleShape:
    """The scenario's hole in the meridian plane (:class:`HoleShape`)."""
    sc = s.suction
    rh = 0.5 * sc.hole_diameter
    rm = rh + sc.cone_depth * math.tan(math.radians(sc.cone_angle) / 2.0)
    far = max(FAR_RADII * rh, 4.0 * sc.drag_reach)
    return HoleShape(rh, rm, sc.cone_depth, sc.plate_thickness, far, PLENUM_RADII * rh, PLENUM_RADII * rh)


def seed_place(s: Scenario, shape: HoleShape, clearance: float) -> SeedPlace:
    """The seed (the scenario's nominal radius) on the axis at a rim clearance [m]."""
    a = s.seed.radius
    zc = math.sqrt((a + clearance) ** 2 - shape.mouth_radius**2)
    return SeedPlace(a, zc)


def law_gap(place: SeedPlace) -> float:
    """The law's gap ``s`` [m] for a seed on the axis, measured from the hole's centre
    (``suction.gap_measure = "centre"``): its surface to the hole's centre."""
    return place.centre_height - place.radius


def rim_gap(s: Scenario, place: SeedPlace) -> float:
    """The law's gap [m] for a seed on the axis measured from the rim (``gap_measure = "rim"``):
    ``sqrt(z_c^2 + (d_seal/2)^2) - r``, the rim clearance when the seal circle is the mouth."""
    return math.hypot(place.centre_height, 0.5 * law.seal_diameter(s)) - place.radius


@dataclass
class AirflowResult:
    """What ``vibroseed airflow`` computed (all SI)."""

    open_flow: float
    discharge_coefficient: float
    field_file: Path
    rows: list[dict] = field(default_factory=list)
    fit: dict = field(default_factory=dict)
    summary: dict = field(default_factory=dict)


def run_case(
    case: Path, layout: Layout, s: Scenario, controls: Controls, progress: Progress | None = None
) -> tuple[RunRecord, dict]:
    """Write, mesh, check and solve one case; its converged record and mesh figures."""
    sc = s.suction
    write_case(case, layout, sc.vacuum, sc.air_density, sc.air_viscosity, controls)
    run_tool("blockMesh", case, "log.blockMesh")
    mesh = check_mesh(case)

    def on_line(line: str) -> None:
        if progress is not None and line.startswith("Time = "):
            try:
                progress(float(line.split("=")[1]) / controls.iterations, case.name)
            except ValueError:
                pass

    seeded = "seed" in layout.patches
    force_scale = FORCE_SCALE_SHARE * sc.vacuum * math.pi * hole_shape(s).mouth_radius ** 2
    done = 0
    while True:
        end = min(controls.iterations, done + controls.chunk)
        (case / "system" / "controlDict").write_text(control_dict(controls, seeded, sc.air_density, end))
        run_tool("simpleFoam", case, f"log.simpleFoam.{done}", on_line)
        latest = latest_time(case)
        for old in case.iterdir():  # earlier chunks' results (only the latest one is read)
            if old.is_dir() and old != latest and old.name != "0" and old.name.replace(".", "").isdigit():
                shutil.rmtree(old)
        reached = int(float(latest.name))
        _, trouble = assess_run(case, seeded, force_scale)
        if not trouble or reached >= controls.iterations or reached < end:
            break  # converged, out of iterations, or stopped by OpenFOAM's own residual test
        done = reached
    return read_run(case, seeded, force_scale), mesh


def write_field(path: Path, axial: np.ndarray, radial: np.ndarray, ua: np.ndarray, ur: np.ndarray) -> None:
    """The grid in ``suction.field_file``'s format: columns axial, radial, u_axial, u_radial."""
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["axial", "radial", "u_axial", "u_radial"])
        for i, a in enumerate(axial):
            for j, r in enumerate(radial):
                w.writerow([f"{a:.6e}", f"{r:.6e}", f"{ua[i, j]:.6e}", f"{ur[i, j]:.6e}"])


def write_rows(path: Path, rows: list[dict]) -> None:
    """Rows of numbers as CSV (floats to 7 significant digits); none: no file."""
    if not rows:
        return
    with open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        for r in rows:
            w.writerow({k: f"{v:.6e}" if isinstance(v, float) else v for k, v in r.items()})


#: the rim clearance of a seated seed [m]: a seed is not a sphere and does not seal the cone
#: everywhere. Canola seeds' sphericity is 0.82-0.93 (Razavi et al. 2009, J. Agric. Sci.
#: Technol. 11: 309-322); a prolate spheroid of the seed's size with that sphericity, seated
#: on the paper's mouth, leaves a gap of mean 12-30 um around the rim (Euler's formula for the
#: curvature along the rim), and 16-41 um for the cube of the gap that a viscous leak follows
SEATED_CLEARANCE = 2.0e-5


#: the law's two gap measures (``suction.gap_measure``) and the row column that holds each
GAP_MEASURES = {"centre": "law_gap", "rim": "rim_gap"}


def _with_suction(s: Scenario, **update) -> Scenario:
    return s.model_copy(update={"suction": s.suction.model_copy(update=update)}, deep=True)


def fit_measure(s: Scenario, rows: list[dict], measure: str, seated_clearance: float) -> dict:
    """The law with one gap measure fitted by least squares on the logarithms of the seed's
    flow and force (each row weighs the same: the law is judged by its relative error):
    ``gap_coefficient`` and ``gap_viscous``, and ``leak_gap``. Measured from the rim, the leak
    gap is the seated clearance itself (what the key means: a seated seed's effective gap; no
    row nearer the rim could fix it otherwise); measured from the centre a seed above the rim
    already has a gap below zero, held at the leak gap, so that is fitted too. Returns the
    values and the rms of ``ln(law / CFD)`` for flow and force, fitted and with the scenario's
    own coefficients."""
    from scipy.optimize import least_squares

    q_cfd = np.array([r["flow_cfd"] for r in rows])
    f_cfd = np.array([abs(r["force_cfd"]) for r in rows])
    gaps = np.array([r[GAP_MEASURES[measure]] for r in rows])
    base = _with_suction(s, gap_measure=measure)
    sc = s.suction
    fit_leak = measure == "centre"

    def values(x: np.ndarray) -> dict:
        # kappa through log(1 + kappa): 0, the inviscid curtain, is inside the bounds
        leak = math.exp(x[2]) if fit_leak else seated_clearance
        return {"gap_coefficient": math.exp(x[0]), "gap_viscous": math.expm1(x[1]), "leak_gap": leak}

    def resid_of(t: Scenario) -> np.ndarray:
        out = np.array([law.hole_flow(t, g) for g in gaps])
        return np.concatenate([np.log(out[:, 0] / q_cfd), np.log(np.maximum(out[:, 1], 1e-30) / f_cfd)])

    def rms(r: np.ndarray) -> dict:
        n = len(gaps)
        return {"flow": float(np.sqrt(np.mean(r[:n] ** 2))), "force": float(np.sqrt(np.mean(r[n:] ** 2)))}

    x0 = [math.log(sc.gap_coefficient), math.log1p(sc.gap_viscous)]
    lower = [math.log(1e-3), 0.0]
    upper = [0.0, math.log(1e4)]  # gap_coefficient at most 1, as the scenario allows
    if fit_leak:
        x0, lower, upper = x0 + [math.log(sc.leak_gap)], lower + [math.log(1e-8)], upper + [math.log(1e-2)]
    sol = least_squares(lambda x: resid_of(_with_suction(base, **values(x))), np.array(x0), bounds=(lower, upper))
    return {
        **{k: float(v) for k, v in values(sol.x).items()},
        "leak_gap_fitted": fit_leak,
        "rms_log_error_fitted": rms(sol.fun),
        "rms_log_error_defaults": rms(resid_of(base)),
    }


def fit_law(s: Scenario, rows: list[dict], seated_clearance: float = SEATED_CLEARANCE) -> dict:
    """The law fitted to CFD over the rows from the seated clearance out (a seed comes no
    nearer the rim than its out-of-roundness) with each gap measure (:func:`fit_measure`), and
    the ``best``: the measure whose fitted flow and force have the smaller rms error. The
    ``discharge_coefficient`` (from the open flow) is ``s``'s."""
    rows = [r for r in rows if r["clearance"] >= seated_clearance * (1.0 - 1e-9)]
    if not rows:
        return {}
    fits = {m: fit_measure(s, rows, m, seated_clearance) for m in GAP_MEASURES}

    def total(m: str) -> float:
        e = fits[m]["rms_log_error_fitted"]
        return math.hypot(e["flow"], e["force"])

    return {
        "seated_clearance": seated_clearance,
        "rows_fitted": len(rows),
        **fits,
        "best": min(GAP_MEASURES, key=total),
    }


def run_airflow(
    s: Scenario,
    out: Path,
    resolution: str = "normal",
    clearances: tuple[float, ...] = DEFAULT_CLEARANCES,
    iterations: int = 4000,
    progress: Progress | None = None,
    seated_clearance: float = SEATED_CLEARANCE,
) -> AirflowResult:
    """The whole ``vibroseed airflow`` job into the folder ``out`` (module docstring)."""
    if resolution not in RESOLUTIONS:
        raise OpenFoamError(f"--resolution {resolution!r}: allowed {', '.join(RESOLUTIONS)}")
    tools = find_openfoam()
    started = time.perf_counter()
    sc = s.suction
    shape = hole_shape(s)
    size = RESOLUTIONS[resolution] * shape.throat_radius
    controls = Controls(iterations=iterations, chunk=min(500, iterations))
    n_cases = 1 + len(clearances)

    def stage(k: int) -> Progress | None:
        if progress is None:
            return None
        return lambda frac, name: progress((k + min(1.0, frac)) / n_cases, name)

    rec, mesh = run_case(out / "open", open_hole(shape, size), s, controls, stage(0))
    area = math.pi * shape.throat_radius**2
    ideal = area * math.sqrt(2.0 * sc.vacuum / sc.air_density)
    cd = rec.flow / ideal
    grid = np.linspace(0.0, sc.drag_reach, GRID_POINTS)
    ua, ur = velocity_grid(out / "open", grid, grid, shape.mouth_radius)
    write_field(out / FIELD_NAME, grid, grid, ua, ur)
    rows: list[dict] = []
    for k, h in enumerate(clearances):
        place = seed_place(s, shape, h)
        try:
            layout = seeded_hole(shape, place, size)
        except MeshError as err:
            raise OpenFoamError(f"seed at a rim clearance of {h:g} m: {err}") from None
        srec, smesh = run_case(out / f"seed_{k:02d}", layout, s, controls, stage(1 + k))
        gap = law_gap(place)
        rim = rim_gap(s, place)
        q_law, f_law = law.hole_flow(_with_suction(s, gap_measure="centre"), gap)
        q_rim, f_rim = law.hole_flow(_with_suction(s, gap_measure="rim"), rim)
        rows.append(
            {
                "clearance": h,
                "law_gap": gap,
                "rim_gap": rim,
                "centre_height": place.centre_height,
                "flow_cfd": srec.flow,
                "force_cfd": srec.force_axial,
                "force_pressure_cfd": srec.force_pressure,
                "force_viscous_cfd": srec.force_viscous,
                "flow_law": q_law,
                "force_law": -f_law,
                "flow_law_rim": q_rim,
                "force_law_rim": -f_rim,
                "iterations": srec.iterations,
                "cells": smesh["cells"],
            }
        )
    write_rows(out / LAW_NAME, rows)
    fit = {"discharge_coefficient": cd, **fit_law(_with_cd(s, cd), rows, seated_clearance)}
    summary = {
        "status": "complete",
        "field_file": FIELD_NAME,
        "field_flow": rec.flow,
        "open_flow_law": law.open_flow(s),
        "discharge_coefficient": cd,
        "sealed_force": {
            "dP_times_mouth_area": sc.vacuum * math.pi * shape.mouth_radius**2,
            "law": law.holding_force(s),
        },
        "fit": fit,
        "model": "steady incompressible RANS (simpleFoam), k-omega SST, axisymmetric 5-degree wedge",
        "openfoam": {"version": openfoam_version(), "tools": tools},
        "resolution": resolution,
        "cell_size": size,
        "hole": shape.__dict__,
        "open_case": {"iterations": rec.iterations, "residuals": rec.residuals, "mesh": mesh},
        "seconds": time.perf_counter() - started,
    }
    return AirflowResult(rec.flow, cd, out / FIELD_NAME, rows, fit, summary)


def _with_cd(s: Scenario, cd: float) -> Scenario:
    return _with_suction(s, discharge_coefficient=cd)
