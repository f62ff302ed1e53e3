"""What compiling the engine costs: the first drop test from an empty numba cache.

    python benchmarks/compile_cost.py [--set KEY=VALUE ...]

A fresh machine compiles every kernel once (numba's on-disk cache is keyed by each source
file's path and contents, and CI runs on a fresh machine). This runs ``vibroseed drop`` at
dt = 10 us (a few thousand steps: nearly all of the time is compiling the time loop for the
scenario's records layout, short without rolling resistance, rolling with it) with
``NUMBA_CACHE_DIR`` set to a new empty folder, and prints the wall time from before the import. ``--set`` takes scenario
overrides (``--set 'contact.seed_wall.rolling="constant"'`` for the rolling layout).
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--set", action="append", default=[], dest="sets", metavar="KEY=VALUE")
    a = ap.parse_args()
    with tempfile.TemporaryDirectory(prefix="vibroseed-numba-") as cache:
        os.environ["NUMBA_CACHE_DIR"] = cache  # before numba is imported
        t0 = time.perf_counter()
        from vibroseed.runs.bench_tests import run_drop
        from vibroseed.scenario import load_scenario

        res = run_drop(load_scenario(None, ["run.timestep=1e-5", *a.sets]))
        wall = time.perf_counter() - t0
    print(f"first drop run from an empty cache: {wall:.1f} s (restitution {res.summary['drop_restitution']:.6f})")


if __name__ == "__main__":
    main()
