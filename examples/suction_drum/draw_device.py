"""Draw the example device at the last frame of a run's trajectory: side view (x-z) and top view
(x-y) of the meshes' outlines, the seeds and the drum's holes.

    python draw_device.py RUN_FOLDER [--out device.png]

RUN_FOLDER holds the trajectory.h5 of a ``vibroseed simulate`` or ``meter`` run made with
``--trajectory-every N`` (frames).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import trimesh
from matplotlib.collections import LineCollection
from matplotlib.patches import Circle

from vibroseed.io.trajectory import read_trajectory

#: an edge is drawn where its two faces meet at more than this angle [deg], or where it is open
FEATURE_ANGLE = 20.0


def outline_edges(verts: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Vertex pairs of the mesh's outline: open edges and creases."""
    mesh = trimesh.Trimesh(verts, faces, process=False)
    crease = mesh.face_adjacency_edges[mesh.face_adjacency_angles > np.radians(FEATURE_ANGLE)]
    edges = mesh.edges_sorted
    unique, counts = np.unique(edges, axis=0, return_counts=True)
    return np.vstack([crease, unique[counts == 1]])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("run", type=Path)
    ap.add_argument("--out", type=Path, default=None)
    args = ap.parse_args()
    tr = read_trajectory(args.run / "trajectory.h5")
    k = len(tr["t"]) - 1
    verts = tr["mesh_verts"][k].astype(np.float64)
    edges = outline_edges(verts, tr["mesh_faces"])
    pos, radii = tr["pos"][k], tr["radius"]
    fig, axes = plt.subplots(2, 1, figsize=(8, 7), constrained_layout=True)
    for ax, (a, b), label in zip(axes, ((0, 2), (0, 1)), ("side (x-z)", "top (x-y)")):
        ax.add_collection(LineCollection(verts[edges][:, :, [a, b]] * 1e3, colors="0.3", linewidths=0.7))
        for p, rad in zip(pos, radii):
            ax.add_patch(Circle((p[a] * 1e3, p[b] * 1e3), rad * 1e3, color="tab:orange", alpha=0.6, lw=0))
        if "plate_hole_pos" in tr:  # the holes on the drum's near half (over the tray)
            h = tr["plate_hole_pos"][k][tr["plate_hole_near"][k] > 0]
            ax.plot(h[:, a] * 1e3, h[:, b] * 1e3, "k.", ms=4)
        ax.set_aspect("equal")
        ax.set_xlim(-25, 85)
        ax.set_ylim((-5, 45) if b == 2 else (-25, 55))
        ax.set_xlabel("x [mm]")
        ax.set_ylabel(("z" if b == 2 else "y") + " [mm]")
        ax.set_title(f"{label} at t = {tr['t'][k]:.3f} s")
    out = args.out or args.run / "device.png"
    fig.savefig(out, dpi=130)
    print(out)


if __name__ == "__main__":
    main()
