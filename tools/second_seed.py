"""How strongly a hole that holds one seed still draws a second one: the air at a second
seed's centre, from the seeded cases of a ``vibroseed airflow`` run, beside the law's.

    python tools/second_seed.py OUT [--clearance H ...]

For each seeded case (a seed on the hole's axis at a rim clearance) a second seed of the same
size touches the first at the angles of ``ANGLES`` from the hole's axis (0: straight out from
the plate) and at the largest angle where it touches the plate too. The air velocity at its
centre is read from the case's field (without the second seed: the undisturbed velocity the
DEM's drag takes), and so is the law's: its sink field with the CFD flow (the field's shape
alone) and with the fitted law's ``Q`` at that clearance (``suction.air_model = "law_fitted"``
with the run's ``airflow.json``). The drag at rest (Schiller-Naumann) over the seed's weight
says whether the air alone could lift a second seed. A first look, not yet a deliverable:
the field next to a seated seed carries a small spurious circulation on coarse meshes (see
docs/airflow.md); use a ``normal`` or ``fine`` run.
"""

from __future__ import annotations

import argparse
import csv
import math
from pathlib import Path

import numpy as np
from scipy.interpolate import LinearNDInterpolator

from vibroseed.metering import airflow as law
from vibroseed.metering import suction_plate as K
from vibroseed.openfoam import hole_shape, seed_place
from vibroseed.openfoam.readback import latest_time, read_internal_field
from vibroseed.scenario import GRAVITY, load_scenario

ANGLES = (0.0, 45.0)


def field_at(case: Path, ax: np.ndarray, rad: np.ndarray, a: float, zc: float) -> tuple[np.ndarray, np.ndarray]:
    """Air velocity (axial, radial) at points outside the seed: linear between cell centres
    mirrored across the axis, the seed's surface a no-slip wall."""
    t = latest_time(case)
    c = read_internal_field(t / "C")
    u = read_internal_field(t / "U")
    r = np.hypot(c[:, 0], c[:, 1])
    z = c[:, 2]
    keep = z > 0.0
    ang = np.linspace(-0.5 * np.pi, 0.5 * np.pi, 400)
    wr, wz = a * np.cos(ang), zc + a * np.sin(ang)
    pts = np.column_stack([np.concatenate([z[keep], z[keep], wz]), np.concatenate([r[keep], -r[keep], wr])])
    ua = np.concatenate([u[keep, 2], u[keep, 2], 0.0 * wr])
    ur = np.concatenate([u[keep, 0], -u[keep, 0], 0.0 * wr])
    out = LinearNDInterpolator(pts, np.column_stack([ua, ur]))(ax, rad)
    return out[:, 0], out[:, 1]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("out", type=Path, help="a 'vibroseed airflow' output folder with its seed_NN cases")
    args = ap.parse_args()
    s = load_scenario(args.out / "scenario.toml")
    shape = hole_shape(s)
    fitted = law.with_air_model(
        load_scenario(
            args.out / "scenario.toml",
            ["suction.air_model=law_fitted", f'suction.airflow_file="{(args.out / "airflow.json").resolve()}"'],
        )
    )
    S = law.pack(fitted)
    sc = s.suction
    weight = s.seed_mass * GRAVITY
    a = s.seed.radius

    def drag(speed: float) -> float:
        re = sc.air_density * speed * 2.0 * a / sc.air_viscosity
        return 0.5 * sc.air_density * K.drag_coefficient(re) * math.pi * a * a * speed * speed

    with open(args.out / "law_vs_cfd.csv") as fh:
        rows = [{k: float(v) for k, v in r.items()} for r in csv.DictReader(fh)]
    print("clearance_um angle_deg axial_mm radial_mm speed_cfd speed_sink_cfd_flow speed_fitted_law drag/weight_cfd")
    for k, row in enumerate(rows):
        h = row["clearance"]
        place = seed_place(s, shape, h)
        zc = place.centre_height
        beside = math.degrees(math.acos(max(-1.0, min(1.0, (a - zc) / (2.0 * a)))))
        angles = [b for b in ANGLES if b < beside] + [beside]
        ax = np.array([zc + 2.0 * a * math.cos(math.radians(b)) for b in angles])
        rad = np.array([2.0 * a * math.sin(math.radians(b)) for b in angles])
        ua, ur = field_at(args.out / f"seed_{k:02d}", ax, rad, a, zc)
        q_fit = law.hole_flow(fitted, h)[0]
        for b, x, r, u1, u2 in zip(angles, ax, rad, ua, ur):
            cfd = math.hypot(u1, u2)
            shape_only = math.hypot(*K.sink_velocity(S, row["flow_cfd"], x, r))
            whole = math.hypot(*K.sink_velocity(S, q_fit, x, r))
            print(
                f"{h * 1e6:8.0f} {b:8.1f} {x * 1e3:7.2f} {r * 1e3:7.2f} {cfd:10.3g} {shape_only:10.3g} "
                f"{whole:10.3g} {drag(cfd) / weight:10.3g}"
            )


if __name__ == "__main__":
    main()
