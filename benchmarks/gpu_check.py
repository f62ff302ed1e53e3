"""The GPU check: the Warp engine against the CPU engine, and its throughput, in one run.

    python benchmarks/gpu_check.py                      # on cuda:0 (a machine with a GPU)
    python benchmarks/gpu_check.py --device cpu --sizes 1000,4000 --steps 200   # here, no GPU

1. **CPU against Warp**: tray-1k (1000 seeds on the paper's periodic patch, settled and warmed
   up by the CPU engine, :func:`vibroseed.studies.bench.warm_bed`) for one vibration period on
   the CPU engine and on the Warp engine from the same state; every array of the state compared
   bit for bit (the number of differing values and the largest difference if any).
2. **Two Warp runs** of that period compared bit for bit.
3. **Throughput**: tray-1k tiled into k x k copies side by side (a periodic bed of ``1000 k^2``
   seeds in its periodic state) for each of ``--sizes``; particle-steps per second of the Warp
   engine and of the numba engine (all cores) on the same bed.
4. **A batch of 64 tray-1k cases**: not yet (issue 25, deliverable 5); reported as such.

Writes ``--out`` (``gpu_check.json``) and prints a summary. The Warp engine as it stands
launches its kernels from the host and reads the status back every step, so its figures
measure that first form, not the targets of issue 25.
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from pathlib import Path

import numba
import numpy as np

from vibroseed.engine import Engine, SineTray
from vibroseed.engine import params as P
from vibroseed.gpu import require_warp
from vibroseed.gpu.engine import WarpEngine
from vibroseed.studies.bench import warm_bed

#: State arrays compared between the engines (the slot arrays up to the pairs in use).
COMPARED = ("pos", "vel", "omega", "_vel_pred", "_omega_pred", "force", "torque", "floor_fz", "wall_xi")
SLOT_ARRAYS = ("contact", "slot_on", "up_j", "lo_slot")


def compare(ref: dict, got: dict, pairs: int) -> dict:
    """Per array: the values whose bits differ and the largest absolute difference."""
    out = {}
    for k in COMPARED + SLOT_ARRAYS:
        a = np.ascontiguousarray(np.asarray(ref[k])[:pairs] if k in SLOT_ARRAYS else ref[k])
        b = np.ascontiguousarray(np.asarray(got[k])[:pairs] if k in SLOT_ARRAYS else got[k])
        differ = a.view(np.uint8).reshape(a.shape + (-1,)) != b.view(np.uint8).reshape(b.shape + (-1,))
        n = int(differ.any(axis=-1).sum())
        out[k] = {"differ": n, "max_abs": float(np.max(np.abs(a.astype(float) - b.astype(float)))) if n else 0.0}
    return out


def tiled(state: dict, k: int) -> Engine:
    """The bed of ``state`` (a periodic patch) copied k x k times side by side, as a new engine."""
    p = np.array(state["params"], dtype=float)
    lx, ly = p[P.LX], p[P.LY]
    shifts = [(a * lx, b * ly) for a in range(k) for b in range(k)]
    pos = np.concatenate([state["pos"] + np.array([sx, sy, 0.0]) for sx, sy in shifts])
    reps = len(shifts)
    p[P.LX], p[P.LY] = k * lx, k * ly
    e = Engine(
        pos,
        np.tile(state["vel"], (reps, 1)),
        np.tile(state["radius"], reps),
        np.tile(state["mass"], reps),
        p,
        np.tile(state["omega"], (reps, 1)),
    )
    return e


def throughput(run, n: int, steps: int, repeats: int = 3) -> float:
    """Particle-steps per second of ``run(steps)`` (the median of ``repeats``, after one untimed call)."""
    run(max(1, steps // 10))
    walls = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        run(steps)
        walls.append(time.perf_counter() - t0)
    return n * steps / float(np.median(walls))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--device", default=None, help="cuda:0 (default where there is a GPU) or cpu")
    ap.add_argument("--sizes", default="10000,100000,1000000", help="bed sizes for the throughput (seeds)")
    ap.add_argument("--steps", type=int, default=1000, help="steps per timing at the smallest size")
    ap.add_argument("--out", default="out/gpu_check", help="output folder")
    args = ap.parse_args(argv)
    wp = require_warp()
    device = args.device or ("cuda:0" if wp.is_cuda_available() else "cpu")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    report: dict = {
        "device": device,
        "device_name": str(wp.get_device(device).name),
        "warp": wp.__version__,
        "numba_threads": numba.get_num_threads(),
        "machine": platform.processor() or platform.machine(),
    }
    t_start = time.perf_counter()
    print(f"gpu check on {device} ({report['device_name']}), numba on {report['numba_threads']} threads")

    n, warm, period = warm_bed("tray-1k", log=print)
    cpu = Engine.from_state(warm)  # on the sine tray, in its periodic state
    first = WarpEngine(Engine.from_state(warm), device=device)
    second = WarpEngine(Engine.from_state(warm), device=device)
    cpu.run(period)
    first.run(period)
    second.run(period)
    a, b = first.to_numpy(), second.to_numpy()
    report["cpu_vs_warp"] = compare(cpu.state(), a, cpu.pairs)
    report["period"] = {"steps": period, "rebuilds_cpu": cpu.rebuilds, "rebuilds_warp": first.rebuilds}
    report["warp_vs_warp"] = compare(a, b, cpu.pairs)
    same_cpu = all(v["differ"] == 0 for v in report["cpu_vs_warp"].values()) and cpu.rebuilds == first.rebuilds
    same_twice = all(v["differ"] == 0 for v in report["warp_vs_warp"].values())
    print(f"tray-1k, one period ({period} steps): CPU and Warp {'the same bits' if same_cpu else 'DIFFER'}; "
          f"two Warp runs {'the same bits' if same_twice else 'DIFFER'}")  # fmt: skip

    report["throughput"] = []
    sizes = [int(float(s)) for s in args.sizes.split(",")]
    for size in sizes:
        k = max(1, int(round(np.sqrt(size / n))))
        bed = tiled(warm, k)
        steps = max(20, int(args.steps * n * 10 / bed.n)) if bed.n > 10 * n else args.steps
        bed.set_tray(SineTray(4e-3, 10.5))
        warp_engine = WarpEngine(bed, device=device)
        warp_ps = throughput(warp_engine.run, bed.n, steps)
        cpu_ps = throughput(bed.run, bed.n, max(10, steps // 4))
        rec = {
            "seeds": bed.n,
            "steps": steps,
            "warp_particle_steps_per_s": warp_ps,
            "numba_particle_steps_per_s": cpu_ps,
        }
        report["throughput"].append(rec)
        print(f"{bed.n:>8} seeds: Warp {warp_ps:.3g}, numba {cpu_ps:.3g} particle-steps/s")
    report["batch_64_tray_1k"] = "not yet: batches of cases are issue 25's deliverable 5"
    report["wall_s"] = time.perf_counter() - t_start
    (out / "gpu_check.json").write_text(json.dumps(report, indent=2))
    print(f"wrote {out / 'gpu_check.json'} ({report['wall_s']:.0f} s)")
    return 0 if same_cpu and same_twice else 1


if __name__ == "__main__":
    raise SystemExit(main())
