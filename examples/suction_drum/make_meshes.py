"""The example device's CAD meshes, written as STL in mm: a vibrating tray with sloped sides and
a suction drum over it.

    python make_meshes.py [--out DIR]

- ``tray.stl``: a floor of ``FLOOR_LENGTH`` x ``FLOOR_WIDTH`` (the scenario's ``tray.length`` and
  ``tray.width``) at z = 0, cut into triangles of about ``FLOOR_CELL``, with four sides sloping
  outward at ``SIDE_SLOPE`` degrees from the horizontal up to ``SIDE_HEIGHT``; open at the top.
- ``drum.stl``: a closed drum of radius ``DRUM_RADIUS`` and width ``DRUM_WIDTH`` turning about an
  axis along y, its lowest line ``CLEARANCE`` above the floor's centre (``suction.radius``,
  ``suction.width`` and ``suction.clearance`` of ``device.toml``; a run checks that the holes lie
  on its surface).

The drum clears the end sides by a margin the script checks: the sides at the drum's ends rise
outward as the drum's rim rises away from its lowest point.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np
import trimesh

FLOOR_LENGTH = 0.060  # [m] along x, the drum's path
FLOOR_WIDTH = 0.030  # [m] along y
FLOOR_CELL = 0.005  # [m] floor triangles' size
SIDE_SLOPE = 45.0  # [deg] from the horizontal
SIDE_HEIGHT = 0.020  # [m]
DRUM_RADIUS = 0.100  # [m]
DRUM_WIDTH = 0.010  # [m]
CLEARANCE = 0.014  # [m] the drum's lowest line above the floor
DRUM_SECTIONS = 720  # sides of the drum's prism: its faces lie within R (1 - cos(pi / 720)) = 1 um of R
#: the drum must clear the sides by this much [m] (a seed's diameter and a bit)
SIDE_MARGIN = 0.004


def _side(u: float, length: float) -> float:
    """-1 on the floor's low edge, +1 on its high edge, 0 between (the outward offset's sign)."""
    return -1.0 if u == 0.0 else (1.0 if u == length else 0.0)


def tray_mesh() -> trimesh.Trimesh:
    """Floor and sloped sides as one connected surface (shared vertices on the floor's edge)."""
    nx = round(FLOOR_LENGTH / FLOOR_CELL)
    ny = round(FLOOR_WIDTH / FLOOR_CELL)
    xs = np.linspace(0.0, FLOOR_LENGTH, nx + 1)
    ys = np.linspace(0.0, FLOOR_WIDTH, ny + 1)
    gx, gy = np.meshgrid(xs, ys, indexing="ij")
    verts = [np.column_stack([gx.ravel(), gy.ravel(), np.zeros(gx.size)])]
    vid = lambda i, j: i * (ny + 1) + j  # noqa: E731
    faces = []
    for i in range(nx):
        for j in range(ny):
            a, b, c, d = vid(i, j), vid(i + 1, j), vid(i + 1, j + 1), vid(i, j + 1)
            faces += [(a, b, c), (a, c, d)]
    # the floor's boundary, counter-clockwise seen from above, and each point's outward offset
    ring = (
        [vid(i, 0) for i in range(nx)]
        + [vid(nx, j) for j in range(ny)]
        + [vid(i, ny) for i in range(nx, 0, -1)]
        + [vid(0, j) for j in range(ny, 0, -1)]
    )
    floor = verts[0]
    run = SIDE_HEIGHT / math.tan(math.radians(SIDE_SLOPE))
    centre = np.array([0.5 * FLOOR_LENGTH, 0.5 * FLOOR_WIDTH])
    top = []
    for v in ring:
        x, y = floor[v, :2]
        out = np.array([_side(x, FLOOR_LENGTH), _side(y, FLOOR_WIDTH)])
        top.append([x + run * out[0], y + run * out[1], SIDE_HEIGHT])
        assert np.dot(out, [x, y] - centre) > 0.0
    base = len(floor)
    verts.append(np.array(top))
    k = len(ring)
    for q in range(k):
        a, b = ring[q], ring[(q + 1) % k]
        ta, tb = base + q, base + (q + 1) % k
        faces += [(a, b, tb), (a, tb, ta)]
    return trimesh.Trimesh(np.vstack(verts), np.array(faces), process=True)


def drum_mesh() -> trimesh.Trimesh:
    """A closed prism about an axis along y through (L/2, W/2, CLEARANCE + R)."""
    radius = DRUM_RADIUS / math.cos(math.pi / DRUM_SECTIONS)  # the faces' midpoints at R, the corners outside
    m = trimesh.creation.cylinder(radius=radius, height=DRUM_WIDTH, sections=DRUM_SECTIONS)
    m.apply_transform(trimesh.transformations.rotation_matrix(math.pi / 2, [1.0, 0.0, 0.0]))
    m.apply_translation([0.5 * FLOOR_LENGTH, 0.5 * FLOOR_WIDTH, CLEARANCE + DRUM_RADIUS])
    return m


def check_clearance() -> float:
    """The least height [m] of the drum's rim above the end sides (which rise outward at the
    slope as the rim rises away from its lowest point); raises if below ``SIDE_MARGIN``."""
    z = np.linspace(0.0, SIDE_HEIGHT, 201)
    d = 0.5 * FLOOR_LENGTH + z / math.tan(math.radians(SIDE_SLOPE))  # the side's distance from the centre
    rim = CLEARANCE + DRUM_RADIUS - np.sqrt(DRUM_RADIUS**2 - d**2)
    gap = float(np.min(rim - z))
    if gap < SIDE_MARGIN:
        raise SystemExit(f"the drum passes {gap * 1e3:.1f} mm over the tray's end sides; needed {SIDE_MARGIN * 1e3} mm")
    return gap


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("."), help="folder to write the STL files into")
    args = ap.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    gap = check_clearance()
    for name, mesh in (("tray", tray_mesh()), ("drum", drum_mesh())):
        mesh.apply_scale(1e3)  # written in mm
        mesh.export(args.out / f"{name}.stl")
        print(f"{args.out / (name + '.stl')}: {len(mesh.faces)} triangles")
    print(f"the drum clears the end sides by {gap * 1e3:.1f} mm")


if __name__ == "__main__":
    main()
