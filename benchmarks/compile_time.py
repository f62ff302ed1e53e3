"""Compile time of the engine's kernels for the two record layouts, from an empty cache.

    NUMBA_CACHE_DIR=$(mktemp -d) python benchmarks/compile_time.py [--functions 12]

Builds a 100-seed bench bed (``vibroseed.studies.bench``) with the linear law, then one with
Hertz–Mindlin and EPSD rolling resistance (``CONTACTS["hertz_mindlin"]``, rolling records), and
runs each ten steps: the second figure is what a bed with rolling resistance compiles on top
of the first (the kernels compiled for ``neighbors.RollingRecords``). After each, the functions
that took longest to compile, from numba's compile events (``numba.core.event``): the time
spent in each function's own compilation, callees' compilations excluded, and with them. A
function compiled twice (for two argument types: a literal ``False`` is its own type) shows
its two compilations summed. Run it with an empty ``NUMBA_CACHE_DIR``, or the figures are
cache loads.
"""

from __future__ import annotations

import argparse
import collections
import time

from numba.core import event


class CompileTimes(event.Listener):
    """Wall time of each function's compilations, with and without its callees' [s]."""

    def __init__(self):
        self.stack: list[list] = []
        self.total: collections.Counter = collections.Counter()
        self.own: collections.Counter = collections.Counter()

    def on_start(self, ev):
        name = ev.data["dispatcher"].py_func.__qualname__ if "dispatcher" in ev.data else str(ev.kind)
        self.stack.append([name, time.perf_counter(), 0.0])

    def on_end(self, ev):
        name, t0, callees = self.stack.pop()
        dt = time.perf_counter() - t0
        self.total[name] += dt
        self.own[name] += dt - callees
        if self.stack:
            self.stack[-1][2] += dt


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--functions", type=int, default=12, help="how many functions to list per bed")
    a = ap.parse_args()
    times = CompileTimes()
    event.register("numba:compile", times)
    t0 = time.time()
    from vibroseed.runs.bed_setup import build_bed
    from vibroseed.studies.bench import CONTACTS, bench_scenario

    print(f"import {time.time() - t0:.0f} s", flush=True)
    for contact in ("linear", "hertz_mindlin"):
        t = time.time()
        eng = build_bed(bench_scenario(100, CONTACTS[contact]))
        eng.run(10)
        print(f"{contact}: build + first run {time.time() - t:.0f} s (rolling {eng.rolling})", flush=True)
        for name, own in times.own.most_common(a.functions):
            print(f"  {own:7.1f} s own {times.total[name]:7.1f} s with callees  {name}")
        times.own.clear()
        times.total.clear()


if __name__ == "__main__":
    main()
