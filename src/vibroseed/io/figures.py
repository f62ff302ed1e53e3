"""Figures of a simulate run: G(t), H(t) with the analysed window, and their spectra."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from scipy import fft as sfft


def plot_series(res, path: Path) -> None:
    """G(t) [mm] with the tray height, and H(t), the analysed window shaded."""
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(9, 6), sharex=True)
    a1.plot(res.t, res.tray_z * 1e3, color="0.6", lw=0.8, label="tray z")
    a1.plot(res.t, res.G * 1e3, lw=1.0, label="G (centre of gravity)")
    a1.set_ylabel("height [mm]")
    a2.plot(res.t, res.H, lw=1.0, color="C1", label="H (volume expansion)")
    a2.set_ylabel("H [-]")
    a2.set_xlabel("time since vibration start [s]")
    s0, s1 = res.window
    for ax in (a1, a2):
        if s1 > s0:
            ax.axvspan(res.t[s0], res.t[s1 - 1], color="C2", alpha=0.12, label="analysed window")
        ax.legend(loc="upper right", fontsize=8)
        ax.grid(alpha=0.3)
    tp = res.summary.get("transient_periods")
    fig.suptitle(
        f"Kv = {res.summary['kv']:.2f}, f = {res.summary['frequency']:g} Hz, "
        f"A = {res.summary['amplitude'] * 1e3:g} mm, {res.summary['n_seeds']} seeds, "
        f"periodic after {tp if tp is not None else '?'} periods"
    )
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_spectra(res, path: Path) -> None:
    """One-sided amplitude spectra of G and H over the analysed window (mean removed)."""
    s0, s1 = res.window
    fig, axes = plt.subplots(1, 2, figsize=(10, 4))
    if s1 > s0:
        f = res.summary["frequency"]
        fs = res.summary["sample_rate_used"]
        for ax, sig, name, scale, unit in ((axes[0], res.G, "G", 1e3, "mm"), (axes[1], res.H, "H", 1.0, "-")):
            x = sig[s0:s1] - np.mean(sig[s0:s1])
            spec = np.abs(sfft.rfft(x)) * 2 / len(x)
            freq = sfft.rfftfreq(len(x), 1 / fs)
            ax.plot(freq / f, spec * scale, lw=1.0)
            ax.set_xlim(0, 6)
            ax.set_xlabel("frequency / vibration frequency")
            ax.set_ylabel(f"amplitude of {name} [{unit}]")
            ax.grid(alpha=0.3)
            ax.set_title(f"{name}: mean {np.mean(sig[s0:s1]) * scale:.4g} {unit}")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
