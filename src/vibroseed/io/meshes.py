"""CAD meshes: STL and OBJ files read with trimesh, in metres, placed where the scenario says.

:func:`load_mesh` reads a file (trimesh merges the vertices an STL repeats per triangle, so the
kernels see the mesh's edges shared), converts its units, scales, turns and moves it, and checks
what can be checked of the file alone: that it exists and reads, has triangles, has a plausible
size for the units given (a tray drawn in millimetres and read as metres is a thousand times too
large), and is closed where the scenario asks for a closed wall. Every error names the mesh, the
file and what to change.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from vibroseed.scenario import ScenarioError

#: length units a mesh file may be drawn in, in metres
UNITS = {"m": 1.0, "cm": 1e-2, "mm": 1e-3, "um": 1e-6, "in": 0.0254}
#: a mesh larger than this across [m] is taken for a units mistake
MAX_EXTENT = 10.0


class MeshFileError(ScenarioError):
    """A mesh file that cannot be used; the message names the mesh, the file and what to do."""


def _rotation(axis, angle_deg: float) -> np.ndarray:
    """Rodrigues' rotation matrix for ``angle_deg`` degrees about the unit vector ``axis``."""
    k = np.asarray(axis, dtype=np.float64)
    k = k / np.linalg.norm(k)
    th = math.radians(angle_deg)
    kx = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) + math.sin(th) * kx + (1.0 - math.cos(th)) * (kx @ kx)


def load_mesh(
    path: str | Path,
    name: str,
    units: str = "mm",
    scale: float = 1.0,
    rotate_axis=(0.0, 0.0, 1.0),
    rotate_angle: float = 0.0,
    translate=(0.0, 0.0, 0.0),
    closed: bool = False,
    min_extent: float = 0.0,
) -> tuple[np.ndarray, np.ndarray]:
    """The mesh in ``path`` as ``(vertices (V, 3) [m], triangles (T, 3))``: read, vertices merged,
    degenerate triangles dropped, ``x [m] = R (x_file * units * scale) + translate`` with ``R``
    the rotation by ``rotate_angle`` degrees about ``rotate_axis``.

    ``closed``: refuse a mesh with open edges. ``min_extent`` [m]: refuse a mesh smaller than this
    across (a seed's diameter, say), which is what a mesh in metres read as millimetres looks like.
    """
    import trimesh

    key = f"meshes.{name}"
    p = Path(path)
    if units not in UNITS:
        raise MeshFileError(f"{key}.units = {units!r}: allowed {', '.join(UNITS)}")
    if not p.is_file():
        raise MeshFileError(f"{key}.file = {str(path)!r}: no such file (a path relative to the scenario file)")
    if p.suffix.lower() not in (".stl", ".obj"):
        raise MeshFileError(f"{key}.file = {str(path)!r}: allowed STL (.stl) or OBJ (.obj) files")
    try:
        mesh = trimesh.load(p, force="mesh", process=True)
    except Exception as exc:  # trimesh raises many kinds for a broken file
        raise MeshFileError(f"{key}.file = {str(path)!r} cannot be read as a mesh: {exc}") from None
    if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0:
        raise MeshFileError(f"{key}.file = {str(path)!r} holds no triangles")
    mesh.update_faces(mesh.nondegenerate_faces())
    mesh.remove_unreferenced_vertices()
    if len(mesh.faces) == 0:
        raise MeshFileError(f"{key}.file = {str(path)!r}: every triangle is degenerate")
    v = np.asarray(mesh.vertices, dtype=np.float64) * (UNITS[units] * scale)
    v = v @ _rotation(rotate_axis, rotate_angle).T + np.asarray(translate, dtype=np.float64)
    extent = float(np.ptp(v, axis=0).max())
    if extent > MAX_EXTENT or extent < min_extent:
        other = "mm" if units == "m" else "m"
        raise MeshFileError(
            f"{key}: {p.name} is {extent:.4g} m across in units = {units!r} (scale {scale}); allowed "
            f"{min_extent:.3g} to {MAX_EXTENT:g} m. Is the file drawn in another unit (units = {other!r})?"
        )
    faces = np.asarray(mesh.faces, dtype=np.int64)
    if closed:
        edges = np.sort(np.asarray(mesh.edges_unique_inverse, dtype=np.int64))
        counts = np.bincount(edges, minlength=len(mesh.edges_unique))
        n_open = int(np.count_nonzero(counts == 1))
        if n_open:
            raise MeshFileError(
                f"{key}: {p.name} has {n_open} open edges, but closed = true asks for a closed surface; "
                "close the mesh in the CAD tool (or trimesh.repair.fill_holes), or set closed = false"
            )
    return np.ascontiguousarray(v), np.ascontiguousarray(faces)


def write_stl(path: str | Path, vertices: np.ndarray, faces: np.ndarray, units: str = "mm") -> Path:
    """Write a mesh (vertices [m]) as a binary STL in ``units``, e.g. a generated example device."""
    import trimesh

    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    trimesh.Trimesh(np.asarray(vertices) / UNITS[units], np.asarray(faces), process=False).export(p)
    return p


#: the columns of a motion table file: time [s], translation [m], rotation vector [deg]
MOTION_COLUMNS = ("t", "x", "y", "z", "rx", "ry", "rz")


def load_motion_table(path: str | Path, key: str) -> np.ndarray:
    """A motion table file (CSV with the header ``t,x,y,z,rx,ry,rz``: s, m, degrees) as rows
    ``(t, x, y, z, rx, ry, rz)`` in s, m and radians; ``key`` names the scenario key for errors."""
    p = Path(path)
    if not p.is_file():
        raise MeshFileError(f"{key} = {str(path)!r}: no such file (a path relative to the scenario file)")
    try:
        data = np.genfromtxt(p, delimiter=",", names=True, dtype=np.float64)
    except ValueError as exc:
        raise MeshFileError(f"{key} = {str(path)!r} cannot be read as CSV: {exc}") from None
    names = tuple(data.dtype.names or ())
    if names != MOTION_COLUMNS:
        raise MeshFileError(f"{key} = {str(path)!r}: expected the columns {','.join(MOTION_COLUMNS)}, found {names}")
    rows = np.column_stack([np.atleast_1d(data[c]) for c in MOTION_COLUMNS])
    if not np.all(np.isfinite(rows)):
        raise MeshFileError(f"{key} = {str(path)!r}: every value must be a finite number")
    rows[:, 4:7] = np.radians(rows[:, 4:7])
    return rows
