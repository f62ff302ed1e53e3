"""Engine throughput and its scaling with the number of seeds.

    python benchmarks/bench_engine.py [--cases tray-1k,tray-8k,tray-32k] [--threads 1,2]

Prints particle-steps per second for each bed and thread count (median
of the timed repeats, and the best; compile time and settling excluded) and the time per particle-step of each bed
relative to tray-1k: linear cost in N means a ratio near 1.
"""

import argparse
import json

from vibroseed.studies.bench import run_bench


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--cases", default="tray-1k,tray-8k,tray-32k")
    ap.add_argument("--threads", default="1,2")
    ap.add_argument("--steps", type=int, default=None)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args()
    recs = run_bench(a.cases.split(","), [int(t) for t in a.threads.split(",")], a.steps, repeats=a.repeats)
    base = {r["threads"]: r["ns_per_particle_step"] for r in recs if r["case"] == "tray-1k"}
    print(
        f"{'case':10s} {'seeds':>6s} {'threads':>7s} {'particle-steps/s':>17s} {'best':>10s} "
        f"{'ns/p-step':>10s} {'vs 1k':>6s}"
    )
    for r in recs:
        rel = r["ns_per_particle_step"] / base[r["threads"]] if r["threads"] in base else float("nan")
        print(
            f"{r['case']:10s} {r['seeds']:6d} {r['threads']:7d} {r['particle_steps_per_second']:17.3e} "
            f"{r['best_particle_steps_per_second']:10.3e} {r['ns_per_particle_step']:10.1f} {rel:6.2f}"
        )
    if a.json:
        print(json.dumps(recs, indent=2))


if __name__ == "__main__":
    main()
