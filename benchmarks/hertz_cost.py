"""What Hertz–Mindlin costs: the same bed under the linear law and under Hertz–Mindlin with
rolling resistance, timed in alternation (issue 23: at most 1.3x per particle-step).

    python benchmarks/hertz_cost.py [--cases tray-1k,tray-8k] [--threads 1,2] [--periods 2] [--chunks 10]
                                    [--contacts hertz_mindlin,hertz_mindlin_no_rolling]

Both beds are tray-N (``vibroseed.studies.bench``: the paper's seed size and mass on the periodic
patch, 10.5 Hz, 4 mm, 10 us); the Hertz–Mindlin one takes the rapeseed preset's material and
interactions and the spring-dashpot-slider rolling resistance (``CONTACTS["hertz_mindlin"]``),
so only the contact law differs (``--contacts hertz_mindlin_no_rolling``: the same law without
rolling resistance, which separates the cost of the law from that of the rolling). Each is
built, settled and vibrated for five periods; then ``vibroseed.studies.bench.interleaved_ratio``
times them in alternation (the linear bed one period after each chunk of the Hertz–Mindlin
bed's), so a slow spell of the machine lands on both. Printed: nanoseconds per particle-step
of each, the ratio, the contacts per seed.
"""

from __future__ import annotations

import argparse
import json

import numpy as np

from vibroseed.studies.bench import interleaved_ratio, warm_bed


def contacts_per_seed(state: dict) -> float:
    m = int(state["up_start"][-1])
    return 2.0 * float(np.count_nonzero(state["slot_on"][:m])) / len(state["pos"])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--cases", default="tray-1k,tray-8k")
    ap.add_argument("--threads", default="1,2")
    ap.add_argument("--periods", type=int, default=2)
    ap.add_argument("--chunks", type=int, default=10)
    ap.add_argument("--contacts", default="hertz_mindlin", help="the Hertz-Mindlin beds (bench.CONTACTS)")
    ap.add_argument("--json", default=None)
    a = ap.parse_args()
    rows = []
    for case in a.cases.split(","):
        lin = warm_bed(case, print, "linear")
        for contact in a.contacts.split(","):
            hm = warm_bed(case, print, contact)
            for th in (int(t) for t in a.threads.split(",")):
                r = interleaved_ratio(lin, hm, th, a.periods, a.chunks)
                r.update(
                    case=case,
                    contact=contact,
                    contacts_per_seed_linear=contacts_per_seed(lin[1]),
                    contacts_per_seed_hertz=contacts_per_seed(hm[1]),
                )
                rows.append(r)
                print(
                    f"{case} {th} thread(s): linear {r['small_ns_per_particle_step']:.1f} ns, {contact} "
                    f"{r['large_ns_per_particle_step']:.1f} ns per particle-step: ratio {r['ratio']:.3f} "
                    f"(contacts per seed {r['contacts_per_seed_linear']:.2f} and {r['contacts_per_seed_hertz']:.2f})",
                    flush=True,
                )
    if a.json:
        with open(a.json, "w") as fh:
            json.dump(rows, fh, indent=1)


if __name__ == "__main__":
    main()
