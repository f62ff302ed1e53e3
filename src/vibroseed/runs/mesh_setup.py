"""A scenario's CAD meshes as the engine's mesh walls, and the checks made before anything runs.

:func:`mesh_walls` reads each ``[meshes.NAME]`` file (:func:`vibroseed.io.meshes.load_mesh`),
gives it the law of its pair type against its material and its motion, and refuses a mesh that
moves faster than the step allows (:func:`check_mesh_speeds`). :func:`check_start_overlaps`
refuses a bed whose seeds start inside a mesh.
"""

from __future__ import annotations

import math

import numpy as np

from vibroseed.engine import Engine, SimulationError
from vibroseed.engine.mesh_walls import MeshError, MeshMotion, MeshWall, MeshWalls, motion_table
from vibroseed.engine.walls import PlaneWall
from vibroseed.io.meshes import MeshFileError, load_mesh, load_motion_table
from vibroseed.scenario import Scenario, max_radius, min_radius

#: a mesh may move at most this fraction of run.max_overlap x the smallest radius in one step,
#: so that no seed passes into it further than the overlap the run allows before its contact acts
TUNNEL_FRACTION = 0.5


def mesh_motion(s: Scenario, name: str) -> MeshMotion:
    """The engine's motion of mesh ``name`` (SI: the phase in rad, the speed in rad/s); the
    plate's body (``suction.body``) turns with the plate (:meth:`Scenario.plate_rotation`)."""
    if name == s.suction.body:
        axis, point, speed = s.plate_rotation()
        return MeshMotion(axis=axis, point=point, spin=speed)
    mo = s.meshes[name].motion
    table = None
    if mo.table is not None:
        table = load_motion_table(mo.table, f"meshes.{name}.motion.table")
        try:
            motion_table(table, mo.repeat, f"meshes.{name}.motion.table")
        except ValueError as err:
            raise MeshFileError(str(err)) from None
    return MeshMotion(
        direction=mo.unit("direction"),
        amplitude=mo.amplitude,
        frequency=mo.frequency,
        phase=math.radians(mo.phase),
        axis=mo.unit("axis"),
        point=tuple(mo.point),
        spin=mo.speed * 2.0 * math.pi / 60.0,
        with_tray=mo.with_tray,
        table=table,
        repeat=mo.repeat,
    )


def load_meshes(s: Scenario) -> list[MeshWall]:
    """Every mesh of the scenario, read and placed, with its law and motion."""
    out = []
    for name, m in s.meshes.items():
        verts, faces = load_mesh(
            m.file,
            name,
            units=m.units,
            scale=m.scale,
            rotate_axis=m.rotate_axis,
            rotate_angle=m.rotate_angle,
            translate=m.translate,
            closed=m.closed,
            min_extent=2.0 * min_radius(s),
        )
        try:
            out.append(MeshWall(name, verts, faces, s.mesh_law(name), mesh_motion(s, name)))
            _ = out[-1].topology  # degenerate or non-manifold triangles: refused here, not in the engine
        except (MeshError, ValueError) as err:
            raise MeshFileError(f"meshes.{name}: {err}") from None
    return out


def peak_mesh_speed(s: Scenario, mesh: MeshWall) -> float:
    """The fastest any point of ``mesh`` moves [m/s]: its sine's peak speed, its rotation's speed
    at the vertex farthest from the axis, and the tray's peak speed if it rides on the tray."""
    mo = mesh.motion
    rel = mesh.vertices - np.asarray(mo.point)
    axial = rel @ np.asarray(mo.axis)
    if mo.table is not None:  # a table turns about the point in any direction
        axial = np.zeros(len(rel))
    extent = float(np.sqrt(np.max(np.sum(rel * rel, axis=1) - axial * axial, initial=0.0)))
    tray_speed = 2.0 * math.pi * s.vibration.frequency * s.vibration.amplitude
    return mo.peak_speed(extent, tray_speed)


def mesh_step_advice(s: Scenario, meshes: list[MeshWall] | None = None) -> list[dict]:
    """Per mesh: its surface's peak speed [m/s] and the largest step [s] at which it moves at
    most :data:`TUNNEL_FRACTION` of ``run.max_overlap`` x the smallest radius per step (what
    ``vibroseed contact`` reports and a run checks); ``timestep_ok`` for ``run.timestep``."""
    allowed = TUNNEL_FRACTION * s.run.max_overlap * min_radius(s)
    out = []
    for mesh in load_meshes(s) if meshes is None else meshes:
        v = peak_mesh_speed(s, mesh)
        dt_max = allowed / v if v > 0.0 else None  # None: a mesh at rest allows any step
        out.append(
            {
                "mesh": mesh.name,
                "triangles": int(len(mesh.faces)),
                "peak_speed": v,
                "max_timestep": dt_max,
                "timestep_ok": dt_max is None or s.run.timestep <= dt_max,
            }
        )
    return out


def check_mesh_speeds(s: Scenario, meshes: list[MeshWall]) -> None:
    """Refuse a mesh whose surface moves more than :data:`TUNNEL_FRACTION` of the allowed overlap
    in one step: a thin mesh could then pass through a seed before its contact pushes it out."""
    allowed = TUNNEL_FRACTION * s.run.max_overlap * min_radius(s)
    for a in mesh_step_advice(s, meshes):
        if not a["timestep_ok"]:
            v = a["peak_speed"]
            raise SimulationError(
                f"meshes.{a['mesh']}: its surface moves at up to {v:.3g} m/s, {v * s.run.timestep:.3g} m per step "
                f"of run.timestep = {s.run.timestep:g} s; a seed could pass into it by more than the overlap the run "
                f"allows. Allowed: at most {allowed:.3g} m per step (half of run.max_overlap x the smallest "
                f"radius): use run.timestep <= {a['max_timestep']:.3g} s, or slow the mesh (meshes.{a['mesh']}.motion)"
            )


def tray_guard(s: Scenario, meshes: list[MeshWall]) -> float:
    """With ``tray.sides = "mesh"``: the height [m] over the tray's (it moves with the tray, prescribed
    or dynamic) below which a seed has fallen through the mesh tray: the tray meshes' lowest point
    less a seed diameter; else -inf."""
    if s.tray.sides != "mesh":
        return -math.inf
    low = min(float(np.min(m.vertices[:, 2])) for m in meshes if m.motion.with_tray)
    return low - 2.0 * max_radius(s)


def mesh_walls(s: Scenario, n: int) -> MeshWalls | None:
    """The provider holding every mesh of the scenario for an engine of ``n`` seeds (None without meshes)."""
    if not s.meshes:
        return None
    meshes = load_meshes(s)
    check_mesh_speeds(s, meshes)
    return MeshWalls(n, meshes, reach=max_radius(s), guard=tray_guard(s, meshes))


def no_analytic_tray(guard: float) -> list[PlaneWall]:
    """The wall table of a mesh tray: one fixed plane far below it, which no seed reaches (one
    that falls through the mesh stops the run at ``guard`` first): the engine needs one row."""
    return [PlaneWall((0.0, 0.0, 1.0), guard - 1.0, "no analytic floor (the tray is a mesh)", moves_with_tray=False)]


def check_start_overlaps(eng: Engine, walls: MeshWalls) -> None:
    """Refuse seeds that start inside a mesh (a mesh placed through the bed's insertion region)."""
    walls.evaluate(eng.pos, eng.vel, eng.omega, eng.radius, eng.mass, eng.params, eng.time)
    touching = np.flatnonzero(np.any(walls.arrays.slot_mesh >= 0, axis=1))
    names = sorted({name for i in touching[:50] for name, _ in walls.contacts(int(i))})
    walls.forget(np.arange(eng.n))
    if len(touching):
        raise SimulationError(
            f"{len(touching)} seeds start inside or touching the mesh {', '.join(names)} (the first: seed "
            f"{int(touching[0])} at {np.round(eng.pos[touching[0]], 6).tolist()} m); seeds are inserted on a "
            "lattice over the tray (tray.length x tray.width, from the floor up): move the mesh "
            "(meshes.NAME.translate) or make room (fewer bed.seeds)"
        )
