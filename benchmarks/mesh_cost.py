"""What a mesh tray costs: tray-1k on the analytic floor against the same bed on a mesh floor,
timed in alternation (issue 24: at most 1.3x per particle-step for about 10 000 triangles).

    python benchmarks/mesh_cost.py [--case tray-1k] [--threads 1,2] [--periods 1] [--chunks 10]

The bed is tray-N (``vibroseed.studies.bench``, the paper's seeds on the periodic patch, 10.5 Hz,
4 mm), built, settled and vibrated on the analytic floor. Each mesh bed starts from that state
with the analytic floor moved 1 m down (fixed) and a mesh floor carried by the tray in its
place, covering the patch and a margin of two radii around it (seeds leave the patch by up to
a skin between rebuilds). Three mesh trays:

* ``floor-2``: the floor as two triangles (what a CAD tool exports for a flat floor): the cost
  of the mesh path itself;
* ``floor-2+hopper-10k``: the same floor and a finely cut hopper of about 10 000 triangles
  30 mm above the bed, which no seed touches: the cost of triangles far from the seeds;
* ``floor-10k``: the floor cut into about 10 000 triangles (0.8 mm, smaller than a seed): the
  worst case, every floor seed over many small triangles.

Each mesh bed is timed against the analytic one with ``interleaved_ratio``. Printed: ns per
particle-step of both and the ratio (``--trays`` picks some of the three).
"""

from __future__ import annotations

import argparse
import json
import math

import numpy as np

from vibroseed.engine import Engine
from vibroseed.engine import params as P
from vibroseed.engine.mesh_walls import MeshMotion, MeshWall, MeshWalls
from vibroseed.engine.walls import PlaneWall
from vibroseed.studies.bench import interleaved_ratio, warm_bed


def grid_square(x0: float, x1: float, cells: int, z: float = 0.0):
    """The square ``[x0, x1]^2`` at height z as ``cells x cells`` squares of two triangles."""
    xs = np.linspace(x0, x1, cells + 1)
    gx, gy = np.meshgrid(xs, xs, indexing="ij")
    verts = np.column_stack([gx.ravel(), gy.ravel(), np.full(gx.size, z)])
    i, j = np.meshgrid(np.arange(cells), np.arange(cells), indexing="ij")
    a = (i * (cells + 1) + j).ravel()
    b, c, d = a + cells + 1, a + cells + 2, a + 1
    faces = np.concatenate([np.column_stack([a, b, c]), np.column_stack([a, c, d])])
    return verts, faces


def hopper(centre_x: float, centre_y: float, z: float, radius: float, rings: int, segments: int):
    """A cone (a hopper's funnel) of about ``2 rings segments`` triangles, apex down at height z."""
    th = np.linspace(0.0, 2.0 * math.pi, segments, endpoint=False)
    verts = [[centre_x, centre_y, z]]
    for k in range(1, rings + 1):
        rr = radius * k / rings
        verts += [[centre_x + rr * math.cos(t), centre_y + rr * math.sin(t), z + rr] for t in th]
    verts = np.array(verts)
    faces = [[0, 1 + s, 1 + (s + 1) % segments] for s in range(segments)]
    for k in range(1, rings):
        o0, o1 = 1 + (k - 1) * segments, 1 + k * segments
        for s in range(segments):
            s1 = (s + 1) % segments
            faces += [[o0 + s, o1 + s, o1 + s1], [o0 + s, o1 + s1, o0 + s1]]
    return verts, np.array(faces)


def mesh_bed(warm: tuple[int, dict, int], meshes: list[tuple[np.ndarray, np.ndarray]]) -> tuple[int, dict, int]:
    n, state, period = warm
    eng = Engine.from_state(state)
    law = tuple(eng.params[P.SEED_WALL_LAW : P.SEED_WALL_LAW + P.PAIR_SIZE])
    eng.set_walls([PlaneWall((0.0, 0.0, 1.0), -1.0, "the analytic floor, out of the way", moves_with_tray=False)])
    walls = [MeshWall(f"mesh{k}", v, f, law, MeshMotion(with_tray=True)) for k, (v, f) in enumerate(meshes)]
    eng.set_external(MeshWalls(eng.n, walls, reach=float(np.max(eng.radius))))
    return n, eng.state(), period


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--case", default="tray-1k")
    ap.add_argument("--threads", default="1,2")
    ap.add_argument("--periods", type=int, default=1)
    ap.add_argument("--chunks", type=int, default=10)
    ap.add_argument("--trays", default="floor-2,floor-2+hopper-10k,floor-10k")
    ap.add_argument("--json", default=None)
    a = ap.parse_args()
    lin = warm_bed(a.case, print)
    st = lin[1]
    lx, r = float(st["params"][P.LX]), float(np.max(st["radius"]))
    lo, hi = -2.0 * r, lx + 2.0 * r
    floor2 = grid_square(lo, hi, 1)
    trays = {
        "floor-2": [floor2],
        "floor-2+hopper-10k": [floor2, hopper(0.5 * lx, 0.5 * lx, 0.03, 0.5 * lx, 50, 100)],
        "floor-10k": [grid_square(lo, hi, 71)],
    }
    rows = []
    for name in a.trays.split(","):
        meshes = trays[name]
        triangles = sum(len(f) for _, f in meshes)
        bed = mesh_bed(lin, meshes)
        for th in (int(t) for t in a.threads.split(",")):
            res = interleaved_ratio(lin, bed, th, a.periods, a.chunks)
            res.update(tray=name, triangles=triangles)
            rows.append(res)
            print(
                f"{a.case} {th} thread(s), {name} ({triangles} triangles): analytic "
                f"{res['small_ns_per_particle_step']:.1f} ns, mesh {res['large_ns_per_particle_step']:.1f} ns "
                f"per particle-step: ratio {res['ratio']:.3f}",
                flush=True,
            )
    if a.json:
        with open(a.json, "w") as fh:
            json.dump(rows, fh, indent=1)


if __name__ == "__main__":
    main()
