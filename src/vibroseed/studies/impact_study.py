"""Single-seed studies (paper Figs. 3–6): closed form and event-driven map side by side.

:func:`impact_table` sweeps Kv (by frequency at a fixed amplitude, or by
amplitude at a fixed frequency) for each restitution and mass ratio;
:func:`threshold_tables` gives the Kv needed for period-1 motion and the
period-doubling limit against e and mu; :func:`bifurcation` collects impact
phases over many impacts against Kv. The DEM column runs the same seed in
the engine (:mod:`vibroseed.runs.single_seed`) at the scenario's step; its
thresholds are found by bisection on whether the seed keeps bouncing once
per period, the same criterion applied to the event-driven map.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from vibroseed.io.files import write_rows
from vibroseed.physics import impact_oscillator as I


def kv_to_operating_point(
    kv: float, amplitude: float | None, frequency: float | None, gravity: float = I.GRAVITY
) -> tuple[float, float]:
    """(frequency [Hz], amplitude [m]) giving Kv, with one of the two held fixed."""
    if (amplitude is None) == (frequency is None):
        raise ValueError("fix exactly one of amplitude and frequency")
    if amplitude is not None:
        return math.sqrt(kv * gravity / amplitude) / (2 * math.pi), amplitude
    return frequency, kv * gravity / (2 * math.pi * frequency) ** 2


def _theory_row(kv, f, e, mu):
    if I.threshold_kv(e, mu) <= kv < I.flip_kv(e, mu):
        return I.takeoff_velocity(f), math.degrees(I.impact_phase(kv, e, mu)), "1"
    if kv < I.threshold_kv(e, mu):
        return math.nan, math.nan, "none"
    return math.nan, math.nan, "unstable"


def impact_table(
    kvs,
    restitutions,
    mass_ratios,
    amplitude=None,
    frequency=None,
    methods=("theory", "event"),
    scenario=None,
    dem_periods: int = 60,
    progress=None,
) -> list[dict]:
    """One row per (Kv, e, mu): operating point and, per method, takeoff velocity,
    impact phase and orbit label (DEM: medians of the last impacts and their spread)."""
    from vibroseed.scenario import Scenario

    s = scenario if scenario is not None else Scenario()
    rows = []
    total = len(restitutions) * len(mass_ratios) * len(kvs)
    for e in restitutions:
        for mu in mass_ratios:
            for kv in kvs:
                if progress is not None:
                    progress(len(rows) / total, f"Kv {kv:.3g}, e {e:g}, mu {mu:g}")
                f, a = kv_to_operating_point(kv, amplitude, frequency)
                row = {"kv": kv, "frequency": f, "amplitude": a, "restitution": e, "mass_ratio": mu}
                if "theory" in methods:
                    v, ph, lab = _theory_row(kv, f, e, mu)
                    row.update(v_after_theory=v, phase_theory_deg=ph, period_theory=lab)
                if "event" in methods:
                    lab, v, ph, _ = I.event_orbit(kv, f, e, mu)
                    row.update(v_after_event=v, phase_event_deg=ph, period_event=lab)
                if "dem" in methods:
                    from vibroseed.runs.single_seed import dem_orbit

                    o = dem_orbit(s, kv, f, e, mu, periods=dem_periods)
                    row.update(
                        v_after_dem=o.v_after,
                        phase_dem_deg=o.phase_deg,
                        period_dem=o.label,
                        v_after_dem_spread=o.v_spread,
                        phase_dem_spread_deg=o.phase_spread_deg,
                        timestep_dem=s.run.timestep,
                    )
                rows.append(row)
    return rows


def keeps_bouncing(impact_times, frequency: float, keep: int = 8) -> bool:
    """Whether the last ``keep`` impacts come about once per period or slower (not
    chattering or stuck): the criterion for 'periodic collision' in the thresholds."""
    t = np.asarray(impact_times)
    if len(t) < keep + 1 or not np.all(np.isfinite(t[-keep - 1 :])):
        return False
    return bool(np.min(np.diff(t[-keep - 1 :])) * frequency > 0.75)


def _bounces(method: str, kv: float, frequency: float, e: float, mu: float, s, dem_periods: int) -> bool:
    if method == "event":
        _, _, _, tail = I.event_orbit(kv, frequency, e, mu)
        return keeps_bouncing(tail.t, frequency) and not np.any(tail.stuck)
    from vibroseed.engine.events import EV_START
    from vibroseed.runs.single_seed import dem_orbit

    o = dem_orbit(s, kv, frequency, e, mu, periods=dem_periods)
    return o.label != "sticking" and keeps_bouncing(o.impacts[:, EV_START] * s.run.timestep, frequency)


def threshold_by_simulation(
    method: str,
    e: float,
    mu: float = 0.0,
    frequency: float = 10.5,
    scenario=None,
    iterations: int = 7,
    dem_periods: int = 40,
) -> float:
    """The Kv above which the seed keeps bouncing once per period, by bisection between
    0.6 times the closed-form threshold and the lesser of 1.4 times it and the midpoint to
    the period-doubling limit (resolution below 0.8 x 2^-iterations of the threshold);
    NaN when the bracket does not hold."""
    from vibroseed.scenario import Scenario

    s = scenario if scenario is not None else Scenario()
    th = I.threshold_kv(e, mu)
    lo, hi = 0.6 * th, min(1.4 * th, 0.5 * (th + I.flip_kv(e, mu)))
    if _bounces(method, lo, frequency, e, mu, s, dem_periods) or not _bounces(
        method, hi, frequency, e, mu, s, dem_periods
    ):
        return math.nan
    for _ in range(iterations):
        mid = 0.5 * (lo + hi)
        if _bounces(method, mid, frequency, e, mu, s, dem_periods):
            hi = mid
        else:
            lo = mid
    return 0.5 * (lo + hi)


def threshold_tables(
    restitutions=None,
    mass_ratios=None,
    e_for_mu: float = 0.5,
    methods=("theory",),
    frequency: float = 10.5,
    scenario=None,
    progress=None,
):
    """Kv for period-1 motion (existence) and its period-doubling limit, against e (mu = 0)
    and against mu (at ``e_for_mu``); with ``event``/``dem`` in ``methods`` also the
    threshold found by simulation (:func:`threshold_by_simulation`). The DEM uses a
    coarser default grid (each threshold is about ten DEM runs)."""
    dem = "dem" in methods
    if restitutions is None:
        restitutions = np.linspace(0.2, 0.8, 5) if dem else np.linspace(0.05, 0.95, 19)
    if mass_ratios is None:
        mass_ratios = np.linspace(0.0, 0.4, 5) if dem else np.linspace(0.0, 0.5, 11)
    sims = [m for m in ("event", "dem") if m in methods]
    jobs = len(restitutions) + len(mass_ratios)

    def row(e, mu, k):
        if progress is not None:
            progress(k / jobs, f"thresholds: e {e:g}, mu {mu:g}")
        out = {"kv_threshold": I.threshold_kv(e, mu), "kv_flip": I.flip_kv(e, mu)}
        for m in sims:
            out[f"kv_threshold_{m}"] = threshold_by_simulation(m, e, mu, frequency, scenario)
        return out

    by_e = [{"restitution": float(e), **row(float(e), 0.0, k)} for k, e in enumerate(restitutions)]
    by_mu = [
        {"mass_ratio": float(m), "restitution": e_for_mu, **row(e_for_mu, float(m), len(by_e) + k)}
        for k, m in enumerate(mass_ratios)
    ]
    return by_e, by_mu


def bifurcation(kvs, restitution, frequency, mass_ratio=0.0, keep=60):
    """(Kv, impact phase [deg]) pairs: the last ``keep`` impacts of the event map at each Kv."""
    out = []
    for kv in kvs:
        _, _, _, tail = I.event_orbit(kv, frequency, restitution, mass_ratio, keep=keep)
        ph = tail.phase[np.isfinite(tail.t) & ~tail.stuck]
        out += [(kv, float(np.degrees(p))) for p in ph]
    return np.array(out).reshape(-1, 2)


def run_impact_study(
    out: Path,
    kvs,
    restitutions,
    mass_ratios,
    amplitude=None,
    frequency=None,
    methods=("theory", "event"),
    scenario=None,
    dem_periods: int = 60,
    sim_thresholds: bool = True,
    bifurcation_points: int = 150,
    progress=None,
) -> list[Path]:
    """The whole single-seed study into ``out``: ``impact.csv``, the two threshold tables,
    ``bifurcation.csv`` (event map, when ``bifurcation_points`` > 0) and the figures.

    ``amplitude`` or ``frequency`` is held fixed (neither: the scenario's amplitude); the
    thresholds are found at the fixed (or the scenario's) frequency and at the first
    restitution and mass ratio. Returns the figure files."""
    from vibroseed.scenario import Scenario

    s = scenario if scenario is not None else Scenario()
    if amplitude is None and frequency is None:
        amplitude = s.vibration.amplitude
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    rows = impact_table(
        kvs,
        restitutions,
        mass_ratios,
        amplitude,
        frequency,
        methods,
        scenario=s,
        dem_periods=dem_periods,
        progress=progress,
    )
    write_rows(out / "impact.csv", rows)
    f_fixed = frequency if frequency is not None else s.vibration.frequency
    by_e, by_mu = threshold_tables(
        e_for_mu=restitutions[0],
        methods=methods if sim_thresholds else ("theory",),
        frequency=f_fixed,
        scenario=s,
        progress=progress,
    )
    write_rows(out / "threshold_vs_restitution.csv", by_e)
    write_rows(out / "threshold_vs_mass_ratio.csv", by_mu)
    bif = np.empty((0, 2))
    if bifurcation_points > 0 and "event" in methods:
        grid = np.linspace(min(kvs), max(kvs), bifurcation_points)
        bif = bifurcation(grid, restitutions[0], f_fixed, mass_ratios[0])
        write_rows(out / "bifurcation.csv", [{"kv": a, "phase_deg": b} for a, b in bif])
    return plot_impact(rows, by_e, by_mu, bif, out)


def plot_impact(rows, by_e, by_mu, bif, out: Path) -> list[Path]:
    """Figures mirroring the paper's Figs. 3–6, and the bifurcation diagram."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    files = []
    groups = sorted({(r["restitution"], r["mass_ratio"]) for r in rows})
    for key, ylabel, name in (
        ("v_after", "takeoff velocity after impact [m/s]", "fig3_velocity_vs_kv.png"),
        ("phase", "impact phase [deg]", "fig4_phase_vs_kv.png"),
    ):
        fig, ax = plt.subplots(figsize=(7, 4.5))
        for i, (e, mu) in enumerate(groups):
            sel = [r for r in rows if r["restitution"] == e and r["mass_ratio"] == mu]
            kv = [r["kv"] for r in sel]
            col = f"C{i % 10}"
            if f"{key}_theory" in sel[0] or f"{key}_theory_deg" in sel[0]:
                k = f"{key}_theory" if key == "v_after" else "phase_theory_deg"
                ax.plot(kv, [r[k] for r in sel], "-", color=col, label=f"theory e={e:g} mu={mu:g}")
            if "period_event" in sel[0]:
                k = "v_after_event" if key == "v_after" else "phase_event_deg"
                ax.plot(
                    kv,
                    [r[k] if r["period_event"] == "1" else np.nan for r in sel],
                    "o",
                    ms=3,
                    color=col,
                    label=f"event map (period 1) e={e:g} mu={mu:g}",
                )
            if "period_dem" in sel[0]:
                k = "v_after_dem" if key == "v_after" else "phase_dem_deg"
                ks = "v_after_dem_spread" if key == "v_after" else "phase_dem_spread_deg"
                bouncing = [r["period_dem"] not in ("sticking", "chaotic") or r[ks] < 0.1 * abs(r[k] or 1) for r in sel]
                ax.errorbar(
                    [x for x, b in zip(kv, bouncing) if b],
                    [r[k] for r, b in zip(sel, bouncing) if b],
                    yerr=[r[ks] for r, b in zip(sel, bouncing) if b],
                    fmt="x",
                    ms=4,
                    color=col,
                    elinewidth=0.6,
                    label=f"DEM (median, spread) e={e:g} mu={mu:g}",
                )
        ax.set_xlabel("vibration intensity Kv")
        ax.set_ylabel(ylabel)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
        fig.tight_layout()
        fig.savefig(out / name, dpi=110)
        plt.close(fig)
        files.append(out / name)
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(10, 4))
    a1.plot([r["restitution"] for r in by_e], [r["kv_threshold"] for r in by_e], "-", label="period 1 exists")
    a1.plot([r["restitution"] for r in by_e], [r["kv_flip"] for r in by_e], "--", label="period doubling")
    a1.set_xlabel("coefficient of restitution e")
    a1.set_ylabel("Kv")
    a1.set_title("Fig. 5: Kv for periodic collision vs e (mu = 0)")
    a2.plot([r["mass_ratio"] for r in by_mu], [r["kv_threshold"] for r in by_mu], "-", label="period 1 exists")
    a2.plot([r["mass_ratio"] for r in by_mu], [r["kv_flip"] for r in by_mu], "--", label="period doubling")
    for m, mark in (("event", "o"), ("dem", "x")):
        key = f"kv_threshold_{m}"
        if key in by_e[0]:
            a1.plot([r["restitution"] for r in by_e], [r[key] for r in by_e], mark, label=f"{m}: keeps bouncing")
            a2.plot([r["mass_ratio"] for r in by_mu], [r[key] for r in by_mu], mark, label=f"{m}: keeps bouncing")
    a2.set_xlabel("mass ratio mu = m/M")
    a2.set_title(f"Fig. 6: vs mu (e = {by_mu[0]['restitution']:g})")
    for ax in (a1, a2):
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "fig5_6_thresholds.png", dpi=110)
    plt.close(fig)
    files.append(out / "fig5_6_thresholds.png")
    if len(bif):
        fig, ax = plt.subplots(figsize=(8, 5))
        ax.plot(bif[:, 0], bif[:, 1], ",", color="k")
        ax.set_xlabel("vibration intensity Kv")
        ax.set_ylabel("impact phase [deg]")
        ax.set_title("bifurcation diagram (event-driven map)")
        fig.tight_layout()
        fig.savefig(out / "bifurcation.png", dpi=130)
        plt.close(fig)
        files.append(out / "bifurcation.png")
    return files
