"""Single-seed studies (paper Figs. 3–6): closed form and event-driven map side by side.

:func:`impact_table` sweeps Kv (by frequency at a fixed amplitude, or by
amplitude at a fixed frequency) for each restitution and mass ratio;
:func:`threshold_tables` gives the Kv needed for period-1 motion and the
period-doubling limit against e and mu; :func:`bifurcation` collects impact
phases over many impacts against Kv. The DEM column and the dynamic tray are
not part of this module yet.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from . import impact as I


def kv_to_operating_point(kv: float, amplitude: float | None, frequency: float | None,
                          gravity: float = I.GRAVITY) -> tuple[float, float]:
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


def impact_table(kvs, restitutions, mass_ratios, amplitude=None, frequency=None,
                 methods=("theory", "event")) -> list[dict]:
    """One row per (Kv, e, mu): operating point and, per method, takeoff velocity,
    impact phase and orbit label."""
    rows = []
    for e in restitutions:
        for mu in mass_ratios:
            for kv in kvs:
                f, a = kv_to_operating_point(kv, amplitude, frequency)
                row = {"kv": kv, "frequency": f, "amplitude": a, "restitution": e, "mass_ratio": mu}
                if "theory" in methods:
                    v, ph, lab = _theory_row(kv, f, e, mu)
                    row.update(v_after_theory=v, phase_theory_deg=ph, period_theory=lab)
                if "event" in methods:
                    lab, v, ph, _ = I.event_orbit(kv, f, e, mu)
                    row.update(v_after_event=v, phase_event_deg=ph, period_event=lab)
                rows.append(row)
    return rows


def threshold_tables(restitutions=None, mass_ratios=None, e_for_mu: float = 0.5):
    """Kv for period-1 motion (existence) and its period-doubling limit, against e (mu = 0)
    and against mu (at ``e_for_mu``)."""
    es = np.linspace(0.05, 0.95, 19) if restitutions is None else np.asarray(restitutions)
    mus = np.linspace(0.0, 0.5, 11) if mass_ratios is None else np.asarray(mass_ratios)
    by_e = [{"restitution": float(e), "kv_threshold": I.threshold_kv(e), "kv_flip": I.flip_kv(e)} for e in es]
    by_mu = [{"mass_ratio": float(m), "restitution": e_for_mu, "kv_threshold": I.threshold_kv(e_for_mu, m),
              "kv_flip": I.flip_kv(e_for_mu, m)} for m in mus]
    return by_e, by_mu


def bifurcation(kvs, restitution, frequency, mass_ratio=0.0, keep=60):
    """(Kv, impact phase [deg]) pairs: the last ``keep`` impacts of the event map at each Kv."""
    out = []
    for kv in kvs:
        _, _, _, tail = I.event_orbit(kv, frequency, restitution, mass_ratio, keep=keep)
        ph = tail.phase[np.isfinite(tail.t) & ~tail.stuck]
        out += [(kv, float(np.degrees(p))) for p in ph]
    return np.array(out).reshape(-1, 2)


def write_rows(path: Path, rows: list[dict]) -> None:
    """Rows of dicts as CSV (header from the first row)."""
    import csv

    with open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)


def plot_impact(rows, by_e, by_mu, bif, out: Path) -> list[Path]:
    """Figures mirroring the paper's Figs. 3–6, and the bifurcation diagram."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    files = []
    groups = sorted({(r["restitution"], r["mass_ratio"]) for r in rows})
    for key, ylabel, name in (("v_after", "takeoff velocity after impact [m/s]", "fig3_velocity_vs_kv.png"),
                              ("phase", "impact phase [deg]", "fig4_phase_vs_kv.png")):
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
                ax.plot(kv, [r[k] if r["period_event"] == "1" else np.nan for r in sel], "o", ms=3,
                        color=col, label=f"event map (period 1) e={e:g} mu={mu:g}")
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
