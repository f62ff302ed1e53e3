"""Bed metrics of the paper (eqs. 2–4), periodic-state detection and spectra.

Heights are seed-centre heights [m] in the lab frame, ``z = 0`` at the
floor's mean position.

* ``G(t) = (1/n) sum_i z_i``                                   (eq. 2) [m]
* ``h_v(t) = sum_i (z_i - min_j z_j + r) / (n r)``            (eq. 4) [-]
* ``H(t) = h_v(t) / h_s``, ``h_s`` = ``h_v`` of the settled bed (eq. 3) [-]

Samples are phase locked: a whole number of samples per vibration period,
so that period ``k`` is the sample block ``[k*spp, (k+1)*spp)``. The
periodic state is found by comparing each period's waveform with the one
before (and the one two periods before, so a period-doubled bed also
counts as periodic). Spectra use windows of a whole, even number of periods,
so the harmonics at f, 2f, 3f and f/2 fall exactly on FFT bins (no leakage).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import fft as sfft


def centre_of_gravity(z: np.ndarray) -> float:
    """G = mean seed-centre height [m] (paper eq. 2)."""
    return float(np.mean(z))


def bed_height(z: np.ndarray, r: float) -> float:
    """h_v = sum (z_i - min z + r) / (n r) (paper eq. 4), dimensionless; r the seed radius [m]."""
    return float(np.mean(z - np.min(z) + r) / r)


def expansion(h_v, h_s: float):
    """H = h_v / h_s (paper eq. 3)."""
    return np.asarray(h_v) / h_s


def samples_per_period(sample_rate: float, frequency: float) -> int:
    """Whole samples per vibration period closest to ``sample_rate`` (at least 8)."""
    return max(8, int(round(sample_rate / frequency)))


def period_mismatch(signal: np.ndarray, spp: int, floor: float = 0.0) -> np.ndarray:
    """For each complete period k >= 1: the rms difference between its waveform
    and the closer of periods k-1 and k-2, over the rms fluctuation within it.

    Element 0 is ``inf`` (nothing to compare). ``floor`` bounds the
    normalisation from below (a bed that does not move at all).
    """
    n_per = len(signal) // spp
    w = np.asarray(signal[: n_per * spp]).reshape(n_per, spp)
    out = np.full(n_per, np.inf)
    for k in range(1, n_per):
        scale = max(float(np.std(w[k])), floor)
        if scale == 0.0:
            out[k] = 0.0
            continue
        d = np.sqrt(np.mean((w[k] - w[k - 1]) ** 2))
        if k >= 2:
            d = min(d, np.sqrt(np.mean((w[k] - w[k - 2]) ** 2)))
        out[k] = d / scale
    return out


def periodic_onset(mismatches: list[np.ndarray], tolerance: float, confirm: int) -> int | None:
    """First period k from which ``confirm`` consecutive periods match (every
    signal's mismatch below ``tolerance``); ``None`` if not reached.

    ``k`` counts vibration periods from the start of vibration: the bed was
    in its periodic state after ``k`` periods of transient.
    """
    m = np.max(np.vstack(mismatches), axis=0)
    ok = m < tolerance
    run = 0
    for k in range(len(ok)):
        run = run + 1 if ok[k] else 0
        if run >= confirm:
            return k - confirm + 1
    return None


@dataclass(frozen=True)
class Harmonic:
    """One spectral line of ``x(t) = mean + sum amplitude cos(2 pi f t + phase)``."""

    label: str
    frequency: float  # Hz
    amplitude: float  # units of the signal
    phase_deg: float  # of the cosine, relative to the window start (a whole period)

    def as_dict(self) -> dict:
        return {
            "label": self.label,
            "frequency": self.frequency,
            "amplitude": self.amplitude,
            "phase_deg": self.phase_deg,
        }


#: Harmonic orders reported, as multiples of the vibration frequency.
HARMONIC_ORDERS = (("f/2", 0.5), ("f", 1.0), ("2f", 2.0), ("3f", 3.0))


def harmonics(signal: np.ndarray, spp: int, frequency: float) -> tuple[float, list[Harmonic]]:
    """Mean and the harmonics at f/2, f, 2f, 3f of a window of whole periods.

    The window must hold an even number of periods of ``spp`` samples, so
    that every reported frequency is an exact FFT bin: bin ``k*q`` for order
    q, with k the number of periods.
    """
    n = len(signal)
    n_per, rest = divmod(n, spp)
    if rest or n_per % 2 or n_per == 0:
        raise ValueError(f"window of {n} samples is not an even number of {spp}-sample periods")
    spec = sfft.rfft(np.asarray(signal, dtype=float))
    mean = float(spec[0].real / n)
    out = []
    for label, q in HARMONIC_ORDERS:
        b = int(round(n_per * q))
        c = spec[b]
        amp = 2.0 * abs(c) / n if b < n / 2 else abs(c) / n
        out.append(Harmonic(label, q * frequency, float(amp), float(np.degrees(np.angle(c)))))
    return mean, out


def harmonics_direct(signal: np.ndarray, spp: int, frequency: float) -> tuple[float, list[Harmonic]]:
    """Same as :func:`harmonics` by least squares on cos/sin of each order (independent check)."""
    n = len(signal)
    t = np.arange(n) / (spp * frequency)
    cols = [np.ones(n)]
    for _, q in HARMONIC_ORDERS:
        w = 2 * np.pi * q * frequency
        cols += [np.cos(w * t), np.sin(w * t)]
    coef, *_ = np.linalg.lstsq(np.column_stack(cols), np.asarray(signal, float), rcond=None)
    out = []
    for idx, (label, q) in enumerate(HARMONIC_ORDERS):
        a, b = coef[1 + 2 * idx], coef[2 + 2 * idx]
        # a cos + b sin = A cos(wt + phi) with A = hypot(a, b), phi = atan2(-b, a)
        out.append(Harmonic(label, q * frequency, float(np.hypot(a, b)), float(np.degrees(np.arctan2(-b, a)))))
    return float(coef[0]), out
