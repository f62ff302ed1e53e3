"""Calibration tests a user runs on the bench, run in the DEM: the drop test and the sliding test.

* **drop** (``vibroseed drop``): a seed of the nominal size falls from ``bench.drop_height``
  (from rest, no air) onto the tray's floor, a plate of ``tray.material``; the restitution is
  ``e = sqrt(h1 / h0)`` from the apex of its first rebound ``h1`` (the bench's rebound-height
  method, e.g. high-speed video against a scale), beside the contact's own restitution
  (``vibroseed contact``) and the impact speed ``sqrt(2 g h0)``.
* **slide** (``vibroseed slide``): a seed of the nominal size rests on a plate of
  ``tray.material`` tilted from level at ``bench.tilt_rate``; it cannot turn (on the bench the
  seeds are glued in threes or to a sled so that they slide instead of rolling), so it slides
  when ``tan(theta)`` exceeds the static friction. The angle is the plate's when the seed's
  speed along the slope first exceeds ``bench.slide_speed``.

Both are :class:`~vibroseed.runs.driver.Run` s (prepare / frame / conclude) and rows of the run
registry, so ``calibrate --command drop`` fits the restitution to measured ``drop_restitution``
and ``calibrate --command slide`` the friction to measured ``slide_angle_deg`` with the same
likelihood as every other fit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from vibroseed.engine import Engine, StaticTray
from vibroseed.engine import params as P
from vibroseed.engine.walls import PLANE, WALL_KIND, WALL_NX, WALL_NZ, WALL_OFFSET, PlaneWall
from vibroseed.runs.bed_setup import check_timestep
from vibroseed.runs.driver import Progress, Run, RunResult, drive
from vibroseed.scenario import GRAVITY, Scenario

#: steps per frame of the slide test (the plate's angle is updated once a frame)
SLIDE_FRAME_STEPS = 100
#: the slide test gives up at this angle [deg]
SLIDE_MAX_ANGLE = 80.0


#: steps of free flight left between a drop test's jump and the event it runs up to
FLIGHT_MARGIN_STEPS = 2


def free_flight_steps(gap: float, vz: float, dt: float, rising: bool) -> int:
    """Whole steps ``dt`` [s] a seed in free flight (gravity only) certainly makes before its next
    event, less ``FLIGHT_MARGIN_STEPS``: falling, before the gap ``gap`` [m] to the plate closes,
    ``t = (vz + sqrt(vz^2 + 2 g gap)) / g``; rising, before its apex, ``t = vz / g`` (``vz``
    [m/s] upwards); 0 if the event is nearer."""
    t = vz / GRAVITY if rising else (vz + math.sqrt(max(vz * vz + 2.0 * GRAVITY * gap, 0.0))) / GRAVITY
    return max(0, int(t / dt) - FLIGHT_MARGIN_STEPS)


def drop_time_limit(drop_height: float) -> float:
    """The longest a drop test runs [s]: ten times the fall's duration, plus one second."""
    return 10.0 * math.sqrt(2.0 * drop_height / GRAVITY) + 1.0


@dataclass
class BenchResult(RunResult):
    """A drop or slide test: its ``summary`` and the seed's track (time [s], the quantity)."""

    t: np.ndarray
    track: np.ndarray
    summary: dict


def _one_seed_params(s: Scenario, side: float) -> np.ndarray:
    return P.pack(
        dt=s.run.timestep,
        gravity=GRAVITY,
        lx=side,
        ly=side,
        periodic=True,
        clamp=s.contact.clamp_normal_force,
        max_overlap=s.run.max_overlap,
        skin=s.run.skin * s.seed.radius,
        seed_seed=s.pair_law("seed_seed"),
        seed_wall=s.pair_law("seed_wall"),
    )


class DropRun(Run):
    """The drop test of the module docstring: frames of ``CHUNK`` steps until the first rebound's apex."""

    def prepare(self, progress):
        s = self.s
        check_timestep(s)
        r, m, h0 = s.seed.radius, s.seed_mass, s.bench.drop_height
        side = 20.0 * r
        pos = np.array([[side / 2, side / 2, r + h0]])
        eng = Engine(pos, np.zeros((1, 3)), np.array([r]), np.array([m]), _one_seed_params(s, side))
        eng.set_tray(StaticTray())
        self.report = progress
        self.h0, self.r = h0, r
        self.t_fall = math.sqrt(2.0 * h0 / GRAVITY)
        self.chunk = max(1, int(round(self.t_fall / 200.0 / eng.dt)))
        self.touched = self.left = False
        self.contact_start = self.contact_end = None
        self.apex = None
        self.track: list[tuple[float, float]] = []
        return eng

    def done(self) -> bool:
        return self.apex is not None

    def frame(self, eng) -> float:
        left = self.chunk
        z = eng.pos[0, 2] - self.r  # the gap to the plate [m]
        while left > 0:  # one step at a time around the contact, whose times it reads
            flight = 0
            if not self.touched or self.left:  # in free flight: straight to the step before the event
                flight = free_flight_steps(z, eng.vel[0, 2], eng.dt, rising=self.left)
            k = min(max(flight, 1), left)
            eng.run(k)  # any split of a run gives the same bits
            left -= k
            z = eng.pos[0, 2] - self.r
            if not self.touched and z < 0.0:
                self.touched, self.contact_start = True, eng.time
            elif self.touched and not self.left and z >= 0.0:
                self.left, self.contact_end = True, eng.time
            elif self.left and eng.vel[0, 2] <= 0.0:
                self.apex = z
                break
        self.track.append((eng.time, eng.pos[0, 2] - self.r))
        if eng.time > drop_time_limit(self.h0):
            from vibroseed.engine import SimulationError

            raise SimulationError(
                f"drop test: no rebound after {eng.time:.3g} s (the seed stays on the plate: restitution too low "
                "for bench.drop_height, or the contact overdamped)"
            )
        return eng.time

    def progress(self):
        return min(1.0, self.track[-1][0] / (2.0 * self.t_fall)), "drop test"

    def conclude(self, eng, status, wall) -> BenchResult:
        s = self.s
        e = math.sqrt(max(self.apex, 0.0) / self.h0) if self.apex is not None else None
        summary = {
            "status": status,
            "drop_height": self.h0,
            "impact_speed": math.sqrt(2.0 * GRAVITY * self.h0),
            "rebound_height": self.apex,
            "drop_restitution": e,
            "contact_time": (self.contact_end - self.contact_start) if self.contact_end is not None else None,
            "contact_restitution": s.pair_report("seed_wall").restitution,
            "plate_material": s.tray.material,
            "contact_model": s.pair_model("seed_wall").name,
            "wall_time_s": wall,
            "warnings": s.warnings(),
        }
        t, z = (np.array(c) for c in zip(*self.track, strict=True)) if self.track else (np.zeros(0), np.zeros(0))
        return BenchResult(t, z, summary)


class SlideRun(Run):
    """The sliding test of the module docstring: frames of ``SLIDE_FRAME_STEPS`` steps, the plate's
    normal turned once a frame (the seed's tangential spring follows the plane in the kernel)."""

    def prepare(self, progress):
        s = self.s
        check_timestep(s)
        r, m = s.seed.radius, s.seed_mass
        side = 1.0
        self.x0 = x0 = side / 2  # the plate turns about the line x = x0, z = 0, where the seed rests
        sag = s.static_overlap("seed_wall", m * GRAVITY, r)
        pos = np.array([[x0, side / 2, r - sag]])
        eng = Engine(pos, np.zeros((1, 3)), np.array([r]), np.array([m]), _one_seed_params(s, side))
        eng.set_tray(StaticTray())
        eng.set_walls([PlaneWall((0.0, 0.0, 1.0), 0.0, "tilted plate", moves_with_tray=False)])
        eng.walls[0, WALL_KIND] = PLANE  # its normal turns: the general plane, not the level floor
        eng.inv_inertia[:] = 0.0  # it cannot turn (glued seeds on the bench): it slides or stays
        self.rate = math.radians(s.bench.tilt_rate)
        self.theta = 0.0
        self.angle = None
        self.track: list[tuple[float, float]] = []
        return eng

    def done(self) -> bool:
        return self.angle is not None or math.degrees(self.theta) >= SLIDE_MAX_ANGLE

    def frame(self, eng) -> float:
        eng.run(SLIDE_FRAME_STEPS)
        self.theta = min(self.rate * eng.time, math.radians(SLIDE_MAX_ANGLE))
        # the plate turned about the line x = x0, z = 0: normal (-sin, 0, cos), downhill towards -x
        normal = (-math.sin(self.theta), 0.0, math.cos(self.theta))
        eng.walls[0, WALL_NX : WALL_NZ + 1] = normal
        eng.walls[0, WALL_OFFSET] = normal[0] * self.x0
        along = -(eng.vel[0, 0] * math.cos(self.theta) + eng.vel[0, 2] * math.sin(self.theta))  # downhill speed
        self.track.append((eng.time, along))
        if along > self.s.bench.slide_speed:
            self.angle = math.degrees(self.theta)
        return eng.time

    def progress(self):
        return min(1.0, math.degrees(self.theta) / 60.0), f"slide test: plate at {math.degrees(self.theta):.1f} deg"

    def conclude(self, eng, status, wall) -> BenchResult:
        s = self.s
        mu = s.pair_parameters("seed_wall")[4]
        warnings = s.warnings()
        if self.angle is None and status == "complete":
            warnings.append(f"the seed did not slide up to {SLIDE_MAX_ANGLE:g} deg")
        summary = {
            "status": status,
            "slide_angle_deg": self.angle,
            "tilt_rate_deg_per_s": s.bench.tilt_rate,
            "friction": mu,
            "friction_angle_deg": math.degrees(math.atan(mu)),
            "plate_material": s.tray.material,
            "contact_model": s.pair_model("seed_wall").name,
            "wall_time_s": wall,
            "warnings": warnings,
        }
        t, v = (np.array(c) for c in zip(*self.track, strict=True)) if self.track else (np.zeros(0), np.zeros(0))
        return BenchResult(t, v, summary)


def run_drop(s: Scenario, progress: Progress | None = None) -> BenchResult:
    """The drop test for scenario ``s`` (:class:`DropRun` under :func:`~vibroseed.runs.driver.drive`)."""
    return drive(DropRun(s), progress)


def run_slide(s: Scenario, progress: Progress | None = None) -> BenchResult:
    """The sliding test for scenario ``s`` (:class:`SlideRun` under :func:`~vibroseed.runs.driver.drive`)."""
    return drive(SlideRun(s), progress)


def save_bench(res: BenchResult, s: Scenario, out_dir, plots: bool = True, column: str = "value") -> None:
    """``track.csv`` (time and the tracked quantity), ``scenario.toml`` and ``summary.json`` (last:
    marks the run finished)."""
    from pathlib import Path

    from vibroseed.io.files import write_csv, write_json
    from vibroseed.scenario import dump_scenario

    out = Path(out_dir)
    (out / "scenario.toml").write_text(dump_scenario(s))
    write_csv(out / "track.csv", {"t": res.t, column: res.track})
    write_json(out / "summary.json", res.summary)
