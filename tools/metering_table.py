"""The metering indices of a sweep, by point and air model, with 95 % Wilson intervals.

    python tools/metering_table.py SWEEP_OUT [--by suction.air_model] [--figure FILE.png]

Reads ``SWEEP_OUT/results.csv`` (a ``vibroseed sweep --command meter`` run), groups its rows by
the swept key that is not ``--by`` and prints one markdown row per point: for each value of
``--by``, the pass index with its interval, then the multiple and miss indices. ``--figure``
draws the pass and multiple indices against the point with their intervals.
"""

from __future__ import annotations

import argparse
import csv
import json
from pathlib import Path

from vibroseed.physics.statistics import wilson_interval


def read(out: Path, by: str):
    rows = [r for r in csv.DictReader(open(out / "results.csv")) if r["status"] == "complete"]
    varied = [v.split("=", 1)[0] for v in json.loads((out / "sweep.json").read_text())["vary"]]
    varied = [k for k in varied if k != by]
    if len(varied) != 1:
        raise SystemExit(f"{out}: expected one swept key besides {by}, found {varied}")
    key = varied[0]
    table: dict = {}
    for r in rows:
        n = int(r["holes_scored"])
        cell = {}
        for index in ("pass_index", "multiple_index", "miss_index"):
            k = round(float(r[index]) * n)
            cell[index] = (k / n, *wilson_interval(k, n))
        cell["holes"] = n
        table.setdefault(float(r[key]), {})[r[by]] = cell
    return key, table


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("out", type=Path)
    ap.add_argument("--by", default="suction.air_model")
    ap.add_argument("--figure", type=Path, default=None)
    args = ap.parse_args(argv)
    key, table = read(args.out, args.by)
    models = sorted({m for point in table.values() for m in point}, key=["law", "law_fitted", "cfd_field"].index)
    print(f"| {key} | " + " | ".join(f"pass, {m}" for m in models) + " | multiple (" + ", ".join(models) + ") |")
    print("|---" * (len(models) + 2) + "|")
    for x in sorted(table):
        cells = table[x]
        passes = [
            f"{c['pass_index'][0]:.2f} ({c['pass_index'][1]:.2f}-{c['pass_index'][2]:.2f})"
            for c in (cells[m] for m in models)
        ]
        multiples = [f"{cells[m]['multiple_index'][0]:.2f}" for m in models]
        print(f"| {x:g} | " + " | ".join(passes) + " | " + " / ".join(multiples) + " |")
    holes = sorted({c["holes"] for point in table.values() for c in point.values()})
    print(f"holes per point: {holes}")
    if args.figure is not None:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, axes = plt.subplots(1, 2, figsize=(9, 3.4), constrained_layout=True)
        for k, m in enumerate(models):
            xs = sorted(table)
            for ax, index in zip(axes, ("pass_index", "multiple_index")):
                v = [table[x][m][index] for x in xs]
                shift = [x + 0.08 * (k - 1) for x in xs]
                ax.errorbar(shift, [c[0] for c in v], yerr=[[c[0] - c[1] for c in v], [c[2] - c[0] for c in v]],
                            marker="o", capsize=3, label=m)  # fmt: skip
        for ax, name in zip(axes, ("pass index", "multiple index")):
            ax.set_xlabel(key)
            ax.set_ylabel(name)
            ax.set_ylim(0, 1)
        axes[0].legend(title=args.by)
        fig.savefig(args.figure, dpi=120)
        print(f"wrote {args.figure}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
