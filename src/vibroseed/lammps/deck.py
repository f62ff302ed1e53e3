"""The LAMMPS bridge: an equivalent LAMMPS input deck for a scenario, its run, its results read back.

``vibroseed export-lammps`` writes, for one scenario, a folder with

* ``in.vibroseed``: the deck (``units si``);
* ``seeds.data``: the seeds exactly as :func:`vibroseed.runs.bed_setup.insert_seeds` places them
  (same radii, masses, positions and velocities for the scenario's ``run.random_seed``);
* ``deck.json``: the protocol plan the read-back needs (sample steps, seeds' total mass, ...).

``vibroseed simulate --engine lammps [--mpi N]`` runs that deck through the installed LAMMPS
(``lmp``, ``lmp_serial`` or ``lmp_mpi``; ``mpirun -np N`` for ``--mpi``) and turns its log into
the same ``series.csv`` / ``summary.json`` / figures as the built-in engine.

The mapping (vibroseed's law in :mod:`vibroseed.engine.forces`, LAMMPS 29 Sep 2021,
``pair_style granular`` and ``fix wall/gran granular``):

================================  ==============================================================
vibroseed (per pair type)          LAMMPS
================================  ==============================================================
``f_n = kn delta - cn v_n``         ``hooke kn cn`` + ``damping velocity`` (eta_n = cn, no mass
                                    or overlap scaling)
``clamp_normal_force = true``       ``limit_damping`` (f_n clamped at >= 0)
``f_t = -(kt xi + ct v_t)``         ``tangential linear_history kt ct/cn mu`` (LAMMPS takes the
                                    tangential damping as a ratio to the normal one)
``|f_t| <= mu |f_n|``               the same criterion (``Fncrit = |Fntot|`` for ``hooke``)
no rolling or twisting resistance   ``rolling none twisting none``
floor ``z = A sin(2 pi f t)``       ``fix wall/gran ... zplane -A NULL wiggle z A 1/f`` created a
                                    quarter period before t = 0 (see below)
side walls moving with the tray     ``xplane 0 Lx`` / ``yplane 0 Ly`` with the same ``wiggle z``
periodic sides                      ``boundary p p fm``
seeds ``m``, ``I = 2/5 m r^2``      ``atom_style sphere`` (diameter and density per seed)
velocity Verlet, gravity 9.81       ``fix nve/sphere``, ``fix gravity 9.81 vector 0 0 -1``
neighbour skin ``run.skin r_max``   ``neighbor skin bin``, ``neigh_modify delay 0 every 1 check yes``
================================  ==============================================================

Known differences of the two codes' discretisations (same parameters, same law):

* LAMMPS' dashpots see the half-step velocity ``v(t - dt/2)`` (plain velocity Verlet);
  vibroseed's see the predicted ``v(t)``. At the paper's step (about 8 steps per contact)
  this changes the restitution the same ``cn`` gives (measured, not assumed: see
  :func:`measure_restitution` and ``docs/lammps.md``).
* When a contact slides, LAMMPS resets the spring to ``kt xi = -(mu |f_n| t + ct v_t)``;
  vibroseed to ``kt |xi| = mu |f_n|`` (Cundall-Strack without the dashpot term).
* LAMMPS' seed-seed torque arm is ``r - delta/2``; vibroseed's ``r``.

The floor's phase: LAMMPS' ``wiggle`` moves a wall as ``lo + A (1 - cos w tau)`` with ``tau``
counted from the step the fix is created, and a time-dependent fix forbids ``reset_timestep``.
The deck therefore creates the vibrating floor at ``lo = -A`` ``n_q = round(T / (4 dt))`` steps
before the vibration clock's t = 0, while the seeds still rest on the static floor (the
vibrating floor acts on an empty group until t = 0), so that from t = 0 the floor is exactly
at ``A sin(w t + eps)`` with ``eps = w (n_q dt - T/4)`` (stated in ``deck.json``; zero when
``T/(4 dt)`` is whole). The price: the settled bed rests ``n_q`` steps longer than in
vibroseed, and the seeds' floor springs restart from zero when the floor is swapped.

Sampling: the deck prints, at the step at or before each phase-locked sample time (vibroseed's
rule), the seeds' mean z, vz, az, vx, vy, |v|^2, the lowest seed's z, vz, az and the sum of
fz; the read-back interpolates within the step with ``z + v tau + a tau^2 / 2`` exactly as
:func:`vibroseed.runs.simulate.run_simulation` does.
"""

from __future__ import annotations

import dataclasses
import math
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from vibroseed import __version__
from vibroseed.lammps.runner import DATA_NAME, DECK_NAME, PLAN_NAME, LammpsError
from vibroseed.physics.bed_metrics import (
    samples_per_period,
)
from vibroseed.runs.bed_setup import (
    SETTLE_CHECK,
    check_timestep,
    insert_seeds,
    seed_sizes,
)
from vibroseed.scenario import GRAVITY, Scenario, max_radius, n_seeds
from vibroseed.scenario.contact_models import MODELS


@dataclass(frozen=True)
class Plan:
    """The protocol both codes follow, in steps (what ``deck.json`` records)."""

    protocol: str  # "simulate" or "bench"
    n_seeds: int
    total_mass: float  # kg
    dt: float
    settle_chunk: int  # steps between kinetic-energy checks
    settle_max_steps: int
    settle_threshold: float  # J per seed
    quarter_steps: int  # n_q
    phase_error_rad: float  # eps of the floor's phase at t = 0
    samples_per_period: int
    sample_interval: float  # s
    sample_steps: list  # vibration steps (from t = 0) of the samples
    first_period: int | None  # fixed transient: first window period; None: 'auto'
    window_periods: int
    max_periods: int
    bench_steps: int = 0
    bench_warmup: int = 0
    bench_repeats: int = 0

    def as_dict(self) -> dict:
        d = dict(self.__dict__)
        d["status"] = "complete"
        d["vibroseed_version"] = __version__
        return d


def unsupported(s: Scenario) -> list[str]:
    """Scenario keys the bridge cannot express in LAMMPS, each with what is allowed."""
    bad = []
    if s.meshes:
        bad.append(
            f"meshes ({', '.join(s.meshes)}): the bridge does not map mesh walls (LAMMPS' fix wall/gran/region "
            "takes no STL; allowed: no [meshes])"
        )
    if s.tray.mass is not None:
        bad.append(
            f"tray.mass = {s.tray.mass}: the bridge supports the prescribed tray only "
            "(allowed: tray.mass unset, z = A sin(2 pi f t))"
        )
    pairs = ("seed_seed", "seed_wall") if s.tray.sides == "periodic" else ("seed_seed", "seed_wall", "seed_side_wall")
    for pair in pairs:
        if s.pair_model(pair).name != "linear":
            try:
                granular_args(s.pair_parameters(pair), s.contact.clamp_normal_force, s.pair_model(pair).name)
            except ValueError as err:
                bad.append(f"contact.{pair}: {err}")
            continue
        kn, cn, kt, ct, mu = s.pair_parameters(pair)
        if cn == 0.0 and ct > 0.0:
            bad.append(
                f"contact.{pair}.ct = {ct} with cn = 0: LAMMPS gives the tangential damping as a "
                "ratio to the normal damping (allowed: cn > 0, or ct = 0)"
            )
        if kt == 0.0:
            bad.append(f"contact.{pair}.kt = 0: linear_history needs kt > 0 (allowed: kt > 0)")
    return bad


def make_plan(
    s: Scenario,
    protocol: str = "simulate",
    bench_repeats: int = 3,
    bench_steps: int | None = None,
    bench_warmup: int | None = None,
    settled: bool = False,
) -> Plan:
    """The step plan of :func:`vibroseed.runs.simulate.run_simulation` (or of the benchmark: ``bench_warmup``
    steps, default one period, then ``bench_repeats`` timed runs of ``bench_steps``, default one period;
    ``settled``: the seeds given are settled already, no settling)."""
    if protocol not in ("simulate", "bench"):
        raise ValueError(f"protocol = {protocol!r}: allowed 'simulate', 'bench'")
    from vibroseed.runs.simulate import _window_plan

    f, dt = s.vibration.frequency, s.run.timestep
    spp = samples_per_period(s.run.sample_rate, f)
    dts = 1.0 / (f * spp)
    first, n_window = _window_plan(s)
    max_periods = (first + n_window) if first is not None else math.ceil(s.run.transient_max * f) + n_window
    t = np.arange(max_periods * spp) * dts
    steps = [int(math.floor(tk / dt + 1e-9)) for tk in t]
    quarter = int(round(1.0 / (4.0 * f * dt)))
    eps = 2 * math.pi * f * (quarter * dt - 1.0 / (4.0 * f))
    rng = np.random.default_rng(s.run.random_seed)
    _, mass = seed_sizes(s, rng)
    period = int(round(1.0 / (f * dt)))
    return Plan(
        protocol=protocol,
        n_seeds=n_seeds(s),
        total_mass=float(np.sum(mass)),
        dt=dt,
        settle_chunk=max(1, int(round(SETTLE_CHECK / dt))),
        settle_max_steps=0 if settled else int(math.ceil(s.run.settle / dt)),
        settle_threshold=s.run.settle_energy_ratio * s.seed_mass * GRAVITY * s.seed.radius,
        quarter_steps=quarter,
        phase_error_rad=eps,
        samples_per_period=spp,
        sample_interval=dts,
        sample_steps=steps,
        first_period=first,
        window_periods=n_window,
        max_periods=max_periods,
        bench_steps=(bench_steps or period) if protocol == "bench" else 0,
        bench_warmup=(period if bench_warmup is None else bench_warmup) if protocol == "bench" else 0,
        bench_repeats=bench_repeats if protocol == "bench" else 0,
    )


def lammps_number(x: float) -> str:
    """A float as LAMMPS reads it back bit for bit."""
    return repr(float(x))


_g = lammps_number  # short, for the deck's many numbers


def write_data(path: Path, s: Scenario, pos, vel, radius, mass, omega=None) -> None:
    """A LAMMPS data file (``atom_style sphere``: id type diameter density x y z)."""
    n = len(radius)
    rmax = max_radius(s)
    a = s.vibration.amplitude
    lx, ly = s.tray.length, s.tray.width
    pos = np.array(pos, dtype=float)
    if s.tray.sides == "periodic":
        pos[:, 0] = np.mod(pos[:, 0], lx)
        pos[:, 1] = np.mod(pos[:, 1], ly)
    zlo = -(a + 2.0 * rmax)
    zhi = max(float(np.max(pos[:, 2])) + 2.0 * rmax, 4.0 * rmax)
    density = np.asarray(mass) / (4.0 / 3.0 * math.pi * np.asarray(radius) ** 3)
    om = np.zeros((n, 3)) if omega is None else np.asarray(omega, dtype=float)
    lines = [
        f"vibroseed seeds: {n} spheres, SI units (scenario run.random_seed = {s.run.random_seed})",
        "",
        f"{n} atoms",
        "1 atom types",
        "",
        f"0.0 {_g(lx)} xlo xhi",
        f"0.0 {_g(ly)} ylo yhi",
        f"{_g(zlo)} {_g(zhi)} zlo zhi",
        "",
        "Atoms # sphere",
        "",
    ]
    lines += [
        f"{i + 1} 1 {_g(2 * radius[i])} {_g(density[i])} {_g(pos[i, 0])} {_g(pos[i, 1])} {_g(pos[i, 2])}"
        for i in range(n)
    ]
    lines += ["", "Velocities", ""]
    lines += [
        f"{i + 1} {_g(vel[i][0])} {_g(vel[i][1])} {_g(vel[i][2])} {_g(om[i, 0])} {_g(om[i, 1])} {_g(om[i, 2])}"
        for i in range(n)
    ]
    path.write_text("\n".join(lines) + "\n")


def granular_args(pp, clamp: bool, model: str = "linear") -> str:
    """``pair_style granular`` keywords of a pair's parameters ``pp`` under its contact model
    (the registry row's LAMMPS mapping, :mod:`vibroseed.scenario.contact_models`)."""
    return MODELS[model].lammps(pp, clamp, _g)


def deck_text(s: Scenario, plan: Plan) -> str:
    """The LAMMPS input deck for a scenario and its plan (see the module docstring)."""
    f, a, dt = s.vibration.frequency, s.vibration.amplitude, s.run.timestep
    periodic = s.tray.sides == "periodic"
    clamp = s.contact.clamp_normal_force
    skin = s.run.skin * max_radius(s)
    wall = granular_args(s.pair_parameters("seed_wall"), clamp, s.pair_model("seed_wall").name)
    side = granular_args(s.pair_parameters("seed_side_wall"), clamp, s.pair_model("seed_side_wall").name)
    seeds = granular_args(s.pair_parameters("seed_seed"), clamp, s.pair_model("seed_seed").name)
    models = sorted({s.pair_model(p).name for p in ("seed_seed", "seed_wall", "seed_side_wall")})
    L = [
        f"# vibroseed {__version__}: LAMMPS deck (generated by 'vibroseed export-lammps'; do not edit)",
        f"# {plan.n_seeds} seeds; tray {s.tray.length} m x {s.tray.width} m, sides {s.tray.sides}; "
        f"z_floor = A sin(2 pi f t), A = {a} m, f = {f} Hz (Kv = {s.vibration.vibration_intensity:.6g})",
        (
            "# contact law: paper eq. 1"
            if models == ["linear"]
            else f"# contact model: {', '.join(models)} (vibroseed.scenario.contact_models)"
        )
        + f", clamp_normal_force = {str(clamp).lower()}; protocol: {plan.protocol}",
        "# run: lmp -in in.vibroseed  (or mpirun -np N lmp -in in.vibroseed); reads seeds.data",
        "",
        "units si",
        "atom_style sphere",
        "dimension 3",
        f"boundary {'p p' if periodic else 'f f'} fm",
        "comm_modify vel yes",
        f"read_data {DATA_NAME}",
        "",
        f"timestep {_g(dt)}",
        f"neighbor {_g(skin)} bin",
        "neigh_modify delay 0 every 1 check yes",
        "",
        (
            "# seed-seed: f_n = kn delta - cn v_n; f_t = -(kt xi + ct v_t), |f_t| <= mu |f_n| (ratio ct/cn)"
            if models == ["linear"]
            else "# seed-seed (each model's mapping: vibroseed.scenario.contact_models)"
        ),
        "pair_style granular",
        f"pair_coeff 1 1 {seeds}",
        "",
        f"fix gravity all gravity {_g(GRAVITY)} vector 0 0 -1",
        "fix integrate all nve/sphere",
        "",
        "# the tray at rest while the bed settles (seed-wall pair parameters)",
        f"fix floor all wall/gran granular {wall} zplane 0.0 NULL",
    ]
    if not periodic:
        L += [
            f"fix side_x all wall/gran granular {side} xplane 0.0 {_g(s.tray.length)}",
            f"fix side_y all wall/gran granular {side} yplane 0.0 {_g(s.tray.width)}",
        ]
    L += [
        "",
        "# sampled quantities (z, v, a of every seed; a includes gravity)",
        "variable az atom fz/mass",
        "variable v2 atom vx*vx+vy*vy+vz*vz",
        "compute ke all ke",
        "compute rke all erotate/sphere",
        "compute mean all reduce ave z vz v_az vx vy v_v2",
        "compute low all reduce min z vz v_az replace 2 1 replace 3 1",
        "compute fsum all reduce sum fz",
        f"variable ke_seed equal (c_ke+c_rke)/{plan.n_seeds}",
        "thermo_style custom step c_mean[1] c_mean[2] c_mean[3] c_mean[4] c_mean[5] c_mean[6] "
        "c_low[1] c_low[2] c_low[3] c_fsum v_ke_seed",
        "thermo_modify format float %.17g norm no lost error",
        "",
        f"# settling: kinetic energy per seed below {plan.settle_threshold!r} J "
        f"(run.settle_energy_ratio x m g r) at two consecutive checks {plan.settle_chunk} steps apart,",
        f"# within run.settle = {s.run.settle} s ({plan.settle_max_steps} steps)",
        f"thermo {plan.settle_chunk}",
        "variable below equal 0",
        "run 0",
        "label settle_loop",
    ]
    full, rest = divmod(plan.settle_max_steps, plan.settle_chunk)
    if plan.settle_max_steps == 0:  # the bed arrives settled (the benchmark's shared bed)
        L += ["jump SELF settled"]
    L += [
        f"variable chunk loop {full}",
        f"run {plan.settle_chunk} pre no post no",
        f'if "${{ke_seed}} < {plan.settle_threshold!r}" then "variable below equal $(v_below+1)" '
        'else "variable below equal 0"',
        'if "${below} >= 2" then "jump SELF settled"',
        "next chunk",
        "jump SELF settle_loop",
    ]
    if rest:
        L += [
            f"run {rest} pre no post no",
            f'if "${{ke_seed}} < {plan.settle_threshold!r}" then "variable below equal $(v_below+1)" '
            'else "variable below equal 0"',
            'if "${below} >= 2" then "jump SELF settled"',
        ]
    L += [
        f'print "VIBROSEED unsettled step $(step) ke_seed $(v_ke_seed:%.17g) threshold {plan.settle_threshold!r}"',
        "quit 3",
        "label settled",
        'print "VIBROSEED settled step $(step) zmean $(c_mean[1]:%.17g) zmin $(c_low[1]:%.17g) '
        'ke_seed $(v_ke_seed:%.17g)"',
        "",
        "# the vibrating tray: wiggle moves a wall as lo + A (1 - cos w tau) from its creation, so it is",
        f"# created at lo = -A {plan.quarter_steps} steps (a quarter period) before t = 0, acting on nobody",
        f"# until then; from t = 0 the floor is at A sin(w t) (phase error {plan.phase_error_rad:.3g} rad)",
        "group tray empty",
        f"fix floor_vib tray wall/gran granular {wall} zplane {_g(-a)} NULL wiggle z {_g(a)} {_g(1.0 / f)}",
    ]
    if not periodic:
        L += [
            f"fix side_x_vib tray wall/gran granular {side} xplane 0.0 {_g(s.tray.length)} "
            f"wiggle z {_g(a)} {_g(1.0 / f)}",
            f"fix side_y_vib tray wall/gran granular {side} yplane 0.0 {_g(s.tray.width)} "
            f"wiggle z {_g(a)} {_g(1.0 / f)}",
        ]
    L += [f"thermo {plan.quarter_steps}", f"run {plan.quarter_steps}", "unfix floor"]
    if not periodic:
        L += ["unfix side_x", "unfix side_y"]
    L += ["group tray union tray all", "variable v0 equal $(step)", 'print "VIBROSEED vibration start step ${v0}"']
    if plan.protocol == "simulate":
        q = plan.sample_interval / dt
        last = plan.sample_steps[-1]
        L += [
            "",
            f"# phase-locked samples: {plan.samples_per_period} per period, at the step at or before "
            f"t_k = k {plan.sample_interval!r} s",
            f"variable q equal {q!r}",
            'variable next_sample equal "v_v0 + floor(ceil((step - v_v0 + 1 - 1e-9)/v_q)*v_q + 1e-9)"',
            "thermo v_next_sample",
            f"run {last}",
            'print "VIBROSEED vibration end step $(step)"',
        ]
    else:
        L += [
            "",
            f"# benchmark: {plan.bench_warmup} steps of warm-up, then {plan.bench_repeats} timed runs of "
            f"{plan.bench_steps} steps (their Loop times)",
            f"thermo {max(plan.bench_steps, plan.bench_warmup)}",
        ]
        if plan.bench_warmup:
            L += [f"run {plan.bench_warmup}"]
        L += [f'print "VIBROSEED timed runs follow: {plan.bench_repeats} x {plan.bench_steps} steps"']
        L += [f"run {plan.bench_steps}"] * plan.bench_repeats
        L += ['print "VIBROSEED timed runs end"']
    return "\n".join(L) + "\n"


def export_deck(
    s: Scenario,
    out_dir: str | Path,
    protocol: str = "simulate",
    bench_repeats: int = 3,
    state: dict | None = None,
    bench_steps: int | None = None,
    bench_warmup: int | None = None,
    settled: bool = False,
) -> Plan:
    """Write ``in.vibroseed``, ``seeds.data`` and ``deck.json`` for ``s`` into ``out_dir``.

    ``state`` (``pos``, ``vel``, ``omega``, ``radius``, ``mass``) replaces the inserted seeds,
    e.g. a bed vibroseed has settled (the benchmark times both codes on the same bed).
    """
    bad = unsupported(s)
    if bad:
        raise LammpsError("the scenario cannot be expressed in LAMMPS:\n  " + "\n  ".join(bad))
    check_timestep(s)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    plan = make_plan(s, protocol, bench_repeats, bench_steps, bench_warmup, settled)
    if state is None:
        rng = np.random.default_rng(s.run.random_seed)
        radius, mass = seed_sizes(s, rng)
        pos, vel = insert_seeds(s, radius, rng)
        write_data(out / DATA_NAME, s, pos, vel, radius, mass)
    else:
        write_data(out / DATA_NAME, s, state["pos"], state["vel"], state["radius"], state["mass"], state.get("omega"))
    (out / DECK_NAME).write_text(deck_text(s, plan))
    from vibroseed.io.files import write_json

    write_json(out / PLAN_NAME, plan.as_dict())
    return plan


def normalised_deck(text: str) -> str:
    """A deck for comparison: the version line dropped, trailing blanks stripped."""
    lines = [ln.rstrip() for ln in text.splitlines()]
    lines = [re.sub(r"^# vibroseed \S+:", "# vibroseed VERSION:", ln) for ln in lines]
    while lines and not lines[-1]:
        lines.pop()
    return "\n".join(lines) + "\n"


# ---------------------------------------------------------------------------
# running and reading back


def collision_deck(s: Scenario, pair: str, phases: int, speed: float, track: bool = False) -> str:
    """Deck of ``phases`` independent normal collisions (seed on the floor, or two seeds head on),
    gravity off, each starting a different fraction of a step later (as
    :func:`vibroseed.runs.collision.measure_spread`); ``track``: also every step's positions in
    ``track.dump`` (for the contact time)."""
    r, m, dt = s.seed.radius, s.seed_mass, s.run.timestep
    clamp = s.contact.clamp_normal_force
    pp = s.pair_parameters(pair)
    model = s.pair_model(pair)
    args = granular_args(pp, clamp, model.name)
    pitch = 6 * r
    lx = pitch * phases
    lines = [
        "units si",
        "atom_style sphere",
        "atom_modify map array",
        "boundary p p f",
        "comm_modify vel yes",
        f"region box block 0 {_g(lx)} 0 {_g(pitch)} {_g(-r)} {_g(20 * r)}",
        "create_box 1 box",
    ]
    for k in range(phases):
        ph = (k + 0.5) / phases
        x = (k + 0.5) * pitch
        if pair == "seed_wall":
            lines.append(f"create_atoms 1 single {_g(x)} {_g(pitch / 2)} {_g(r + speed * dt * (10 + ph))}")
        else:
            gap = 0.5 * speed * dt * (10 + ph)
            lines.append(f"create_atoms 1 single {_g(x - r - gap)} {_g(pitch / 2)} {_g(10 * r)}")
            lines.append(f"create_atoms 1 single {_g(x + r + gap)} {_g(pitch / 2)} {_g(10 * r)}")
    lines += [
        f"set type 1 diameter {_g(2 * r)}",
        f"set type 1 mass {_g(m)}",
        f"timestep {_g(dt)}",
        "pair_style granular",
        f"pair_coeff 1 1 {args}",
        f"neighbor {_g(0.3 * r)} bin",
        "neigh_modify delay 0 every 1 check yes",
    ]
    if pair == "seed_wall":
        lines += [
            "velocity all set 0 0 " + _g(-speed),
            f"fix floor all wall/gran granular {args} zplane 0.0 NULL",
        ]
    else:
        lines += [
            "variable odd atom (id%2)==1",
            "group left variable odd",
            "group right subtract all left",
            f"velocity left set {_g(0.5 * speed)} 0 0",
            f"velocity right set {_g(-0.5 * speed)} 0 0",
        ]
    # the contact time of an impact at this speed, from the model's theory
    tc = model.report(dataclasses.replace(s.pair_context(pair), reference_speed=speed), pp).contact_time
    if track:
        lines += ["dump track all custom 1 track.dump id x z", "dump_modify track sort id format float %.17g"]
    lines += [
        "fix integrate all nve/sphere",
        f"run {10 + 10 + int(10 * tc / dt)}",
        "write_dump all custom final.dump id x y z vx vy vz modify sort id format float %.17g",
    ]
    return "\n".join(lines) + "\n"
