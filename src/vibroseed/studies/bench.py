"""Engine throughput: particle-steps per second on settled, vibrating beds.

Cases (DESIGN; engine issue): "tray-1k" is 1000 seeds on the periodic
56 mm x 56 mm patch with the paper's parameters at 10.5 Hz, 4 mm and a
10 us step; "tray-8k" and "tray-32k" are the same layer with the side
scaled by sqrt(N/1000) (any "tray-N" or "tray-Nk" names such a bed). Each bed is settled, then vibrated for
``WARMUP_PERIODS`` periods as warm-up (compilation and the launch from rest
are not timed: the bed needs about three periods to reach its periodic
state, and its first periods run faster than the later ones); then whole
vibration periods are timed for each thread count, each thread count
starting from the same warmed-up state (so all time the same periods), so
every case averages over the same flight and impact phases and cases of
different size are comparable. Each period is timed separately
(``repeats`` of them) and the median is reported: this shared virtual
machine's speed wanders by tens of per cent from one second to the next.
"""

from __future__ import annotations

import math
import statistics
import time
from collections.abc import Callable

import numba

from vibroseed.engine import Engine, SineTray
from vibroseed.runs.bed_setup import build_bed, settle
from vibroseed.scenario import load_scenario

#: Vibration periods run before timing: past the bed's transient (about 3 periods here).
WARMUP_PERIODS = 5
CASES = {"tray-1k": 1000, "tray-8k": 8000, "tray-32k": 32000}
BASE_SIDE = 0.056  # m
#: Smallest bed "tray-N" may name: the periodic patch needs three cells per side.
MIN_SEEDS = 200


def case_seeds(case: str) -> int:
    """Seeds of a bench case: the named ones, or any "tray-N" / "tray-Nk" (the same layer, N seeds)."""
    if case in CASES:
        return CASES[case]
    text = case[5:] if case.startswith("tray-") else ""
    try:
        n = int(float(text[:-1]) * 1000) if text.endswith("k") else int(text)
    except ValueError:
        n = 0
    if n < MIN_SEEDS:
        raise ValueError(
            f"bench case {case!r}: allowed {', '.join(CASES)}, or tray-N / tray-Nk with at least "
            f"{MIN_SEEDS} seeds (e.g. tray-100k)"
        )
    return n


#: The bench beds' contact models: the paper's linear law, or Hertz–Mindlin of the rapeseed preset
#: (its material and interactions, EPSD rolling resistance: LAMMPS has it) on the paper's seed size
#: and mass, so that the bed's geometry is tray-N's and only the contact law differs.
#: The rapeseed preset on the paper's seed size and mass (one size: no distribution).
_RAPESEED_ON_PAPER_SEED = [
    'seed.preset="rapeseed"',
    "seed.radius=1.4e-3",
    "seed.mass=2e-5",
    "seed.size_distribution.std=0",
]
CONTACTS = {
    "linear": [],
    "hertz_mindlin": [*_RAPESEED_ON_PAPER_SEED, 'contact.seed_seed.rolling="sds"', 'contact.seed_wall.rolling="sds"'],
    # the preset as it comes: EDEM's standard rolling friction (constant directional torque)
    "hertz_mindlin_constant": [*_RAPESEED_ON_PAPER_SEED],
    # the same without rolling resistance: what the Hertz-Mindlin law alone costs
    "hertz_mindlin_no_rolling": [
        *_RAPESEED_ON_PAPER_SEED,
        "contact.seed_seed.rolling_friction=0",
        "contact.seed_wall.rolling_friction=0",
    ],
}


def bench_scenario(n: int, overrides: list[str] | None = None):
    side = BASE_SIDE * math.sqrt(n / 1000.0)
    return load_scenario(
        None,
        [f"bed.seeds={n}", f"tray.length={side}", f"tray.width={side}", 'tray.sides="periodic"', *(overrides or [])],
    )


def warm_bed(case: str, log: Callable[[str], None] = print, contact: str = "linear") -> tuple[int, dict, int]:
    """A bench bed built, settled and vibrated for ``WARMUP_PERIODS`` periods: returns its seeds,
    its state (:meth:`Engine.state`) and the steps of one vibration period; ``contact``: its
    contact model (:data:`CONTACTS`)."""
    n = case_seeds(case)
    s = bench_scenario(n, CONTACTS[contact])
    log(f"{case}: building and settling {n} seeds ...")
    eng = build_bed(s)
    settle(eng, s)
    eng.set_tray(SineTray(s.vibration.amplitude, s.vibration.frequency))
    period = int(round(1.0 / (s.vibration.frequency * s.run.timestep)))
    eng.run(WARMUP_PERIODS * period)  # warm-up: kernels compiled, the bed in its periodic state
    return n, eng.state(), period


def run_bench(
    cases: list[str],
    threads: list[int],
    steps: int | None = None,
    log: Callable[[str], None] = print,
    repeats: int = 3,
    states: dict | None = None,
) -> list[dict]:
    """Time each case at each thread count; returns one record per (case, threads).

    ``states``, if given, receives each case's warmed-up ``(seeds, state, period)``
    (:func:`warm_bed`), for :func:`interleaved_ratio`."""
    out = []
    max_threads = numba.config.NUMBA_NUM_THREADS
    for case in cases:
        n, warm, period = warm_bed(case, log)
        if states is not None:
            states[case] = (n, warm, period)
        nsteps = steps or period
        for th in threads:
            if th > max_threads:
                log(f"{case}: {th} threads requested, only {max_threads} available; skipped")
                continue
            numba.set_num_threads(th)
            eng = Engine.from_state(warm)  # every thread count times the same periods
            b0 = eng.rebuilds
            walls = []
            for _ in range(repeats):
                t0 = time.perf_counter()
                eng.run(nsteps)
                walls.append(time.perf_counter() - t0)
            wall = statistics.median(walls)
            rec = {
                "case": case,
                "seeds": n,
                "threads": th,
                "steps": nsteps,
                "repeats": repeats,
                "wall_s": wall,
                "particle_steps_per_second": n * nsteps / wall,
                "best_particle_steps_per_second": n * nsteps / min(walls),
                "ns_per_particle_step": wall / (n * nsteps) * 1e9,
                "neighbour_capacity": eng.capacity,
                "rebuilds": (eng.rebuilds - b0) / repeats,
                "bytes_per_seed": eng.memory_bytes() / n,
            }
            log(
                f"{case}: {th} thread(s): {rec['particle_steps_per_second']:.3e} particle-steps/s "
                f"(median of {repeats} x {nsteps} steps; best {rec['best_particle_steps_per_second']:.3e}; "
                f"{rec['ns_per_particle_step']:.1f} ns per particle-step)"
            )
            out.append(rec)
        numba.set_num_threads(max_threads)
    return out


def interleaved_ratio(
    small: tuple[int, dict, int], large: tuple[int, dict, int], threads: int, periods: int = 1, chunks: int = 20
) -> dict:
    """Time per particle-step of a large bed against a small one, measured in alternation.

    ``small`` and ``large`` are :func:`warm_bed` results with the same period. Each of the
    large bed's ``periods`` periods is cut into ``chunks`` pieces, and after each piece the
    small bed runs one whole period: both beds are timed over whole periods, and their
    samples are spread evenly over the same stretch of wall time, so a slow spell of this
    shared machine (they last seconds to minutes) slows both alike instead of one. Returns
    both beds' mean nanoseconds per particle-step and their ratio (``ratio`` = large / small).
    """
    n_s, st_s, period = small
    n_l, st_l, period_l = large
    if period_l != period:
        raise ValueError(f"interleaved_ratio: periods differ ({period} and {period_l} steps)")
    numba.set_num_threads(threads)
    try:
        es, el = Engine.from_state(st_s), Engine.from_state(st_l)
        es.run(10)  # (kernels loaded for this thread count)
        el.run(10)
        es, el = Engine.from_state(st_s), Engine.from_state(st_l)
        edges = [round(period * c / chunks) for c in range(chunks + 1)]
        t_small = t_large = 0.0
        for _ in range(periods):
            for c in range(chunks):
                t0 = time.perf_counter()
                el.run(edges[c + 1] - edges[c])
                t1 = time.perf_counter()
                es.run(period)
                t2 = time.perf_counter()
                t_large += t1 - t0
                t_small += t2 - t1
    finally:
        numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)
    ns_s = t_small / (n_s * period * periods * chunks) * 1e9
    ns_l = t_large / (n_l * period * periods) * 1e9
    return {
        "small_seeds": n_s,
        "large_seeds": n_l,
        "threads": threads,
        "periods": periods,
        "chunks": chunks,
        "small_steps": es.step_count - st_s["step_count"],
        "large_steps": el.step_count - st_l["step_count"],
        "small_ns_per_particle_step": ns_s,
        "large_ns_per_particle_step": ns_l,
        "ratio": ns_l / ns_s,
    }
