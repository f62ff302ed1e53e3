"""Saved trajectories and their animation (``vibroseed animate``).

:class:`TrajectoryWriter` appends frames to ``OUT/trajectory.h5`` (h5py,
extendable datasets, the file closed after every frame so an interrupted
run keeps what it wrote): ``t`` [s], ``tray_z`` [m], ``pos`` and ``vel``
(frames x seeds x 3, float32: positions to ~0.1 um over a 0.1 m bed, plenty
for pictures), once ``radius`` [m]; with a suction plate, its outline as the file's
attributes ``plate_kind``, ``plate_radius``, ``plate_width``, ``plate_xc``, ``plate_yc``,
``plate_z_low`` [m] and, per frame, its holes' mouths ``plate_hole_pos`` [m] (frames x
holes x 3) and ``plate_hole_near`` (1 on the plate's near half), all from the plate's public
description (:class:`vibroseed.io.paraview.DrawnPlate`); with mesh walls, their triangles
``mesh_faces`` once and their vertices at each frame's pose ``mesh_verts`` [m] (frames x
vertices x 3). Frames come at the same points as
the ParaView frames: every ``every``-th sample of ``simulate`` or check of ``meter``.
Files written by vibroseed 0.2 hold the plate's parameter vector ``suction`` instead; the
command that animates them draws their plate from it.

:func:`animate` renders a side view (x-z) and a top view (x-y) with seeds
coloured by speed, the tray floor, the mesh walls' edges, the suction plate and its holes, and the
time and vibration phase, as GIF (Pillow, always available with matplotlib)
or MP4 (needs ffmpeg).
"""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace

import numpy as np

from vibroseed.io.paraview import DrawnPlate, FrameWriter, descriptions, is_meshes

TRAJECTORY_NAME = "trajectory.h5"
#: the plate's outline, as attributes of the file (``plate_<name>``)
PLATE_ATTRS = ("kind", "radius", "width", "xc", "yc", "z_low")
#: the datasets with one entry per frame
FRAME_DATA = ("t", "tray_z", "pos", "vel", "plate_hole_pos", "plate_hole_near", "mesh_verts")


class TrajectoryWriter(FrameWriter):
    """Frames of a run in ``out_dir/trajectory.h5``, on every ``every``-th offer."""

    option = "--trajectory-every"

    def __init__(self, out_dir: str | Path, every: int):
        super().__init__(every)
        self.path = Path(out_dir) / TRAJECTORY_NAME

    def write(self, eng) -> None:
        import h5py

        n = eng.n
        descs = descriptions(eng.external_description)
        plates = [d for d in descs if not is_meshes(d)]
        plate: DrawnPlate | None = plates[0] if plates else None  # the suction plate, if any
        meshes = [d for d in descs if is_meshes(d)]
        posed = meshes[0].posed(eng.time, eng.tray_z) if meshes else None  # the mesh walls at their pose
        with h5py.File(self.path, "a") as fh:
            if "t" not in fh:
                fh.create_dataset("t", shape=(0,), maxshape=(None,), dtype="f8")
                fh.create_dataset("tray_z", shape=(0,), maxshape=(None,), dtype="f8")
                for k in ("pos", "vel"):
                    fh.create_dataset(k, shape=(0, n, 3), maxshape=(None, n, 3), dtype="f4", chunks=(1, n, 3))
                fh.create_dataset("radius", data=np.asarray(eng.radius))
                if plate is not None:
                    for a in PLATE_ATTRS:
                        fh.attrs[f"plate_{a}"] = getattr(plate, a)
                    h = plate.holes
                    fh.create_dataset("plate_hole_pos", shape=(0, h, 3), maxshape=(None, h, 3), dtype="f4")
                    fh.create_dataset("plate_hole_near", shape=(0, h), maxshape=(None, h), dtype="u1")
                if posed is not None:
                    base = np.cumsum([0] + [len(v) for _, v, _ in posed[:-1]])
                    faces = np.concatenate([f + b for (_, _, f), b in zip(posed, base)])
                    fh.create_dataset("mesh_faces", data=faces.astype(np.int64))
                    nv = int(sum(len(v) for _, v, _ in posed))
                    fh.create_dataset(
                        "mesh_verts", shape=(0, nv, 3), maxshape=(None, nv, 3), dtype="f4", chunks=(1, nv, 3)
                    )
            frame_data = [k for k in FRAME_DATA if k in fh]
            t = fh["t"]
            if len(t) and t[-1] >= eng.time:  # resumed: frames after the checkpoint are replaced
                keep = int(np.searchsorted(t[()], eng.time))
                for k in frame_data:
                    fh[k].resize(keep, axis=0)
            k = len(fh["t"])
            for name in frame_data:
                fh[name].resize(k + 1, axis=0)
            fh["t"][k] = eng.time
            fh["tray_z"][k] = eng.tray_z
            fh["pos"][k] = eng.pos
            fh["vel"][k] = eng.vel
            if posed is not None and "mesh_verts" in fh:
                fh["mesh_verts"][k] = np.concatenate([v for _, v, _ in posed])
            if plate is not None and "plate_hole_pos" in fh:
                fh["plate_hole_pos"][k] = plate.hole_positions(eng.time)
                fh["plate_hole_near"][k] = np.cos(plate.hole_angles(eng.time)) > 0.0


def read_trajectory(path: str | Path) -> dict:
    import h5py

    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no trajectory (runs write one with --trajectory-every N)")
    with h5py.File(path, "r") as fh:
        out = {k: fh[k][()] for k in fh}
        if "plate_kind" in fh.attrs:
            out["plate"] = {a: fh.attrs[f"plate_{a}"] for a in PLATE_ATTRS}
            out["plate"]["kind"] = str(out["plate"]["kind"])
        return out


def animate(
    run_dir: str | Path,
    out: str | Path | None = None,
    fps: int = 20,
    frequency: float | None = None,
    lx: float | None = None,
    ly: float | None = None,
    plate: DrawnPlate | None = None,
) -> Path:
    """Render ``run_dir/trajectory.h5`` as ``out`` (default ``run_dir/animation.gif``; ``.mp4``
    needs ffmpeg). ``frequency`` [Hz] gives the phase shown; ``lx``, ``ly`` [m] the patch;
    ``plate`` the suction plate of a file that stores only its parameter vector (vibroseed 0.2)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib import animation
    from matplotlib.collections import EllipseCollection

    run_dir = Path(run_dir)
    tr = read_trajectory(run_dir / TRAJECTORY_NAME)
    out = Path(out) if out is not None else run_dir / "animation.gif"
    pos, vel, t, tz, r = tr["pos"], tr["vel"], tr["t"], tr["tray_z"], tr["radius"]
    if len(t) == 0:
        raise ValueError(f"{run_dir / TRAJECTORY_NAME} holds no frames")
    hole_pos = hole_near = None
    if "plate" in tr:
        plate = SimpleNamespace(**tr["plate"])
        hole_pos, hole_near = tr["plate_hole_pos"], tr["plate_hole_near"].astype(bool)
    elif plate is not None:
        hole_pos = np.array([plate.hole_positions(tk) for tk in t])
        hole_near = np.array([np.cos(plate.hole_angles(tk)) > 0.0 for tk in t])
    lx = lx if lx is not None else float(np.max(pos[..., 0]) + np.max(r))
    ly = ly if ly is not None else float(np.max(pos[..., 1]) + np.max(r))
    speed = np.linalg.norm(vel, axis=2)
    vmax = max(float(np.percentile(speed, 99)), 1e-6)
    ztop = float(np.max(pos[..., 2]) + 2 * np.max(r))
    if plate is not None:
        ztop = max(ztop, plate.z_low + 0.3 * lx)
    fig, (side, top) = plt.subplots(1, 2, figsize=(11, 4.2), gridspec_kw={"width_ratios": [1.4, 1]})
    views = []
    for ax, (a, b), size in ((side, (0, 2), (lx, ztop)), (top, (0, 1), (lx, ly))):
        coll = EllipseCollection(
            2e3 * r,
            2e3 * r,
            np.zeros_like(r),
            units="xy",
            offsets=pos[0][:, [a, b]] * 1e3,
            offset_transform=ax.transData,
            cmap="viridis",
            linewidths=0,
        )  # seeds to scale [mm]
        coll.set_array(speed[0])
        coll.set_clim(0.0, vmax)
        ax.add_collection(coll)
        ax.set_xlim(0, size[0] * 1e3)
        ax.set_ylim((min(float(np.min(tz)), 0.0) * 1e3 - 1) if b == 2 else 0, size[1] * 1e3)
        ax.set_aspect("equal")
        views.append((coll, a, b))
    side.set_xlabel("x [mm]")
    side.set_ylabel("z [mm]")
    top.set_xlabel("x [mm]")
    top.set_ylabel("y [mm]")
    (floor,) = side.plot([0, lx * 1e3], [tz[0] * 1e3] * 2, "k-", lw=2)
    mesh_lines = None
    if "mesh_verts" in tr:  # the mesh walls' edges, seen from the side and from above
        from matplotlib.collections import LineCollection

        faces = tr["mesh_faces"]
        edges = np.unique(
            np.sort(np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]]), axis=1), axis=0
        )
        mesh_lines = []
        for ax, (a, b) in ((side, (0, 2)), (top, (0, 1))):
            lines = LineCollection(tr["mesh_verts"][0][edges][:, :, [a, b]] * 1e3, colors="0.4", linewidths=0.5)
            ax.add_collection(lines)
            mesh_lines.append((lines, a, b, edges))
    holes_side = holes_top = None
    if plate is not None and plate.kind == "vertical":
        R = plate.radius
        side.add_patch(plt.Circle((plate.xc * 1e3, (plate.z_low + R) * 1e3), R * 1e3, fill=False, color="C3"))
        hw = 0.5 * plate.width
        top.add_patch(plt.Rectangle((0, (plate.yc - hw) * 1e3), lx * 1e3, 2 * hw * 1e3, fill=False, color="C3"))
    elif plate is not None:
        R = plate.radius
        side.plot([0, lx * 1e3], [plate.z_low * 1e3] * 2, "-", color="C3")
        top.add_patch(plt.Circle((plate.xc * 1e3, (plate.yc + R) * 1e3), R * 1e3, fill=False, color="C3"))
    if plate is not None:
        (holes_side,) = side.plot([], [], "o", ms=3, color="C3")
        (holes_top,) = top.plot([], [], "o", ms=3, color="C3")
    fig.colorbar(views[1][0], ax=top, label="speed [m/s]")
    title = fig.suptitle("")

    def frame(k):
        for coll, a, b in views:
            coll.set_offsets(pos[k][:, [a, b]] * 1e3)
            coll.set_array(speed[k])
        floor.set_ydata([tz[k] * 1e3] * 2)
        for lines, a, b, edges in mesh_lines or ():
            lines.set_segments(tr["mesh_verts"][k][edges][:, :, [a, b]] * 1e3)
        phase = f", phase {360.0 * ((frequency * t[k]) % 1.0):5.1f} deg" if frequency else ""
        title.set_text(f"t = {t[k]:.4f} s{phase}")
        if holes_side is not None:
            xyz = hole_pos[k] * 1e3
            near = hole_near[k]
            holes_side.set_data(xyz[near, 0], xyz[near, 2])
            holes_top.set_data(xyz[near, 0], xyz[near, 1])
        return []

    anim = animation.FuncAnimation(fig, frame, frames=len(t), blit=False)
    if out.suffix == ".mp4":
        if not animation.writers.is_available("ffmpeg"):
            plt.close(fig)
            raise RuntimeError("MP4 needs ffmpeg on PATH (apt-get install ffmpeg); write a .gif instead")
        anim.save(out, writer=animation.FFMpegWriter(fps=fps))
    else:
        anim.save(out, writer=animation.PillowWriter(fps=fps))
    plt.close(fig)
    return out
