"""ParaView output: seeds, tray, mesh walls and suction plate as VTK XML files with ``.pvd`` indices.

Written with pyevtk (a maintained VTK XML writer). Under ``OUT/vtk/``:

* ``seeds.pvd`` -> ``seeds_NNNNNN.vtu``: one point per seed at its centre,
  with point data ``radius`` [m], ``velocity`` [m/s], ``angular_velocity``
  [rad/s], ``speed`` [m/s] and ``seed_id`` (open with ParaView's *Point
  Gaussian* representation, scale by ``radius``, to see spheres);
* ``tray.pvd`` -> ``tray_NNNNNN.vtu``: the floor at its current height (and
  the four side walls of a walled tray) as quads;
* ``meshes.pvd`` -> ``meshes_NNNNNN.vtu``: the scenario's mesh walls at their pose, as
  triangles with cell data ``mesh_id``;
* ``plate.vtu`` (static): the suction plate, a vertical disc (two faces and
  its rim) or a horizontal plate, as polygons; ``holes.pvd`` ->
  ``holes_NNNNNN.vtu``: the hole mouths as points with ``vacuum`` (1
  between the vacuum-start and cut-off angles) and ``hole_id``.

Frames are written by :class:`VtkSeries`, every ``every``-th sample of
``simulate`` (samples at ``run.sample_rate``) or check of ``meter`` (every
:data:`vibroseed.metering.airflow.CHECK_ANGLE` of plate rotation); the ``.pvd``
indices carry the simulated time and are rewritten after each frame, so an
interrupted run leaves a loadable series, and a resumed run (``--resume``)
continues it (frames after the checkpoint it resumed from are replaced).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Protocol

import numpy as np

from vibroseed.io.triggers import EveryNth, Trigger


class DrawnPlate(Protocol):
    """What files and figures need of a suction plate: the public description its provider
    gives (``Engine.external_description``; :class:`vibroseed.metering.suction_plate.PlateDescription`).

    Lengths [m], angles [rad], time ``t`` [s].
    """

    kind: str  # "vertical" (a disc turning about a horizontal axis along y) or "horizontal"
    radius: float  # pitch radius of the holes (a vertical disc's rim radius)
    width: float  # a vertical disc's rim width along y
    holes: int  # holes on the pitch circle
    xc: float  # pick-up point
    yc: float
    z_low: float  # height of the hole mouths at the pick-up point

    def hole_angles(self, t: float) -> np.ndarray: ...  # (holes,) from the pick-up point

    def hole_positions(self, t: float) -> np.ndarray: ...  # (holes, 3) hole mouths

    def vacuum_on(self, t: float) -> np.ndarray: ...  # (holes,) 1 under vacuum, else 0


class DrawnMeshes(Protocol):
    """What files draw of triangle-mesh walls (:class:`vibroseed.engine.mesh_walls.MeshDescription`)."""

    names: tuple[str, ...]

    def posed(self, t: float, tray_z: float = 0.0) -> list[tuple[str, np.ndarray, np.ndarray]]: ...


def is_meshes(description) -> bool:
    """Whether an engine's external description is of meshes (else of a suction plate)."""
    return hasattr(description, "posed")


def descriptions(description) -> tuple:
    """An engine's external description as a tuple of descriptions (two providers give two)."""
    if description is None:
        return ()
    return description if isinstance(description, tuple) else (description,)


def meshes_to_vtk(path: str, posed: list[tuple[str, np.ndarray, np.ndarray]]) -> None:
    """Meshes at their pose (``DrawnMeshes.posed``) as one unstructured grid of triangles, with
    the cell data ``mesh_id`` (the meshes' order in the scenario)."""
    from pyevtk.hl import unstructuredGridToVTK
    from pyevtk.vtk import VtkTriangle

    pts = np.concatenate([v for _, v, _ in posed])
    base = np.cumsum([0] + [len(v) for _, v, _ in posed[:-1]])
    conn = np.concatenate([f + b for (_, _, f), b in zip(posed, base)]).astype(np.int64)
    ids = np.concatenate([np.full(len(f), k, dtype=np.int64) for k, (_, _, f) in enumerate(posed)])
    n = len(conn)
    unstructuredGridToVTK(
        path,
        np.ascontiguousarray(pts[:, 0]),
        np.ascontiguousarray(pts[:, 1]),
        np.ascontiguousarray(pts[:, 2]),
        connectivity=np.ascontiguousarray(conn.ravel()),
        offsets=3 * np.arange(1, n + 1, dtype=np.int64),
        cell_types=np.full(n, VtkTriangle.tid, dtype=np.uint8),
        cellData={"mesh_id": ids},
    )


#: segments of the polygons that draw the plate
PLATE_SEGMENTS = 72


def _pvd(path: Path, entries: list[tuple[str, float]]) -> None:
    """Write a ParaView collection with pyevtk's VtkGroup, beside its name, then move it over
    the old one (a kill mid-write leaves the previous index)."""
    from pyevtk.vtk import VtkGroup

    tmp = path.with_name(path.stem + "_tmp")
    group = VtkGroup(str(tmp))
    for name, t in entries:
        group.addFile(str(path.parent / name), sim_time=t)
    group.save()
    Path(str(tmp) + ".pvd").replace(path)


def _read_pvd(path: Path) -> list[tuple[str, float]]:
    """The (file, time) entries of an existing collection, [] if there is none."""
    import xml.etree.ElementTree as ET

    if not path.is_file():
        return []
    root = ET.parse(path).getroot()
    return [(d.get("file"), float(d.get("timestep"))) for d in root.iter("DataSet")]


def _quads_to_vtk(path: str, corners: np.ndarray) -> None:
    """Quads given as an (n, 4, 3) array of corners, as an unstructured grid."""
    from pyevtk.hl import unstructuredGridToVTK
    from pyevtk.vtk import VtkQuad

    pts = corners.reshape(-1, 3)
    n = corners.shape[0]
    unstructuredGridToVTK(
        path,
        np.ascontiguousarray(pts[:, 0]),
        np.ascontiguousarray(pts[:, 1]),
        np.ascontiguousarray(pts[:, 2]),
        connectivity=np.arange(4 * n, dtype=np.int64),
        offsets=4 * np.arange(1, n + 1, dtype=np.int64),
        cell_types=np.full(n, VtkQuad.tid, dtype=np.uint8),
    )


def tray_quads(lx: float, ly: float, z: float, walls: bool, wall_height: float) -> np.ndarray:
    """The floor at height ``z`` (and the side walls up to ``z + wall_height``) as quads."""
    q = [[[0, 0, z], [lx, 0, z], [lx, ly, z], [0, ly, z]]]
    if walls:
        top = z + wall_height
        q += [
            [[0, 0, z], [0, ly, z], [0, ly, top], [0, 0, top]],
            [[lx, 0, z], [lx, ly, z], [lx, ly, top], [lx, 0, top]],
            [[0, 0, z], [lx, 0, z], [lx, 0, top], [0, 0, top]],
            [[0, ly, z], [lx, ly, z], [lx, ly, top], [0, ly, top]],
        ]
    return np.array(q, dtype=float)


def plate_quads(plate: DrawnPlate, segments: int = PLATE_SEGMENTS) -> np.ndarray:
    """The suction plate as quads: a vertical disc's two faces (as fans of thin quads) and
    its rim, or a horizontal plate's underside, from its description."""
    R, xc, yc, zl = plate.radius, plate.xc, plate.yc, plate.z_low
    a = np.linspace(0.0, 2 * math.pi, segments + 1)
    q = []
    if plate.kind == "vertical":
        cx, cz, hw = xc, zl + R, 0.5 * plate.width
        for a0, a1 in zip(a[:-1], a[1:]):
            p0 = (cx + R * math.sin(a0), cz - R * math.cos(a0))
            p1 = (cx + R * math.sin(a1), cz - R * math.cos(a1))
            q.append(
                [[p0[0], yc - hw, p0[1]], [p1[0], yc - hw, p1[1]], [p1[0], yc + hw, p1[1]], [p0[0], yc + hw, p0[1]]]
            )  # rim
            for y in (yc - hw, yc + hw):  # faces: a degenerate quad (triangle) per segment
                q.append([[cx, y, cz], [p0[0], y, p0[1]], [p1[0], y, p1[1]], [cx, y, cz]])
    else:
        cx, cy = xc, yc + R
        for a0, a1 in zip(a[:-1], a[1:]):
            q.append(
                [
                    [cx, cy, zl],
                    [cx + R * math.sin(a0), cy - R * math.cos(a0), zl],
                    [cx + R * math.sin(a1), cy - R * math.cos(a1), zl],
                    [cx, cy, zl],
                ]
            )
    return np.array(q, dtype=float)


class FrameWriter:
    """Writes a frame of the engine when its trigger (:mod:`vibroseed.io.triggers`) says so:
    ``every`` is a trigger, or a whole number n for :class:`~vibroseed.io.triggers.EveryNth`
    (the 1st offer, then every n-th). The base of :class:`VtkSeries` and
    :class:`vibroseed.io.trajectory.TrajectoryWriter`."""

    option = "--every"

    def __init__(self, every: int | Trigger):
        self.trigger = every if isinstance(every, Trigger) else EveryNth(every, self.option)

    def offer(self, eng) -> bool:
        """Called at every frame of a run (sample, check): writes one if due; returns whether it did."""
        if not self.trigger(eng.time):
            return False
        self.write(eng)
        return True

    def write(self, eng) -> None:  # pragma: no cover - abstract
        raise NotImplementedError


class VtkSeries(FrameWriter):
    """Frames of a run under ``out_dir/vtk`` (see the module docstring)."""

    option = "--vtk-every"

    def __init__(self, out_dir: str | Path, every: int, lx: float, ly: float, walls: bool):
        super().__init__(every)
        self.dir = Path(out_dir) / "vtk"
        self.dir.mkdir(parents=True, exist_ok=True)
        self.lx, self.ly, self.walls = lx, ly, walls
        self.plate: DrawnPlate | None = None  # the engine's suction plate, read at the first frame written
        self.meshes: DrawnMeshes | None = None  # or its mesh walls
        self.frames: dict[str, list[tuple[str, float]]] = {"seeds": [], "tray": [], "holes": [], "meshes": []}
        for key in self.frames:  # a resumed run continues the series it finds
            self.frames[key] = _read_pvd(self.dir / f"{key}.pvd")

    def write(self, eng) -> None:
        from pyevtk.hl import pointsToVTK

        t = float(eng.time)
        for key in self.frames:  # frames from after a checkpoint we resumed from are superseded
            self.frames[key] = [e for e in self.frames[key] if e[1] < t]
        k = len(self.frames["seeds"])
        for desc in descriptions(eng.external_description):
            if is_meshes(desc):
                self.meshes = self.meshes or desc
                continue
            if self.plate is not None:
                continue
            self.plate = desc
            if k == 0 or not (self.dir / "plate.vtu").is_file():
                _quads_to_vtk(str(self.dir / "plate"), plate_quads(self.plate))
        pos, vel, om = eng.pos, eng.vel, eng.omega
        col = lambda a, c: np.ascontiguousarray(a[:, c])  # noqa: E731
        name = f"seeds_{k:06d}"
        pointsToVTK(
            str(self.dir / name),
            col(pos, 0),
            col(pos, 1),
            col(pos, 2),
            data={
                "radius": np.ascontiguousarray(eng.radius),
                "velocity": (col(vel, 0), col(vel, 1), col(vel, 2)),
                "angular_velocity": (col(om, 0), col(om, 1), col(om, 2)),
                "speed": np.ascontiguousarray(np.linalg.norm(vel, axis=1)),
                "seed_id": np.arange(eng.n, dtype=np.int64),
            },
        )
        self.frames["seeds"].append((name + ".vtu", t))
        name = f"tray_{k:06d}"
        _quads_to_vtk(
            str(self.dir / name), tray_quads(self.lx, self.ly, eng.tray_z, self.walls, 4 * float(np.max(eng.radius)))
        )
        self.frames["tray"].append((name + ".vtu", t))
        if self.plate is not None:
            self._holes(k, t)
        if self.meshes is not None:
            name = f"meshes_{k:06d}"
            meshes_to_vtk(str(self.dir / name), self.meshes.posed(t, eng.tray_z))
            self.frames["meshes"].append((name + ".vtu", t))
        for key, entries in self.frames.items():
            if entries:
                _pvd(self.dir / f"{key}.pvd", entries)

    def _holes(self, k: int, t: float) -> None:
        from pyevtk.hl import pointsToVTK

        n = self.plate.holes
        xyz = self.plate.hole_positions(t)
        on = self.plate.vacuum_on(t)
        name = f"holes_{k:06d}"
        pointsToVTK(
            str(self.dir / name),
            np.ascontiguousarray(xyz[:, 0]),
            np.ascontiguousarray(xyz[:, 1]),
            np.ascontiguousarray(xyz[:, 2]),
            data={"vacuum": on, "hole_id": np.arange(n, dtype=np.int64)},
        )
        self.frames["holes"].append((name + ".vtu", t))
