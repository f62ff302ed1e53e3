"""Compile time of the engine's kernels for the two record layouts, from an empty cache.

    NUMBA_CACHE_DIR=$(mktemp -d) python benchmarks/compile_time.py

Builds a 100-seed bench bed (``vibroseed.studies.bench``) with the linear law, then one with
Hertz–Mindlin and EPSD rolling resistance (``CONTACTS["hertz_mindlin"]``, rolling records), and
runs each ten steps: the second figure is what a bed with rolling resistance compiles on top
of the first (the kernels compiled for ``neighbors.RollingRecords``). Run it with an empty
``NUMBA_CACHE_DIR``, or the figures are cache loads.
"""

from __future__ import annotations

import time


def main() -> None:
    t0 = time.time()
    from vibroseed.runs.bed_setup import build_bed
    from vibroseed.studies.bench import CONTACTS, bench_scenario

    print(f"import {time.time() - t0:.0f} s", flush=True)
    for contact in ("linear", "hertz_mindlin"):
        t = time.time()
        eng = build_bed(bench_scenario(100, CONTACTS[contact]))
        eng.run(10)
        print(f"{contact}: build + first run {time.time() - t:.0f} s (rolling {eng.rolling})", flush=True)


if __name__ == "__main__":
    main()
