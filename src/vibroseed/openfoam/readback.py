"""Reading an OpenFOAM run back: the function objects' tables (flows, the seed's force,
residuals), the convergence test, and the velocity field resampled onto the regular
(axial, radial) grid that ``suction.field_file`` reads."""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from vibroseed.openfoam.mesh import WEDGE_FACTOR
from vibroseed.openfoam.runner import OpenFoamError


def read_table(path: Path) -> np.ndarray:
    """A function object's ``.dat`` table: rows of numbers, ``#`` comments and the brackets of
    vectors dropped, words (solver names, ``true``/``false``) as NaN."""
    if not path.is_file():
        raise OpenFoamError(f"{path}: no such table; the run did not write it")
    rows = []
    for line in path.read_text().splitlines():
        if not line.strip() or line.lstrip().startswith("#"):
            continue
        cells = line.replace("(", " ").replace(")", " ").split()
        rows.append([_number(c) for c in cells])
    width = max(len(r) for r in rows) if rows else 0
    return np.array([r + [np.nan] * (width - len(r)) for r in rows])


def read_history(case: Path, function: str, file: str) -> np.ndarray:
    """A function object's table over a run made of several chunks: the tables of its start
    times (``postProcessing/<function>/<start>/<file>``) joined in order."""
    folder = case / "postProcessing" / function
    starts = sorted((p for p in folder.iterdir() if p.is_dir()), key=lambda p: float(p.name)) if folder.is_dir() else []
    if not starts:
        raise OpenFoamError(f"{folder}: no such table; the run did not write it")
    return np.vstack([read_table(p / file) for p in starts])


def _number(text: str) -> float:
    try:
        return float(text)
    except ValueError:
        return float("nan")


def table_columns(path: Path) -> list[str]:
    """The column names of a ``.dat`` table (its last comment line)."""
    names: list[str] = []
    for line in path.read_text().splitlines():
        if line.startswith("#"):
            names = line[1:].split()
        elif line.strip():
            break
    return names


def latest_time(case: Path) -> Path:
    """The folder of the last written iteration."""
    times = [p for p in case.iterdir() if p.is_dir() and re.fullmatch(r"\d+(\.\d+)?", p.name) and p.name != "0"]
    if not times:
        raise OpenFoamError(f"{case}: the solver wrote no results")
    return max(times, key=lambda p: float(p.name))


def read_internal_field(path: Path) -> np.ndarray:
    """The internal field of an ASCII OpenFOAM field file: (n,) scalars or (n, 3) vectors."""
    text = path.read_text()
    m = re.search(r"internalField\s+nonuniform\s+List<(\w+)>\s*(\d+)\s*\(", text)
    if m is None:
        raise OpenFoamError(f"{path}: no non-uniform internal field")
    n = int(m.group(2))
    start = m.end()
    end = text.index("\n)", start)
    numbers = np.array(text[start:end].replace("(", " ").replace(")", " ").split(), dtype=float)
    return numbers.reshape(n, 3) if m.group(1) == "vector" else numbers.reshape(n)


@dataclass
class RunRecord:
    """What one converged run gives: the flow through the hole [m^3/s], the axial force on the
    seed [N] (towards the hole negative; pressure and viscous parts), iterations, the last
    initial residuals and the convergence figures."""

    flow: float
    far_flow: float
    force_axial: float
    force_pressure: float
    force_viscous: float
    iterations: int
    residuals: dict[str, float]
    flow_spread: float


#: the convergence test: the last iterations over which the flow (and the seed's force) must
#: be steady, as a share of the run, at least ``WINDOW_MIN`` iterations
WINDOW_SHARE = 0.1
WINDOW_MIN = 100
#: largest relative spread of the flow and force over that window (a seated seed's small flow
#: wanders by a few tenths of a percent from iteration to iteration; the law's misfit to CFD
#: is tens of percent), and the largest imbalance between the air drawn in and the air leaving
STEADY_TOLERANCE = 1.0e-2
BALANCE_TOLERANCE = 1.0e-2
#: largest last initial residual of the equations (the swirl component U_y of an
#: axisymmetric flow is zero and its residual is not meaningful)
RESIDUAL_TOLERANCE = 1.0e-3
RESIDUAL_FIELDS = ("Ux", "Uz", "p", "k", "omega")


def assess_run(case: Path, seeded: bool, force_scale: float = 0.0) -> tuple[RunRecord, list[str]]:
    """Read a run's tables and test its convergence: the record and what fails the test (an
    empty list when it converged). ``force_scale`` [N]: the seed's force is steady when it
    changes by less than the tolerance times the larger of its size and this scale."""
    vac = read_history(case, "flow_vacuum", "surfaceFieldValue.dat")
    far = read_history(case, "flow_far", "surfaceFieldValue.dat")
    res = read_history(case, "residuals", "solverInfo.dat")
    names = table_columns(next((case / "postProcessing" / "residuals").glob("*/solverInfo.dat")))
    last = {f: float(res[-1, names.index(f"{f}_initial")]) for f in RESIDUAL_FIELDS if f"{f}_initial" in names}
    its = int(vac[-1, 0])
    window = max(WINDOW_MIN, int(WINDOW_SHARE * its))
    q_hist = vac[-window:, 1] * WEDGE_FACTOR
    q = float(q_hist[-1])
    spread = float((q_hist.max() - q_hist.min()) / abs(q)) if q != 0.0 else np.inf
    q_far = float(-far[-1, 1] * WEDGE_FACTOR)
    fz = fp = fv = 0.0
    f_spread = 0.0
    if seeded:
        forces = read_history(case, "seedForce", "force.dat")
        # columns: time, total (x y z), pressure (x y z), viscous (x y z); the axis is z
        f_hist = forces[-window:, 3] * WEDGE_FACTOR
        fz = float(f_hist[-1])
        fp = float(forces[-1, 6] * WEDGE_FACTOR)
        fv = float(forces[-1, 9] * WEDGE_FACTOR)
        scale = max(abs(fz), force_scale)
        f_spread = float((f_hist.max() - f_hist.min()) / scale) if scale > 0.0 else 0.0
    record = RunRecord(q, q_far, fz, fp, fv, its, last, max(spread, f_spread))
    trouble = []
    if len(vac) < window:
        trouble.append(f"only {len(vac)} iterations")
    if spread > STEADY_TOLERANCE or f_spread > STEADY_TOLERANCE:
        trouble.append(
            f"the flow (and force) still change by {max(spread, f_spread):.2e} over the last {window} "
            f"iterations (at most {STEADY_TOLERANCE:g})"
        )
    if abs(q - q_far) > BALANCE_TOLERANCE * abs(q):
        trouble.append(f"the flow in ({q_far:.4g} m^3/s) and out ({q:.4g} m^3/s) differ")
    high = {f: r for f, r in last.items() if not r <= RESIDUAL_TOLERANCE}
    if high:
        listed = ", ".join(f"{f} {r:.2e}" for f, r in high.items())
        trouble.append(f"last initial residuals above {RESIDUAL_TOLERANCE:g}: {listed}")
    return record, trouble


def read_run(case: Path, seeded: bool, force_scale: float = 0.0) -> RunRecord:
    """:func:`assess_run`, and a run that did not converge an :class:`OpenFoamError` with its
    residuals and what failed."""
    record, trouble = assess_run(case, seeded, force_scale)
    if trouble:
        resid = ", ".join(f"{f} {r:.2e}" for f, r in record.residuals.items())
        raise OpenFoamError(
            f"the air flow of {case} did not converge in {record.iterations} iterations: {'; '.join(trouble)}. "
            f"Residuals: {resid}. Run more iterations (--iterations), or another --resolution; the case folder "
            "is kept to inspect"
        )
    return record


def _interpolator(case: Path, mouth_radius: float, reach: float):
    """Linear interpolation of the run's air velocity (u_axial, u_radial) in the meridian
    plane, from the cell centres mirrored across the axis, with the plate's face beyond the
    mouth as a no-slip wall."""
    from scipy.interpolate import LinearNDInterpolator

    t = latest_time(case)
    centres = read_internal_field(t / "C")
    u = read_internal_field(t / "U")
    r = np.hypot(centres[:, 0], centres[:, 1])
    z = centres[:, 2]
    keep = z > -0.5 * mouth_radius
    r, z, ua, ur = r[keep], z[keep], u[keep, 2], u[keep, 0]
    wall_r = np.linspace(mouth_radius, max(reach, mouth_radius) * 1.5, 200)
    wall_z = np.zeros_like(wall_r)
    zero = np.zeros_like(wall_r)
    pts = np.column_stack([np.concatenate([z, z, wall_z, wall_z]), np.concatenate([r, -r, wall_r, -wall_r])])
    vals = np.column_stack([np.concatenate([ua, ua, zero, zero]), np.concatenate([ur, -ur, zero, zero])])
    return LinearNDInterpolator(pts, vals)


def velocity_grid(
    case: Path, axial: np.ndarray, radial: np.ndarray, mouth_radius: float
) -> tuple[np.ndarray, np.ndarray]:
    """The run's air velocity resampled on a regular grid of ``axial`` (height above the plate)
    x ``radial`` (distance from the axis) points [m]: (u_axial, u_radial) [m/s], negative
    towards the plate and the axis (:func:`_interpolator`)."""
    interp = _interpolator(case, mouth_radius, float(radial[-1]))
    gz, gr = np.meshgrid(axial, radial, indexing="ij")
    out = interp(gz, gr)
    if np.isnan(out).any():
        raise OpenFoamError(f"{case}: the field grid reaches beyond the mesh; make the grid smaller")
    return out[..., 0], out[..., 1]
