"""Sweeps: many cases of one command on a dask.distributed cluster, resumable.

Orchestration order (written once, here):

1. expand the ``--vary`` specifications into a grid of cases (cartesian
   product, in the order given; ``seeds`` > 1 adds ``run.random_seed``
   1..seeds as the innermost axis) and validate every case's scenario and
   its cost before anything runs, so a typo fails at once, not after an hour;
   a folder that holds another sweep is refused (its results are never replaced);
2. give each case a folder named by its index and a hash of its overrides;
   a folder whose ``summary.json`` says ``complete`` is finished and skipped
   (this is what makes a sweep resumable);
3. submit the remaining cases to the Dask cluster (a local one of
   ``workers`` processes with ``threads_per_case`` numba threads each, or
   the scheduler at ``scheduler``); each case writes its own outputs in its
   folder on the worker (the folder must be on a shared file system for a
   remote cluster);
4. as each case finishes, record it: its folder holds the result or an
   ``error.txt``; ``results.csv`` is rewritten atomically from all case
   folders, one row per case with the varied values and the summary metrics;
5. Ctrl-C cancels the cases still running; every finished case is on disk.
"""

from __future__ import annotations

import csv
import hashlib
import itertools
import json
import math
import os
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from vibroseed.io.files import write_rows
from vibroseed.runs.budget import Limits
from vibroseed.scenario import ScenarioError, load_scenario, parse_override
from vibroseed.studies.run_registry import check_backend, check_case, run_case

#: Commands a sweep can run (``meter`` joins when it exists).
COMMANDS = ("simulate", "meter")  # of run_registry.RUNS: the commands whose results a sweep plots

#: Scalar summary metrics copied into results.csv (when present).
SUMMARY_COLUMNS = (
    "status",
    "kv",
    "n_seeds",
    "h_s",
    "G0",
    "H0",
    "transient_periods",
    "periodic_state_reached",
    "regime",
    "bed_flights",
    "bed_takeoff_phase_deg",
    "bed_takeoff_phase_sd_deg",
    "bed_landing_phase_deg",
    "bed_landing_phase_sd_deg",
    "bed_takeoff_velocity",
    "bed_flight_fraction",
    "temperature_ratio",
    "subharmonic_ratio_G",
    "inelastic_takeoff_phase_deg",
    "inelastic_takeoff_velocity",
    "tray_amplitude",
    "mass_ratio",
    "holes_scored",
    "pass_index",
    "multiple_index",
    "miss_index",
    "wall_time_s",
    "particle_steps_per_second",
)
HARMONIC_LABELS = ("f/2", "f", "2f", "3f")


class SweepError(ValueError):
    """A bad sweep specification; the message names the option, the value and what is allowed."""


@dataclass(frozen=True)
class Case:
    index: int
    values: dict[str, Any]  # varied key -> value

    @property
    def overrides(self) -> list[str]:
        return [f"{k}={_toml_value(v)}" for k, v in self.values.items()]

    base: str = ""  # fingerprint of the base scenario and overrides the case applies to

    @property
    def name(self) -> str:
        """Folder name: the varied values, readable, and a hash of everything that defines the
        case (so a grown grid or a new base scenario never reuses a folder that is not its own)."""
        digest = hashlib.sha1("\n".join([self.base, *self.overrides]).encode()).hexdigest()[:10]
        slug = "_".join(f"{k.split('.')[-1]}-{_toml_value(v)}" for k, v in self.values.items())
        slug = "".join(ch if ch.isalnum() or ch in "-._" else "" for ch in slug)[:80]
        return f"{slug}_{digest}" if slug else f"case_{digest}"


def _toml_value(v: Any) -> str:
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, bool):
        return "true" if v else "false"
    return repr(v)


def parse_vary(text: str) -> tuple[str, list[Any]]:
    """``KEY=START:STOP:STEP`` (STOP included when on the grid) or ``KEY=a,b,c`` -> (key, values)."""
    if "=" not in text:
        raise SweepError(f"--vary {text!r}: expected KEY=START:STOP:STEP or KEY=a,b,c")
    key, raw = (x.strip() for x in text.split("=", 1))
    if len(key.split(".")) < 2:
        raise SweepError(f"--vary {text!r}: key {key!r} must be section.key (e.g. vibration.frequency)")
    if ":" in raw:
        parts = raw.split(":")
        try:
            a, b, c = (float(p) for p in parts)
        except ValueError:
            raise SweepError(f"--vary {text!r}: START:STOP:STEP must be three numbers") from None
        if not c > 0 or b < a:
            raise SweepError(f"--vary {text!r}: need STEP > 0 and STOP >= START")
        n = int(math.floor((b - a) / c + 1e-9)) + 1
        values = [round(a + k * c, 12) for k in range(n)]
        if all(float(v).is_integer() for v in (a, b, c)) and all("." not in p and "e" not in p.lower() for p in parts):
            values = [int(v) for v in values]
        return key, values
    values = [parse_override(f"{key}={item.strip()}")[1] for item in raw.split(",") if item.strip()]
    if not values:
        raise SweepError(f"--vary {text!r}: no values")
    return key, values


def expand(varies: list[str], seeds: int = 1, base: str = "") -> list[Case]:
    """The grid of cases: cartesian product of the ``--vary`` axes (first varies slowest)."""
    axes = [parse_vary(v) for v in varies]
    keys = [k for k, _ in axes]
    if len(set(keys)) != len(keys):
        raise SweepError(f"--vary: a key is given twice ({keys})")
    if seeds < 1:
        raise SweepError(f"--seeds {seeds}: must be >= 1")
    if seeds > 1:
        if "run.random_seed" in keys:
            raise SweepError("--seeds and --vary run.random_seed=...: give one of them")
        axes.append(("run.random_seed", list(range(1, seeds + 1))))
    keys = [k for k, _ in axes]
    return [Case(i, dict(zip(keys, combo)), base) for i, combo in enumerate(itertools.product(*(v for _, v in axes)))]


def base_fingerprint(command: str, scenario_path: str | None, base_overrides: list[str]) -> str:
    """What every case shares: the command, the scenario file's content and the fixed overrides."""
    text = Path(scenario_path).read_text() if scenario_path else ""
    return "\n".join([command, text, *base_overrides])


def case_finished(folder: Path) -> bool:
    f = folder / "summary.json"
    if not f.is_file():
        return False
    try:
        return json.loads(f.read_text()).get("status") == "complete"
    except (OSError, json.JSONDecodeError):
        return False


def case_row(case: Case, folder: Path) -> dict:
    """One results.csv row from a case folder: varied values, then summary metrics or the error."""
    row: dict[str, Any] = {"index": case.index, "case": case.name, **case.values}
    summary: dict = {}
    f = folder / "summary.json"
    if f.is_file():
        try:
            summary = json.loads(f.read_text())
        except (OSError, json.JSONDecodeError):
            summary = {"status": "unreadable"}
    err = folder / "error.txt"
    if err.is_file() and summary.get("status") != "complete":
        summary = {"status": "failed", "error": err.read_text().splitlines()[0]}
    if not summary:
        summary = {"status": "pending"}
    for k in SUMMARY_COLUMNS:
        row[k] = summary.get(k)
    for name in ("pass_index", "multiple_index", "miss_index"):
        ci = summary.get(f"{name}_ci95")
        if ci:
            row[f"{name}_lo"], row[f"{name}_hi"] = ci
    for sig in ("G", "H"):
        harm = {h["label"]: h["amplitude"] for h in (summary.get(f"{sig}_harmonics") or [])}
        for lab in HARMONIC_LABELS:
            row[f"{sig}_{lab}"] = harm.get(lab)
    row["error"] = summary.get("error", "")
    return row


def write_results(out: Path, cases: list[Case]) -> Path:
    """Rewrite ``results.csv`` (atomically) from every case folder."""
    # every column any case has, in order
    return write_rows(out / "results.csv", [case_row(c, out / c.name) for c in cases])


def _check_same_sweep(out: Path, spec: dict) -> None:
    """Refuse ``out`` if it holds another sweep (its ``sweep.json`` names another command, grid,
    scenario or fixed overrides), naming what differs: its results are never replaced."""
    f = out / "sweep.json"
    if not f.is_file():
        return
    try:
        old = json.loads(f.read_text())
    except (OSError, json.JSONDecodeError) as err:
        raise SweepError(f"--out {out}: its sweep.json cannot be read ({err}); give another --out") from None
    labels = {"command": "--command", "vary": "--vary", "seeds": "--seeds", "scenario": "SCENARIO", "set": "--set"}
    differ = [f"{labels[k]} {old.get(k)!r} there, {spec[k]!r} now" for k in labels if old.get(k) != spec[k]]
    if differ:
        raise SweepError(
            f"--out {out} holds another sweep ({'; '.join(differ)}); give another --out (a sweep's results "
            "are never replaced), or run the same command to resume it"
        )


@dataclass
class SweepReport:
    cases: list[Case]
    ran: int = 0
    skipped: int = 0
    failed: list[str] = field(default_factory=list)
    interrupted: bool = False
    results: Path | None = None


Progress = Callable[[int, int, int, float | None], None]  # done, running, left, eta [s]


def default_layout(n_cases: int, cores: int | None = None) -> tuple[int, int]:
    """(workers, numba threads per case): one single-threaded case per core while there
    are at least as many cases as cores (cases are independent, so this scales best),
    otherwise the cores shared out among the cases."""
    cores = cores or os.cpu_count() or 1
    if n_cases >= cores:
        return cores, 1
    workers = max(1, n_cases)
    return workers, max(1, cores // workers)


def run_sweep(
    command: str,
    varies: list[str],
    out: str | Path,
    scenario_path: str | None = None,
    base_overrides: list[str] | None = None,
    seeds: int = 1,
    scheduler: str | None = None,
    workers: int | None = None,
    threads_per_case: int | None = None,
    progress: Progress | None = None,
    limits: Limits | None = None,
    backend: str = "numba",
    device: str = "cpu",
) -> SweepReport:
    """Run the sweep described above; returns what ran, what was skipped and what failed.
    ``limits``: what each case may cost (:mod:`vibroseed.runs.budget`), checked for every case
    before any runs; ``backend``, ``device``: what makes each case's steps (one case after
    another on the device: batches of cases are still to come)."""
    if command not in COMMANDS:
        raise SweepError(f"command {command!r}: allowed {', '.join(COMMANDS)}")
    try:
        check_backend(command, backend)
    except ValueError as err:
        raise SweepError(str(err)) from None
    base = list(base_overrides or [])
    if scenario_path is not None and not Path(scenario_path).is_file():
        raise SweepError(f"scenario file {str(scenario_path)!r} does not exist")
    cases = expand(varies, seeds, base_fingerprint(command, scenario_path, base))
    for c in cases:  # validate every case before running any
        try:
            s = load_scenario(scenario_path, [*base, *c.overrides])
        except ScenarioError as err:
            raise SweepError(f"case {c.index} ({', '.join(c.overrides)}): {err}") from None
        try:
            check_case(command, s, limits)
        except ScenarioError as err:
            raise SweepError(f"case {c.index} ({', '.join(c.overrides)}): {err}") from None
    out = Path(out)
    spec = {
        "command": command,
        "vary": varies,
        "seeds": seeds,
        "scenario": scenario_path,
        "set": base,
        "cases": [{"case": c.name, **c.values} for c in cases],
    }
    _check_same_sweep(out, spec)
    out.mkdir(parents=True, exist_ok=True)
    (out / "sweep.json").write_text(json.dumps(spec, indent=2) + "\n")
    report = SweepReport(cases)
    todo = [c for c in cases if not case_finished(out / c.name)]
    report.skipped = len(cases) - len(todo)
    report.results = write_results(out, cases)
    if not todo:
        return report

    from distributed import as_completed

    from vibroseed.studies.cluster import ClusterError, open_cluster

    w_default, t_default = default_layout(len(todo))
    n_workers = workers or w_default
    if threads_per_case is not None:
        threads = threads_per_case
    elif scheduler is not None:
        threads = 1  # a remote cluster: one case per worker thread slot, single-threaded
    else:
        threads = t_default if workers is None else max(1, (os.cpu_count() or 1) // n_workers)
    try:
        client, cluster = open_cluster(scheduler, n_workers)
    except ClusterError as err:
        raise SweepError(str(err)) from None
    futures = {}
    started = time.perf_counter()
    try:
        for c in todo:
            fut = client.submit(
                run_case,
                command,
                scenario_path,
                base,
                c.overrides,
                str(out / c.name),
                threads,
                limits,
                backend,
                device,
                key=f"{c.name}-{os.getpid()}",
                pure=False,
            )
            futures[fut] = c
        done = 0
        slots = n_workers if scheduler is None else max(1, len(client.scheduler_info().get("workers", {})))
        if progress is not None:
            progress(0, min(slots, len(todo)), len(todo), None)
        for fut in as_completed(futures):
            c = futures[fut]
            summary = fut.result()
            done += 1
            report.ran += 1
            if summary.get("status") != "complete":
                report.failed.append(f"{c.name}: {summary.get('error', summary.get('status'))}")
            report.results = write_results(out, cases)
            if progress is not None:
                left = len(todo) - done
                eta = (time.perf_counter() - started) / done * left if done else None
                progress(done, min(slots, left), left, eta)
    except KeyboardInterrupt:
        report.interrupted = True
        client.cancel(list(futures))
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
    report.results = write_results(out, cases)
    return report


#: Metrics plotted by :func:`plot_results`, with their axis labels and scale factors,
#: and the closed-form reference drawn beside them (column of results.csv).
PLOTTED = {
    "G0": ("G0 [mm]", 1e3, None),
    "H0": ("H0", 1.0, None),
    "G_f": ("G amplitude at f [mm]", 1e3, None),
    "H_f": ("H amplitude at f", 1.0, None),
    "transient_periods": ("periods to the periodic state", 1.0, None),
    "bed_takeoff_phase_deg": ("bed takeoff phase [deg]", 1.0, "inelastic_takeoff_phase_deg"),
    "bed_landing_phase_deg": ("bed landing phase [deg]", 1.0, None),
    "bed_takeoff_velocity": ("bed takeoff velocity [m/s]", 1.0, "inelastic_takeoff_velocity"),
    "pass_index": ("pass index", 1.0, None),
    "multiple_index": ("multiple index", 1.0, None),
    "miss_index": ("miss index", 1.0, None),
}
REGIME_MARKERS = {"resting": "s", "bouncing": "o", "boiling": "^", "period-doubled": "D"}


def _num(x):
    try:
        return float(x)
    except (TypeError, ValueError):
        return math.nan


def plot_results(out: str | Path, metrics=tuple(PLOTTED)) -> list[Path]:
    """Each metric against the first varied key, and against Kv when Kv varies: random seeds
    pooled (mean and standard deviation as error bars), one line per value of a second
    varied key, the bed regime as the marker, and the closed-form reference where one exists
    (the completely inelastic bed for the takeoff). Metering indices of a single run per
    point carry their 95 % Wilson interval (half its width) instead."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np
    from matplotlib.lines import Line2D

    out = Path(out)
    spec = json.loads((out / "sweep.json").read_text())
    with open(out / "results.csv") as fh:
        rows = [r for r in csv.DictReader(fh) if r["status"] == "complete"]
    keys = [k for k in (parse_vary(v)[0] for v in spec["vary"]) if k != "run.random_seed"]
    if not rows or not keys:
        return []
    line_key = keys[1] if len(keys) > 1 else None
    x_keys = [keys[0]] + (["kv"] if keys[0] != "kv" and len({r["kv"] for r in rows}) > 1 else [])
    n_seeds = spec.get("seeds", 1)
    files = []
    for x_key in x_keys:
        for metric in metrics:
            if metric not in rows[0] or all(_num(r[metric]) != _num(r[metric]) for r in rows):
                continue
            label, scale, ref = PLOTTED.get(metric, (metric, 1.0, None))
            fig, ax = plt.subplots(figsize=(6.5, 4.2))
            groups = sorted({r[line_key] for r in rows}) if line_key else [None]
            for gi, g in enumerate(groups):
                sel = [r for r in rows if line_key is None or r[line_key] == g]
                by_point: dict[str, list] = {}
                for r in sel:  # pool the random seeds of one point
                    by_point.setdefault(r[keys[0]], []).append(r)
                pts = []
                for group in by_point.values():
                    xs = [_num(r[x_key]) for r in group]
                    ys = [_num(r[metric]) * scale for r in group]
                    ys = [y for y in ys if y == y]
                    regimes = [r.get("regime") or "" for r in group]
                    refv = [_num(r[ref]) * scale for r in group] if ref else []
                    y = np.mean(ys) if ys else np.nan
                    spread = np.std(ys, ddof=1) if len(ys) > 1 else 0.0
                    below = above = spread
                    if f"{metric}_lo" in group[0] and len(ys) == 1:  # one run: its binomial interval
                        lo, hi = _num(group[0][f"{metric}_lo"]) * scale, _num(group[0][f"{metric}_hi"]) * scale
                        below, above = max(0.0, y - lo), max(0.0, hi - y)  # Wilson: not symmetric
                    pts.append(
                        (
                            float(np.mean(xs)),
                            y,
                            below,
                            above,
                            max(set(regimes), key=regimes.count),
                            np.nanmean(refv) if any(v == v for v in refv) else np.nan,
                        )
                    )
                pts.sort()
                col = f"C{gi % 10}"
                xs, ys, below, above = (np.array([p[i] for p in pts]) for i in range(4))
                ax.errorbar(
                    xs,
                    ys,
                    yerr=np.vstack([below, above]),
                    fmt="-",
                    color=col,
                    capsize=3,
                    lw=1,
                    label=f"{line_key} = {g}" if line_key else None,
                )
                for x, y, _, _, reg, _ in pts:
                    ax.plot(x, y, REGIME_MARKERS.get(reg, "x"), color=col, ms=5)
                if ref:
                    ax.plot(
                        xs,
                        [p[5] for p in pts],
                        ":",
                        color="k",
                        lw=1,
                        label="completely inelastic bed" if gi == 0 else None,
                    )
            handles, _ = ax.get_legend_handles_labels()
            handles += [
                Line2D([], [], marker=m, ls="", color="gray", label=reg)
                for reg, m in REGIME_MARKERS.items()
                if any((r.get("regime") or "") == reg for r in rows)
            ]
            ax.legend(handles=handles, fontsize=7)
            ax.set_xlabel("vibration intensity Kv" if x_key == "kv" else x_key)
            ax.set_ylabel(label)
            ax.set_title(
                f"{metric} against {x_key}" + (f" (mean ± sd of {n_seeds} random seeds)" if n_seeds > 1 else ""),
                fontsize=9,
            )
            ax.grid(alpha=0.3)
            fig.tight_layout()
            path = out / f"{metric}_vs_{x_key.split('.')[-1]}.png"
            fig.savefig(path, dpi=110)
            plt.close(fig)
            files.append(path)
    files += plot_transients(out, rows)
    return files


def plot_transients(out: Path, rows: list[dict], periods: int = 12) -> list[Path]:
    """G(t) and H(t) over the first ``periods`` vibration periods of every case (random
    seed 1 only): the transient from rest of the paper's Figs. 7–8."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    sel = [r for r in rows if str(r.get("run.random_seed", "1")) in ("1", "")]
    if not sel:
        return []
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    for i, r in enumerate(sel[:12]):
        series = out / r["case"] / "series.csv"
        summary = out / r["case"] / "summary.json"
        if not series.is_file() or not summary.is_file():
            continue
        f = json.loads(summary.read_text())["frequency"]
        data = np.genfromtxt(series, delimiter=",", names=True)
        keep = data["t"] * f <= periods
        lab = ", ".join(f"{k.split('.')[-1]}={r[k]}" for k in r if "." in k and k != "run.random_seed")
        a1.plot(data["t"][keep] * f, data["G"][keep] * 1e3, lw=0.8, color=f"C{i % 10}", label=lab)
        a2.plot(data["t"][keep] * f, data["H"][keep], lw=0.8, color=f"C{i % 10}")
    a1.set_ylabel("G [mm]")
    a2.set_ylabel("H")
    a2.set_xlabel("time [vibration periods]")
    a1.set_title("transient from rest (paper Figs. 7–8)", fontsize=9)
    if a1.get_legend_handles_labels()[1]:
        a1.legend(fontsize=6, ncol=2)
    for ax in (a1, a2):
        ax.grid(alpha=0.3)
    fig.tight_layout()
    path = out / "transients.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return [path]
