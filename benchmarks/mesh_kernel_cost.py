"""The mesh kernel alone: ns per seed of one ``mesh_forces`` call on a vibrated tray-1k bed over a
mesh floor, against the bed's whole step on the analytic floor (where a profile of the mesh
path starts).

    python benchmarks/mesh_kernel_cost.py [--case tray-1k] [--calls 3000] [--batches 15] [--threads 1]

The bed (``vibroseed.studies.bench.warm_bed``) is frozen at its state after warming; the mesh
floor (``floor-2`` and ``floor-10k`` of ``mesh_cost.py``) is evaluated ``--calls`` times on it
(the springs grow as in a step, so contacts keep their history), timed with ``perf_counter`` in
``--batches`` batches; printed: the fastest batch (this shared machine's slow spells fall on
some batches, not on the kernel). Each call's Python overhead (a few microseconds) is included.
"""

from __future__ import annotations

import argparse
import time

import numba
import numpy as np

from mesh_cost import grid_square, mesh_bed  # beside this script
from vibroseed.engine import Engine
from vibroseed.engine import params as P
from vibroseed.studies.bench import warm_bed


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--case", default="tray-1k")
    ap.add_argument("--calls", type=int, default=3000)
    ap.add_argument("--batches", type=int, default=15)
    ap.add_argument("--threads", type=int, default=1)
    a = ap.parse_args()
    numba.set_num_threads(a.threads)
    lin = warm_bed(a.case, print)
    st = lin[1]
    r = float(np.max(st["radius"]))
    lx = float(st["params"][P.LX])
    lo, hi = -2.0 * r, lx + 2.0 * r
    for name, mesh in (("floor-2", grid_square(lo, hi, 1)), ("floor-10k", grid_square(lo, hi, 71))):
        _, state, _ = mesh_bed(lin, [mesh])
        eng = Engine.from_state(state)
        walls = eng.external
        args = (eng.pos, eng.vel, eng.omega, eng.radius, eng.mass, eng.params, eng.time, eng.dt)
        walls.evaluate(*args)  # compiled, lists built
        per_batch = max(1, a.calls // a.batches)
        batches = []
        for _ in range(a.batches):
            t0 = time.perf_counter()
            for _ in range(per_batch):
                walls.evaluate(*args)
            batches.append((time.perf_counter() - t0) / per_batch / eng.n * 1e9)
        ns = min(batches)
        near = int(np.count_nonzero(np.any(walls.arrays.slot_mesh >= 0, axis=1)))
        print(f"{name}: {ns:.1f} ns per seed per call ({near} of {eng.n} seeds touch the mesh)", flush=True)


if __name__ == "__main__":
    main()
