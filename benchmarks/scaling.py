"""Throughput against the number of seeds: is the engine's cost linear in N?

    python benchmarks/scaling.py [--seeds 1000,2000,4000,8000,16000,32000,64000,100000]
                                 [--threads 1,2] [--repeats 2] [--out docs/img/scaling]
                                 [--interleave-periods 1 | --no-interleave]

The same layer as tray-1k (paper parameters, 10.5 Hz, 4 mm, 10 us step, periodic sides)
on a patch scaled by sqrt(N/1000), each bed settled and vibrated for five periods
(bench.WARMUP_PERIODS) before whole periods are timed (vibroseed.studies.bench). Prints particle-steps per
second, nanoseconds per particle-step relative to 1000 seeds (1.0 = linear cost) and the engine's memory per
seed; writes OUT.csv and OUT.png (particle-steps per second against N, one line per thread
count). A finished OUT.csv is not overwritten: pass another --out.

The beds are timed one after the other, so on this shared machine a slow spell during one
of them skews the ratio (session 11: 100 000 seeds at 1.71x and 1.44x of 1000 in two runs
of the same engine). The largest bed is therefore timed once more in alternation
with the smallest (vibroseed.studies.bench.interleaved_ratio: a twentieth of the large bed's period,
then a whole period of the small one, and again), and that ratio, which a spell slows on
both sides alike, is printed and kept in the column ``vs_smallest_interleaved``.
"""

import argparse
import csv
import sys
from pathlib import Path

from vibroseed.studies.bench import interleaved_ratio, run_bench


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seeds", default="1000,2000,4000,8000,16000,32000,64000,100000")
    ap.add_argument("--threads", default="1,2")
    ap.add_argument("--repeats", type=int, default=2)
    ap.add_argument("--out", default="docs/img/scaling")
    ap.add_argument(
        "--interleave-periods",
        type=int,
        default=1,
        help="periods of the largest bed timed in alternation with the smallest",
    )
    ap.add_argument("--no-interleave", action="store_true", help="skip the alternating measurement")
    a = ap.parse_args()
    out = Path(a.out)
    if out.with_suffix(".csv").exists():
        sys.exit(f"{out.with_suffix('.csv')} exists: pass another --out (finished results are never overwritten)")
    seeds = [int(s) for s in a.seeds.split(",")]
    threads = [int(t) for t in a.threads.split(",")]
    states: dict = {}
    recs = run_bench([f"tray-{n}" for n in seeds], threads, repeats=a.repeats, states=states)
    base = {r["threads"]: r["ns_per_particle_step"] for r in recs if r["seeds"] == min(seeds)}
    inter = {}
    if not a.no_interleave and len(set(seeds)) > 1:
        small, large = states[f"tray-{min(seeds)}"], states[f"tray-{max(seeds)}"]
        for th in sorted({r["threads"] for r in recs}):
            q = interleaved_ratio(small, large, th, periods=a.interleave_periods)
            inter[th] = q["ratio"]
            print(
                f"{max(seeds)} against {min(seeds)} seeds in alternation, {th} thread(s): "
                f"{q['large_ns_per_particle_step']:.1f} against {q['small_ns_per_particle_step']:.1f} ns per "
                f"particle-step, {q['ratio']:.2f}x ({a.interleave_periods} period(s) of the large bed)"
            )
    cols = [
        "seeds",
        "threads",
        "particle_steps_per_second",
        "best_particle_steps_per_second",
        "ns_per_particle_step",
        "vs_smallest",
        "vs_smallest_interleaved",
        "bytes_per_seed",
        "rebuilds",
        "neighbour_capacity",
    ]
    rows = []
    for r in recs:
        rows.append(
            {
                **{k: r[k] for k in cols if k in r},
                "vs_smallest": r["ns_per_particle_step"] / base[r["threads"]],
                "vs_smallest_interleaved": inter.get(r["threads"], "") if r["seeds"] == max(seeds) else "",
            }
        )
    out.parent.mkdir(parents=True, exist_ok=True)
    with open(out.with_suffix(".csv"), "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=cols)
        w.writeheader()
        w.writerows(rows)
    print(
        f"{'seeds':>7s} {'threads':>7s} {'particle-steps/s':>17s} {'ns/p-step':>10s} "
        f"{'vs ' + str(min(seeds)):>8s} {'alternating':>11s} {'bytes/seed':>10s}"
    )
    for r in rows:
        alt = r["vs_smallest_interleaved"]
        print(
            f"{r['seeds']:7d} {r['threads']:7d} {r['particle_steps_per_second']:17.3e} "
            f"{r['ns_per_particle_step']:10.1f} {r['vs_smallest']:8.2f} "
            f"{format(alt, '11.2f') if alt != '' else '':>11s} {r['bytes_per_seed']:10.0f}"
        )

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4))
    for th in threads:
        sel = [r for r in rows if r["threads"] == th]
        ax.plot(
            [r["seeds"] for r in sel],
            [r["particle_steps_per_second"] for r in sel],
            "o-",
            label=f"{th} thread{'s' if th > 1 else ''}",
        )
    ax.set_xscale("log")
    ax.set_xlabel("seeds N")
    ax.set_ylabel("particle-steps per second")
    ax.set_ylim(bottom=0)
    ax.set_title("vibroseed engine: tray-1k layer scaled to N seeds")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(out.with_suffix(".png"), dpi=120)
    print(f"wrote {out.with_suffix('.csv')} and {out.with_suffix('.png')}")


if __name__ == "__main__":
    main()
