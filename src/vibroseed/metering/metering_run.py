"""A metering run: the suction plate picks seeds from the vibrating bed, holes are scored.

Orchestration order (written once, here):

1. build and settle the bed as ``simulate`` does (tray at rest, no vacuum);
2. start the vibration and the plate: hole 0 at the vacuum-start angle at
   t = 0, the others behind it at the hole pitch (a pass is scored only if
   its vacuum started after the bed's transient);
3. step in chunks of ``CHECK_ANGLE`` of plate rotation, each cut short so
   that it ends one step after the next hole passes the hand-over angle
   (its vacuum ends at that angle, so a later check would find its seed
   already falling off: an early version lost every seed once the check
   times had drifted a degree past the angle); after each chunk,
   every hole that reaches the **hand-over angle** (shortly before its path
   leaves the patch, the pick-up zone; its vacuum in the DEM ends there)
   hands over the seeds it holds: the one seated in its mouth, and any within ``3 r`` of the
   mouth that moves with it (relative speed below half the hole's). They leave the DEM and go back
   into the bed through the hopper (dropped at rest at random places on top
   of it, so the bed keeps its seed count), and are counted for the hole at
   the **count angle** if the holding force exceeds a seed's weight (nothing
   else acts on a carried seed in this model), else the hole counts 0. A
   count angle inside the patch counts in the DEM instead. Scoring per hole:
   0 miss, 1 qualified, 2+ multiple (ISO 7256-1 / GB/T 6973);
4. the vacuum is cut off at the **cut-off angle** (after the count);
5. sample the bed's G and H at each check for its G0/H0 during the run;
6. stop when ``holes_scored`` holes were scored after the bed's transient
   (``run.transient``, or 0.8 s when "auto"); Ctrl-C keeps those scored so far.

With a checkpoint file and an interval (seconds of simulated time), the full
state (engine, the loop's counters, the rows scored, the hopper's random
generator) is saved after the check that crosses each interval
(:mod:`vibroseed.io.checkpoint`); ``resume_from`` continues from it, skipping
step 1, and scores exactly the holes of the uninterrupted run.

The bed is the periodic patch of ``simulate``; the vertical disc's rim arc
over it is repeated periodically (a continuous ceiling), and holes interact
with the bed only while over the patch.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from vibroseed import __version__
from vibroseed.engine import SimulationError
from vibroseed.engine import params as P
from vibroseed.engine.external import CombinedProviders
from vibroseed.engine.mesh_walls import MeshWalls, mouth_rows
from vibroseed.engine.space import minimum_image_array
from vibroseed.engine.triangles import surface_distance
from vibroseed.metering import airflow as su
from vibroseed.metering import suction_plate as K
from vibroseed.physics.bed_metrics import bed_height
from vibroseed.physics.statistics import wilson_interval
from vibroseed.runs import budget as B
from vibroseed.runs.bed_setup import build_bed, settle, vibrating_tray
from vibroseed.runs.driver import Progress, Run, RunResult, drive
from vibroseed.scenario import GRAVITY, Scenario, ScenarioError, n_seeds

#: plate rotation between checks [rad]
CHECK_ANGLE = su.CHECK_ANGLE
#: seeds within this many radii of a hole's mouth can be held by it
HOLD_RADII = 3.0
#: a held seed moves with its hole: relative speed below this fraction of the hole's
HOLD_SPEED = 0.5
#: a hole's mouth may lie this fraction of the throat diameter off the plate body's mesh surface
MOUTH_ON_SURFACE = 0.05


def install_plate_body(eng, s: Scenario, S: np.ndarray) -> None:
    """Give the plate's body mesh (``suction.body``, one of the engine's mesh walls) the plate's
    holes as mouths: each hole's mouth where it is at ``t = 0`` (the body's own pose then), its
    axis and its seal rim (radius ``d_seal / 2``). Refuses a mesh whose surface does not pass
    through the holes (``ScenarioError``: the mesh and the plate's keys disagree)."""
    name = s.suction.body
    walls = eng.external
    if not isinstance(walls, MeshWalls) or name not in walls.names:
        raise SimulationError(f"suction.body = {name!r}: the engine has no such mesh wall")
    n = int(S[K.S_HOLES])
    poses = np.array([K.hole_pose(S, a) for a in hole_angles(S, 0.0)])
    centres, axes = poses[:, 0:3], poses[:, 3:6]
    mesh = walls.meshes[walls.names.index(name)]
    off = surface_distance(mesh.vertices, mesh.faces.astype(np.int64), np.ascontiguousarray(centres))
    worst = int(np.argmax(off))
    allowed = MOUTH_ON_SURFACE * s.suction.hole_diameter
    if off[worst] > allowed:
        raise ScenarioError(
            f"suction.body = {name!r}: hole {worst} of {n} (its mouth at {np.round(centres[worst], 5).tolist()} m "
            f"on the pitch circle of suction.radius = {s.suction.radius} m) is {off[worst] * 1e3:.3g} mm off the "
            f"mesh's surface; allowed {allowed * 1e3:.3g} mm ({MOUTH_ON_SURFACE} x suction.hole_diameter). Make "
            f"the mesh's surface pass through the holes (meshes.{name}: its size, translate) or set "
            "suction.radius, suction.clearance and suction.plate to the mesh's"
        )
    walls.set_mouths(name, mouth_rows(centres, axes, 0.5 * S[K.S_DSEAL]))


@dataclass
class MeteringResult(RunResult):
    holes: list[dict]  # one row per scored or unscored hole pass
    summary: dict = field(default_factory=dict)
    t: np.ndarray | None = None
    G: np.ndarray | None = None
    H: np.ndarray | None = None
    under_plate: np.ndarray | None = None  # seeds whose centre lies under the plate's width


def hole_angles(S: np.ndarray, t: float) -> np.ndarray:
    """Unwrapped angle [rad] of every hole at time t (hole h trails hole 0 by h pitches)."""
    n = int(S[K.S_HOLES])
    return S[K.S_THETA0] + S[K.S_OMEGA] * t - 2.0 * math.pi * np.arange(n) / n


def _wrapped(a):
    """Angles wrapped into [-pi, pi)."""
    return (np.asarray(a) + math.pi) % (2.0 * math.pi) - math.pi


def _crossed(prev, now, angle: float) -> np.ndarray:
    """Which holes turned past ``angle`` between the wrapped angles ``prev`` and ``now``
    (less than half a turn apart)."""
    step = _wrapped(now - prev)
    return (step > 0) & (_wrapped(angle - prev) > 0) & (_wrapped(angle - prev) <= step)


def _steps_until(angle: float, now: np.ndarray, omega: float, dt: float) -> int:
    """Steps until the first hole turns past ``angle`` from the wrapped angles ``now`` (>= 1)."""
    ahead = (angle - np.asarray(now)) % (2.0 * math.pi)
    ahead[ahead <= 0.0] = 2.0 * math.pi
    return max(1, math.ceil(float(np.min(ahead)) / (omega * dt)))


def _from_hole(eng, S: np.ndarray, theta: float, lx: float, ly: float, periodic: bool):
    """The hole's pose at ``theta`` (position, normal, velocity) and every seed's offset from its
    mouth (nearest periodic image)."""
    x, y, z, nx, ny, nz, vx, vy, vz = K.hole_pose(S, theta)
    d = eng.pos - np.array([x, y, z])
    if periodic:
        minimum_image_array(d, lx, ly)
    return d, np.array([nx, ny, nz]), np.array([vx, vy, vz])


def _near(eng, d: np.ndarray) -> np.ndarray:
    return np.einsum("ij,ij->i", d, d) < (HOLD_RADII * eng.radius) ** 2


def _seated(eng, S: np.ndarray, d: np.ndarray, n: np.ndarray) -> np.ndarray:
    ax = d @ n
    lat = np.linalg.norm(d - np.outer(ax, n), axis=1)
    return (ax > 0) & (ax < eng.radius) & (lat < 0.5 * S[K.S_DSEAL])


def seeds_held(eng, S: np.ndarray, theta: float, lx: float, ly: float, periodic: bool) -> np.ndarray:
    """Indices of the seeds hole at angle ``theta`` holds (module docstring, step 3)."""
    d, n, v = _from_hole(eng, S, theta, lx, ly, periodic)
    moving_with = np.linalg.norm(eng.vel - v, axis=1) < HOLD_SPEED * np.linalg.norm(v)
    return np.nonzero(_seated(eng, S, d, n) | (_near(eng, d) & moving_with))[0]


def seeds_near(eng, S: np.ndarray, theta: float, lx: float, ly: float, periodic: bool) -> np.ndarray:
    """Seeds within HOLD_RADII radii of the mouth of the hole at ``theta``."""
    return np.nonzero(_near(eng, _from_hole(eng, S, theta, lx, ly, periodic)[0]))[0]


def seeds_seated(eng, S: np.ndarray, theta: float, lx: float, ly: float, periodic: bool) -> np.ndarray:
    """Seeds whose centre is over the mouth of the hole at ``theta`` and within a radius of it
    (a seated seed rests on the mouth's rim, its centre sqrt(r^2 - (d_seal/2)^2) from it)."""
    d, n, _ = _from_hole(eng, S, theta, lx, ly, periodic)
    return np.nonzero(_seated(eng, S, d, n))[0]


#: Random spots the hopper tries for each returned seed at each of its 20 heights (it stops
#: at the first spot with room; only a crowded bed under the plate needs many).
HOPPER_TRIES_PER_HEIGHT = 200
HOPPER_HEIGHTS = 20


def hopper_positions(
    eng, seeds: np.ndarray, rng: np.random.Generator, lx: float, ly: float, S: np.ndarray | None = None
) -> np.ndarray:
    """Places on top of the bed for returned seeds: random x, y, just above the bed's top
    seeds (95th percentile), overlapping no seed and clear of the suction plate (tries
    random spots, then lower ones, into the bed's gaps; a spot 0.05 radii clear of every
    seed is taken at once, else the roomiest spot tried if it overlaps none)."""
    others = np.setdiff1d(np.arange(eng.n), seeds)
    top = np.percentile(eng.pos[others, 2], 95) if len(others) else 0.0
    placed = []
    for i in seeds:
        r = eng.radius[i]
        centres = np.vstack([eng.pos[others], *placed]) if placed else eng.pos[others]
        best, best_gap = None, 0.0
        for attempt in range(HOPPER_TRIES_PER_HEIGHT * HOPPER_HEIGHTS):
            # just above the bed's top, then lower (into its gaps) when the plate is in the way
            z = max(r, top + 2.5 * r - 0.5 * r * (attempt // HOPPER_TRIES_PER_HEIGHT))
            p = np.array([rng.uniform(r, lx - r), rng.uniform(r, ly - r), z])
            if S is not None and K._plate_surface(S, p[0], p[1], p[2], lx, True)[0] < 1.5 * r:
                continue
            d = minimum_image_array(centres - p, lx, ly)
            gap = np.sqrt(np.min(np.einsum("ij,ij->i", d, d))) if len(d) else np.inf
            if gap > 2.05 * r:
                break
            if gap > best_gap:
                best, best_gap = p, gap
        else:
            # no spot with the margin: the roomiest one found, if it overlaps no seed
            if best is None or best_gap <= 2.0 * r:
                raise RuntimeError(
                    "the hopper found no free place on top of the bed below the suction plate: "
                    "raise suction.clearance or lower bed.seeds"
                )
            p = best
        placed.append(p)
    return np.array(placed).reshape(-1, 3)


class MeteringRun(Run):
    """The metering run described above as a :class:`~vibroseed.runs.driver.Run`: a frame is
    one check (the plate turned by ``CHECK_ANGLE``, or up to the next hand-over)."""

    kind = "meter"

    def __init__(self, s: Scenario):
        s = su.with_air_model(s)  # the coefficients (and field) fitted to CFD, for air_model != "law"
        super().__init__(s)
        su.check_plate(s)
        sc = self.sc = s.suction
        self.grid = None
        grid_flow = None
        if sc.field_file is not None:
            self.grid = su.load_field(sc.field_file)
            grid_flow = sc.field_flow
        S = self.S = su.pack(s, theta0=math.radians(sc.vacuum_start_angle), grid_flow=grid_flow)
        self.lx, self.ly, self.periodic = s.tray.length, s.tray.width, s.tray.sides == "periodic"
        self.rng = np.random.default_rng(s.run.random_seed + 7919)
        self.omega = S[K.S_OMEGA]
        self.dt = s.run.timestep
        self.chunk = max(1, int(round(CHECK_ANGLE / self.omega / self.dt)))
        self.transient = 0.8 if s.run.transient == "auto" else float(s.run.transient)
        self.th_count = math.radians(sc.count_angle)
        self.th_on = math.radians(sc.vacuum_start_angle)
        self.th_exit = su.handover_angle(s)
        self.th_edge = su.edge_angle(s)
        self.count_in_patch = self.th_count < self.th_exit
        n_holes = sc.holes
        self.passes = np.zeros(n_holes, dtype=np.int64)  # passes counted per hole
        self.carried = np.zeros(n_holes, dtype=np.int64)  # seeds handed over at the patch exit, this pass
        self.vacuum_since = np.full(n_holes, -math.inf)  # when each hole's current pass began (crossed th_on)
        self.prev = _wrapped(hole_angles(S, 0.0))
        self.rows: list[dict] = []
        self.scored = 0
        self.t_s, self.G_s, self.H_s, self.U_s = [], [], [], []
        self.y_c, self.half_w = S[K.S_YC], 0.5 * sc.width
        self.h_s = None
        self.t = 0.0
        r = s.seed.radius
        x_count = K.hole_pose(S, self.th_count)
        self.warnings = s.warnings()
        if x_count[2] < sc.clearance + 6 * r:
            self.warnings.append(
                f"at suction.count_angle = {sc.count_angle} deg the holes are only "
                f"{(x_count[2] - sc.clearance) * 1e3:.1f} mm above their lowest point: seeds of the bed "
                "may still be counted; raise the count angle"
            )
        self.hold = su.holding_force(s)
        self.weight = s.seed_mass * GRAVITY
        if self.hold < self.weight:
            self.warnings.append(
                f"the holding force of a seated seed ({self.hold:.3g} N) is below its weight ({self.weight:.3g} N): "
                "no seed can be carried; raise suction.vacuum"
            )

    def prepare(self, progress):
        s, sc, S = self.s, self.sc, self.S
        eng = build_bed(s)
        settle(eng, s, (lambda fr, msg: progress(0.0, msg)) if progress else None)
        self.h_s = bed_height(eng.pos[:, 2], s.seed.radius)
        surface = [K._plate_surface(S, *eng.pos[i], self.lx, self.periodic)[0] for i in range(eng.n)]
        clear = np.array(surface) - eng.radius
        if np.min(clear) < 0.0:
            raise SimulationError(
                f"suction.clearance = {sc.clearance} m: the settled bed already reaches the suction plate "
                f"(its top seeds are {-np.min(clear) * 1e3:.2f} mm into it); raise suction.clearance or lower "
                "bed.seeds"
            )
        eng.set_tray(vibrating_tray(s))
        if sc.body is not None:
            install_plate_body(eng, s, S)
        plate = K.SuctionPlate(eng.n, S, self.grid, rolling=P.has_rolling(eng.params, P.SEED_PLATE_LAW))
        # the scenario's mesh walls, if any, stay: both providers act
        eng.set_external(plate if eng.external is None else CombinedProviders(eng.external, plate))
        return eng

    def restore(self, eng, record: dict) -> None:
        """(The engine has its tray, plate and air field in its state.)"""
        self.h_s = record["h_s"]
        self.passes, self.carried = record["passes"], record["carried"]
        self.vacuum_since, self.prev = record["vacuum_since"], record["prev"]
        self.rows, self.scored = record["rows"], record["scored"]
        self.t_s, self.G_s, self.H_s, self.U_s = record["t_s"], record["G_s"], record["H_s"], record["U_s"]
        self.rng.bit_generator.state = record["rng"]

    def done(self) -> bool:
        return self.scored >= self.sc.holes_scored

    def frame(self, eng) -> float:
        S, omega, rng = self.S, self.omega, self.rng
        lx, ly, periodic = self.lx, self.ly, self.periodic
        th_on, th_count, th_exit, th_edge = self.th_on, self.th_count, self.th_exit, self.th_edge
        passes, carried, vacuum_since, prev = self.passes, self.carried, self.vacuum_since, self.prev
        eng.run(min(self.chunk, _steps_until(th_exit, prev, omega, self.dt) + 1))
        t = self.t = eng.time
        now = _wrapped(hole_angles(S, t))
        for h in np.nonzero(_crossed(prev, now, th_on))[0]:
            vacuum_since[h] = t - _wrapped(now[h] - th_on) / omega
        if self.count_in_patch:
            for h in np.nonzero(_crossed(prev, now, th_count))[0]:
                carried[h] = len(seeds_held(eng, S, now[h], lx, ly, periodic))
        for h in np.nonzero(_crossed(prev, now, th_exit))[0]:  # leaving the pick-up zone
            held = seeds_held(eng, S, now[h], lx, ly, periodic)
            if not self.count_in_patch:
                carried[h] = len(held) if self.hold >= self.weight else 0
            # the held seeds leave with the hole, and any other seed at its mouth goes back
            # to the bed too (past the zone the plate is not modelled)
            gone = np.union1d(held, seeds_near(eng, S, now[h], lx, ly, periodic)).astype(np.int64)
            if len(gone):
                eng.relocate(gone, hopper_positions(eng, gone, rng, lx, ly, S))
        # between the hand-over and the patch's edge a hole has no suction but still its
        # mouth: a seed that sits in it goes back to the bed before the mouth is gone
        for h in np.nonzero((_wrapped(now - th_exit) > 0) & (_wrapped(now - th_edge) <= 0))[0]:
            seated = seeds_seated(eng, S, now[h], lx, ly, periodic)
            if len(seated):
                eng.relocate(seated, hopper_positions(eng, seated, rng, lx, ly, S))
        for h in np.nonzero(_crossed(prev, now, th_count))[0]:
            is_scored = vacuum_since[h] >= self.transient and self.scored < self.sc.holes_scored
            self.rows.append(
                {
                    "hole": int(h),
                    "pass": int(passes[h]),
                    "t_count": t,
                    "seeds_held": int(carried[h]),
                    "scored": bool(is_scored),
                }
            )
            self.scored += int(is_scored)
            passes[h] += 1
            carried[h] = 0
        self.prev = now
        if t >= self.transient:
            r = self.s.seed.radius
            self.t_s.append(t)
            self.G_s.append(float(np.mean(eng.pos[:, 2])))
            self.H_s.append(bed_height(eng.pos[:, 2], r) / self.h_s)
            self.U_s.append(int(np.count_nonzero(np.abs(eng.pos[:, 1] - self.y_c) < self.half_w)))
        return t

    def progress(self) -> tuple[float, str]:
        n = self.sc.holes_scored
        return self.scored / n, f"holes scored {self.scored}/{n} (t = {self.t:.2f} s)"

    def record(self) -> dict:
        return {
            "passes": self.passes,
            "carried": self.carried,
            "vacuum_since": self.vacuum_since,
            "prev": self.prev,
            "rows": self.rows,
            "scored": self.scored,
            "h_s": self.h_s,
            "t_s": self.t_s,
            "G_s": self.G_s,
            "H_s": self.H_s,
            "U_s": self.U_s,
            "rng": self.rng.bit_generator.state,
        }

    def conclude(self, eng, status: str, wall: float) -> MeteringResult:
        s, sc = self.s, self.sc
        G_s, H_s = self.G_s, self.H_s
        summary = metering_summary(self.rows, s)
        summary.update(
            {
                "status": status,
                "vibroseed_version": __version__,
                "n_seeds": n_seeds(s),
                "frequency": s.vibration.frequency,
                "amplitude": s.vibration.amplitude,
                "kv": s.vibration.vibration_intensity,
                "vacuum": sc.vacuum,
                "plate_speed": sc.plate_speed,
                "plate": sc.plate,
                "hole_diameter": sc.hole_diameter,
                "holding_force": self.hold,
                "holding_force_over_weight": self.hold / self.weight,
                "holding_vacuum": su.holding_vacuum(s),
                "open_hole_flow": su.open_flow(s),
                "air_model": {
                    "model": sc.air_model,
                    "airflow_file": sc.airflow_file,
                    "discharge_coefficient": sc.discharge_coefficient,
                    "gap_measure": sc.gap_measure,
                    "gap_coefficient": sc.gap_coefficient,
                    "leak_gap": sc.leak_gap,
                    "gap_viscous": sc.gap_viscous,
                    "field_file": sc.field_file,
                },
                "h_s": self.h_s,
                "G0": float(np.mean(G_s)) if G_s else None,
                "H0": float(np.mean(H_s)) if H_s else None,
                "simulated_time_s": eng.time,
                "wall_time_s": wall,
                "warnings": self.warnings,
            }
        )
        arrays = (np.array(self.t_s), np.array(G_s), np.array(H_s), np.array(self.U_s))
        return MeteringResult(self.rows, summary, *arrays)


def meter_budget(s: Scenario) -> B.Budget:
    """``meter``: settling, the transient, then a revolution and the time for ``holes_scored``
    hole passes at the count angle; the checks and the passes it records."""
    sc, dt = s.suction, s.run.timestep
    transient = 0.8 if s.run.transient == "auto" else float(s.run.transient)
    revolution = 60.0 / sc.plate_speed
    scoring = revolution + sc.holes_scored * revolution / sc.holes
    duration = transient + scoring
    checks = duration / revolution * 2.0 * math.pi / CHECK_ANGLE
    passes = duration / revolution * sc.holes
    terms = (
        B.settle_cost(s),
        B.Cost("run.transient", f"run.transient = {transient:g} s", steps=B.steps_for(transient, dt)),
        B.Cost(
            "suction.holes_scored",
            f"suction.holes_scored = {sc.holes_scored} passes of {sc.holes} holes at suction.plate_speed = "
            f"{sc.plate_speed:g} r/min: {scoring:.3g} s",
            steps=B.steps_for(scoring, dt),
            memory=int(passes * B.BYTES_PER_PASS),
        ),
        B.seeds_cost(s, n_seeds(s)),
        B.Cost(
            "suction.plate_speed",
            f"{checks:.3g} plate checks of {math.degrees(CHECK_ANGLE):g} deg",
            memory=int(checks * B.BYTES_PER_CHECK),
        ),
    )
    return B.Budget("meter", terms)


def run_metering(
    s: Scenario,
    progress: Progress | None = None,
    checkpoint=None,
    checkpoint_every: float | None = None,
    resume_from=None,
    frames=None,
) -> MeteringResult:
    """The metering run described above; returns the scored holes and the summary.

    ``checkpoint``/``checkpoint_every``: file and interval [s] of checkpoints;
    ``resume_from``: a checkpoint of this scenario to continue; ``frames``:
    offered the engine at every check (e.g. a :class:`vibroseed.io.paraview.VtkSeries`).
    """
    return drive(MeteringRun(s), progress, checkpoint, checkpoint_every, resume_from, frames)


def metering_summary(rows: list[dict], s: Scenario | None = None) -> dict:
    """Pass (qualified), multiple and miss indices of the scored holes, with 95 % Wilson
    intervals (ISO 7256-1: 0 seeds a miss, 1 qualified, 2+ a multiple)."""
    held = [r["seeds_held"] for r in rows if r["scored"]]
    n = len(held)
    k1 = sum(1 for h in held if h == 1)
    k2 = sum(1 for h in held if h >= 2)
    k0 = sum(1 for h in held if h == 0)
    out = {"holes_scored": n}
    for name, k in (("pass_index", k1), ("multiple_index", k2), ("miss_index", k0)):
        lo, hi = wilson_interval(k, n)
        out[name] = k / n if n else None
        out[f"{name}_ci95"] = [lo, hi]
    out["seeds_per_hole_mean"] = float(np.mean(held)) if n else None
    return out


def save_metering(res: MeteringResult, s: Scenario, out_dir, plots: bool = True) -> None:
    """``holes.csv`` (hole, pass, t_count, seeds_held, scored), ``bed.csv`` (t, G, H, and
    ``under_plate``: seeds whose centre lies within the plate's width, the pick-up strip),
    ``scenario.toml``, ``summary.json`` (atomically: marks the run finished), then figures."""
    from pathlib import Path

    from vibroseed.io.files import write_csv, write_json, write_rows
    from vibroseed.scenario import dump_scenario

    out = Path(out_dir)
    (out / "scenario.toml").write_text(dump_scenario(s))
    write_rows(out / "holes.csv", res.holes, fields=["hole", "pass", "t_count", "seeds_held", "scored"])
    if res.t is not None and len(res.t):
        write_csv(out / "bed.csv", {"t": res.t, "G": res.G, "H": res.H, "under_plate": res.under_plate})
    write_json(out / "summary.json", res.summary)
    if plots and res.holes:
        plot_metering(res, out / "metering.png")


def plot_metering(res: MeteringResult, path) -> None:
    """Pass, multiple and miss index with their 95 % intervals; seeds held per hole against time."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    sm = res.summary
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(10, 4), gridspec_kw={"width_ratios": [1, 2]})
    names = ["pass_index", "multiple_index", "miss_index"]
    vals = [100 * (sm[n] or 0.0) for n in names]
    err = [
        [max(0.0, 100 * ((sm[n] or 0.0) - sm[f"{n}_ci95"][0])) for n in names],
        [max(0.0, 100 * (sm[f"{n}_ci95"][1] - (sm[n] or 0.0))) for n in names],
    ]
    a1.bar(["pass", "multiple", "miss"], vals, yerr=err, capsize=4, color=["C2", "C1", "C3"])
    a1.set_ylabel("index [%] (95 % Wilson interval)")
    a1.set_title(
        f"{sm['holes_scored']} holes, {sm['frequency']:g} Hz, {sm['amplitude'] * 1e3:g} mm, "
        f"{sm['vacuum'] / 1e3:g} kPa, {sm['plate_speed']:g} r/min",
        fontsize=8,
    )
    t = [h["t_count"] for h in res.holes if h["scored"]]
    n = [h["seeds_held"] for h in res.holes if h["scored"]]
    a2.plot(t, n, "o", ms=3)
    a2.set_xlabel("time of counting [s]")
    a2.set_ylabel("seeds held by the hole")
    a2.set_yticks(range(0, max(n + [2]) + 1))
    a2.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
