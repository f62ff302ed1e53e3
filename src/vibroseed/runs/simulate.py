"""The bed under vibration: the paper's protocol, start to summary.

Orchestration order (written once, here):

1. validate the step against both pair types' stability limits;
2. insert the seeds and settle them with the tray at rest (:mod:`vibroseed.runs.bed_setup`);
3. measure ``h_s`` = ``h_v`` of the settled bed; restart the clock at t = 0;
4. vibrate the tray (``z = A sin(2 pi f t)``, or the dynamic tray of
   ``tray.mass`` driven so that its empty steady state is that motion)
   and sample G, h_v, H and the tray height phase-locked (whole samples per period, positions interpolated
   within the step by the Verlet drift) from t = 0;
5. after the transient (fixed, or ``"auto"``: until the periodic state is
   detected) sample a window of a whole, even number of periods;
   the periodic state is judged on G's waveform, period against period
   (H depends on the single lowest seed through min z, so its waveform
   keeps a seed-scale noise; its mismatch is reported, not used);
6. find the periodic-state onset period by period, and the mean and
   harmonics of G and H over the window by FFT;
7. over the window, the bed's own collision with the tray (takeoff and
   landing phases, takeoff velocity, flight fraction), its granular
   temperature and its regime (:mod:`vibroseed.physics.bed_regime`).

Interruption (Ctrl-C) ends the run at the next sample with what was
computed so far, marked ``status = "interrupted"``. With a checkpoint file
and an interval (seconds of vibration), the full state is saved after the
sample that crosses each interval (:mod:`vibroseed.io.checkpoint`);
``resume_from`` continues such a run from its checkpoint, skipping steps
1–3, and gives exactly the series of the uninterrupted run.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from vibroseed import __version__
from vibroseed.physics.bed_metrics import (
    bed_height,
    centre_of_gravity,
    harmonics,
    period_mismatch,
    periodic_onset,
    samples_per_period,
)
from vibroseed.physics.bed_regime import (
    bed_collisions,
    classify_regime,
    granular_temperature,
)
from vibroseed.runs.bed_setup import build_bed, settle, vibrating_tray
from vibroseed.runs.driver import Progress, Run, RunResult, drive
from vibroseed.scenario import GRAVITY, Scenario, n_seeds


@dataclass
class SimulationResult(RunResult):
    """Time series and summary of one ``simulate`` run (SI units)."""

    t: np.ndarray
    G: np.ndarray
    H: np.ndarray
    h_v: np.ndarray
    tray_z: np.ndarray
    h_s: float
    samples_per_period: int
    window: tuple[int, int]  # sample indices [start, stop) of the analysed window
    summary: dict = field(default_factory=dict)
    floor_force: np.ndarray | None = None  # tray force on the bed [N]
    v_mean: np.ndarray | None = None  # mean vertical seed velocity [m/s]


def _window_plan(s: Scenario) -> tuple[int | None, int]:
    """(first window period or None for 'auto', number of window periods: whole and even)."""
    f = s.vibration.frequency
    periods = 2 * max(1, math.ceil(s.run.sample * f / 2.0 - 1e-9))
    if s.run.transient == "auto":
        return None, periods
    return math.ceil(float(s.run.transient) * f - 1e-9), periods


#: the recorded series, as checkpointed
_SERIES = ("G", "hv", "tz", "ff", "vm", "temp")


#: The engines that can make the steps (settling's and the vibration's; the bed is built, its
#: list made and its first forces evaluated by the CPU engine).
BACKENDS = ("numba", "warp")


def _stepper(backend: str, device: str):
    """``advance(engine, nsteps)`` on the chosen backend: the CPU engine's own ``run``, or the
    Warp engine on ``device`` (:func:`vibroseed.gpu.engine.run_on_warp`)."""
    if backend not in BACKENDS:
        raise ValueError(f"backend {backend!r}: allowed are {', '.join(BACKENDS)}")
    if backend == "numba":
        return lambda eng, nsteps: eng.run(nsteps)
    from vibroseed.gpu.engine import check_device, run_on_warp

    check_device(device)
    return lambda eng, nsteps: run_on_warp(eng, nsteps, device)


class SimulationRun(Run):
    """The protocol above as a :class:`~vibroseed.runs.driver.Run`: a frame is one sample."""

    kind = "simulate"

    def __init__(self, s: Scenario, backend: str = "numba", device: str = "cpu"):
        super().__init__(s)
        self.backend, self.device = backend, device
        self._advance = _stepper(backend, device)
        f = s.vibration.frequency
        self.dt = s.run.timestep
        self.spp = samples_per_period(s.run.sample_rate, f)
        self.first, self.n_window = _window_plan(s)
        if self.first is not None:
            self.max_periods = self.first + self.n_window
        else:
            self.max_periods = math.ceil(s.run.transient_max * f) + self.n_window
        n_alloc = self.max_periods * self.spp
        self.n_max = n_alloc
        self.t = np.arange(n_alloc) * (1.0 / (f * self.spp))
        self.rec = {name: np.empty(n_alloc) for name in _SERIES}
        self.tray = vibrating_tray(s)
        self.k = 0
        self.onset = None
        self.settle_time = self.settle_steps = self.h_s = None

    def prepare(self, progress):
        s = self.s
        eng = build_bed(s)
        self.settle_time = settle(eng, s, (lambda fr, msg: progress(0.0, msg)) if progress else None, self._advance)
        self.settle_steps = eng.step_count
        self.h_s = bed_height(eng.pos[:, 2], s.seed.radius)
        eng.set_tray(self.tray)
        return eng

    def restore(self, eng, record: dict) -> None:
        self.settle_time, self.settle_steps, self.h_s = record["settle_time"], record["settle_steps"], record["h_s"]
        self.k, self.onset, self.first, self.n_max = record["k"], record["onset"], record["first"], record["n_max"]
        for name in _SERIES:
            self.rec[name][: self.k] = record[name]

    def done(self) -> bool:
        return self.k >= self.n_max

    def frame(self, eng) -> float:
        """The next sample: positions interpolated within the step by the Verlet drift."""
        s, k, rec, dt = self.s, self.k, self.rec, self.dt
        r = s.seed.radius
        target = int(math.floor(self.t[k] / dt + 1e-9))
        if target > eng.step_count:
            self._advance(eng, target - eng.step_count)
        tau = self.t[k] - eng.step_count * dt
        az = eng.force[:, 2] * eng.inv_mass - GRAVITY
        z = eng.pos[:, 2] + eng.vel[:, 2] * tau + 0.5 * az * tau * tau
        rec["G"][k] = centre_of_gravity(z)
        rec["hv"][k] = bed_height(z, r)
        rec["tz"][k] = eng.tray_z + eng.tray_velocity * tau + 0.5 * eng.tray_acceleration * tau * tau
        rec["ff"][k] = float(np.sum(eng.floor_fz))  # tray force on the bed [N]
        rec["vm"][k] = float(np.mean(eng.vel[:, 2] + az * tau))  # mean vertical seed velocity [m/s]
        rec["temp"][k] = granular_temperature(eng.vel)  # granular temperature [m^2/s^2]
        self.k = k = k + 1
        spp = self.spp
        if k % spp == 0 and self.first is None and self.onset is None:
            periods_done = k // spp
            self.onset = periodic_onset(
                [period_mismatch(rec["G"][:k], spp, 1e-3 * r)], s.run.periodic_tolerance, s.run.periodic_confirm
            )
            if self.onset is not None:
                self.first = periods_done
                self.n_max = (self.first + self.n_window) * spp
            elif periods_done >= self.max_periods - self.n_window:
                self.first = periods_done  # not detected within transient_max: sample anyway
                self.n_max = (self.first + self.n_window) * spp
        return self.t[k - 1]

    def progress(self) -> tuple[float, str] | None:
        if self.k % self.spp:
            return None
        periods_done, total = self.k // self.spp, self.n_max // self.spp
        return periods_done / total, f"period {periods_done}/{total} (Kv {self.tray.vibration_intensity(GRAVITY):.2f})"

    def record(self) -> dict:
        k = self.k
        return {
            "k": k,
            "onset": self.onset,
            "first": self.first,
            "n_max": self.n_max,
            "settle_time": self.settle_time,
            "settle_steps": self.settle_steps,
            "h_s": self.h_s,
            **{name: self.rec[name][:k].copy() for name in _SERIES},
        }

    def conclude(self, eng, status: str, wall: float) -> SimulationResult:
        s, n, rec = self.s, self.k, self.rec
        t, G, hv, tray_z = self.t[:n], rec["G"][:n], rec["hv"][:n], rec["tz"][:n]
        floor_force, v_mean = rec["ff"][:n], rec["vm"][:n]
        vib_steps = eng.step_count  # the clock restarted at the start of vibration
        summary, window = analyse(
            s,
            t,
            G,
            hv,
            tray_z,
            floor_force,
            v_mean,
            rec["temp"][:n],
            self.h_s,
            self.first,
            self.n_window,
            self.settle_time,
            self.settle_steps,
            vib_steps,
            wall,
            float(np.sum(eng.mass)),
            status,
        )
        H = hv / self.h_s
        summary["backend"] = self.backend if self.backend == "numba" else f"{self.backend} ({self.device})"
        return SimulationResult(t, G, H, hv, tray_z, self.h_s, self.spp, window, summary, floor_force, v_mean)


def run_simulation(
    s: Scenario,
    progress: Progress | None = None,
    checkpoint: str | Path | None = None,
    checkpoint_every: float | None = None,
    resume_from: str | Path | None = None,
    frames=None,
    backend: str = "numba",
    device: str = "cpu",
) -> SimulationResult:
    """Run the protocol above (:class:`SimulationRun` under :func:`~vibroseed.runs.driver.drive`);
    returns the series and the summary.

    ``checkpoint``/``checkpoint_every``: file and interval [s of vibration]
    of checkpoints; ``resume_from``: a checkpoint of this scenario to continue;
    ``frames``: offered the engine at every sample (e.g. a
    :class:`vibroseed.io.paraview.VtkSeries`); ``backend``: the engine that makes the steps of
    settling and vibration (:data:`BACKENDS`; ``"warp"`` on Warp's ``device``, the same bits on its
    CPU device).
    """
    return drive(SimulationRun(s, backend, device), progress, checkpoint, checkpoint_every, resume_from, frames)


def analyse(
    s: Scenario,
    t,
    G,
    hv,
    tray_z,
    floor_force,
    v_mean,
    temp,
    h_s: float,
    first: int | None,
    n_window: int,
    settle_time: float,
    settle_steps: int,
    vib_steps: int,
    wall: float,
    total_mass: float,
    status: str = "complete",
) -> tuple[dict, tuple[int, int]]:
    """The summary and the analysed window ``(start, stop)`` [samples] of a vibration run's series.

    ``t`` [s], ``G`` [m], ``hv`` (eq. 4), ``tray_z`` [m], ``floor_force`` [N], ``v_mean`` [m/s]
    and ``temp`` [m^2/s^2] are sampled at whole fractions of the period from the start of
    vibration; ``first`` is the period at which the window starts (None: no window), ``n_window``
    its length in periods. H = h_v / h_s (eq. 3); the periodic state is detected cycle by cycle
    (:func:`vibroseed.physics.bed_metrics.periodic_onset`); G0, H0 and their harmonics by the FFT of the
    window (:func:`vibroseed.physics.bed_metrics.harmonics`); the bed's collision with the tray and its regime
    by :mod:`vibroseed.physics.bed_regime`. One implementation for every engine (the built-in one and
    the LAMMPS bridge's read-back).
    """
    f = s.vibration.frequency
    r = s.seed.radius
    spp = samples_per_period(s.run.sample_rate, f)
    n = len(t)
    H = hv / h_s
    summary: dict = {
        "status": status,
        "vibroseed_version": __version__,
        "n_seeds": n_seeds(s),
        "frequency": f,
        "amplitude": s.vibration.amplitude,
        "kv": s.vibration.vibration_intensity,
        "h_s": h_s,
        "settle_time_s": settle_time,
        "samples_per_period": spp,
        "sample_rate_used": f * spp,
        "random_seed": s.run.random_seed,
        "timestep": s.run.timestep,
        "clamp_normal_force": s.contact.clamp_normal_force,
        "wall_time_s": wall,
        "particle_steps_per_second": (settle_steps + vib_steps) * n_seeds(s) / wall if wall > 0 else None,
        "warnings": s.warnings(),
    }
    mis_G = period_mismatch(G, spp, 1e-3 * r)
    detected = periodic_onset([mis_G], s.run.periodic_tolerance, s.run.periodic_confirm)
    summary["transient_periods"] = detected
    summary["periodic_state_reached"] = detected is not None
    summary["period_mismatch_G"] = mis_G.tolist()
    summary["period_mismatch_H"] = period_mismatch(H, spp, 1e-3).tolist()
    window = (0, 0)
    if first is not None and n >= (first + n_window) * spp:
        window = (first * spp, (first + n_window) * spp)
        G0, Gh = harmonics(G[window[0] : window[1]], spp, f)
        H0, Hh = harmonics(H[window[0] : window[1]], spp, f)
        summary.update(
            {
                "G0": G0,
                "H0": H0,
                "G_harmonics": [h.as_dict() for h in Gh],
                "H_harmonics": [h.as_dict() for h in Hh],
                "window_start_s": float(t[window[0]]),
                "window_periods": n_window,
                "window_duration_s": n_window / f,
            }
        )
        a_w = s.vibration.amplitude * 2 * math.pi * f
        kv = s.vibration.vibration_intensity
        bc = bed_collisions(
            floor_force[window[0] : window[1]], v_mean[window[0] : window[1]], total_mass * GRAVITY, spp
        )
        harm_G = {h.label: h.amplitude for h in Gh}
        sub = harm_G["f/2"] / harm_G["f"] if harm_G["f"] > 0 else 0.0
        t_ratio = float(np.mean(temp[window[0] : window[1]])) / (a_w**2 / 3.0) if a_w > 0 else 0.0
        summary.update(bc.as_summary())
        summary.update(
            {
                "granular_temperature": float(np.mean(temp[window[0] : window[1]])),
                "temperature_ratio": t_ratio,
                "subharmonic_ratio_G": sub,
                "regime": classify_regime(len(bc.takeoff_phase_deg), sub, t_ratio, bc.flight_fraction),
                "inelastic_takeoff_phase_deg": math.degrees(math.asin(1.0 / kv)) if kv > 1 else None,
                "inelastic_takeoff_velocity": a_w * math.sqrt(1.0 - 1.0 / kv**2) if kv > 1 else None,
            }
        )
        if s.tray.mass is not None:
            _, Th = harmonics(tray_z[window[0] : window[1]], spp, f)
            fund = next(h for h in Th if abs(h.frequency - f) < 1e-9 * f)
            summary.update(
                {
                    "tray_mass": s.tray.mass,
                    "mass_ratio": total_mass / s.tray.mass,
                    "tray_amplitude": fund.amplitude,
                    "tray_kv": fund.amplitude * (2 * math.pi * f) ** 2 / GRAVITY,
                    "tray_mean_z": float(np.mean(tray_z[window[0] : window[1]])),
                }
            )
        if summary["regime"] == "airborne":
            summary["warnings"].append(
                f"the bed is in flight for {100 * bc.flight_fraction:.0f} % of the window without landing "
                f"and taking off again within it (Kv {kv:.2f}): its takeoff, landing and regime are unknown; "
                "lower vibration.amplitude or vibration.frequency, or lengthen run.sample"
            )
        if detected is None:
            summary["warnings"].append(
                "no periodic state was detected (run.periodic_tolerance "
                f"{s.run.periodic_tolerance}); the spectra describe a bed that still changes"
            )
        elif detected > first:
            summary["warnings"].append(
                f"the periodic state began after {detected} periods, but sampling began after "
                f"{first}: increase run.transient or use transient = 'auto'"
            )
    else:
        summary.update({"G0": None, "H0": None, "G_harmonics": None, "H_harmonics": None})
    return summary, window


def save_simulation(res: SimulationResult, s: Scenario, out_dir, plots: bool = True) -> None:
    """Write a run's files into ``out_dir``: ``series.csv``, ``summary.json`` (last, atomically:
    its presence with status complete marks the run finished), ``scenario.toml`` and figures."""
    from pathlib import Path

    from vibroseed.io.files import write_csv, write_json
    from vibroseed.scenario import dump_scenario

    out = Path(out_dir)
    (out / "scenario.toml").write_text(dump_scenario(s))
    write_csv(
        out / "series.csv",
        {
            "t": res.t,
            "G": res.G,
            "H": res.H,
            "tray_z": res.tray_z,
            "h_v": res.h_v,
            "floor_force": res.floor_force,
            "v_mean": res.v_mean,
        },
    )
    if plots and len(res.t) > 1:
        from vibroseed.io.figures import plot_series, plot_spectra

        plot_series(res, out / "series.png")
        plot_spectra(res, out / "spectra.png")
    write_json(out / "summary.json", res.summary)
