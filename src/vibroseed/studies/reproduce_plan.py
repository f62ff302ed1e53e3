"""What ``vibroseed reproduce`` runs: its stages and the two documented plans, :data:`FULL` and :data:`QUICK`."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field


@dataclass(frozen=True)
class SweepStage:
    """One stage run through :func:`vibroseed.studies.sweep.run_sweep`."""

    name: str
    command: str  # "simulate" or "meter"
    vary: tuple[str, ...]  # --vary specifications (none: one case)
    set: tuple[str, ...] = ()  # overrides shared by the stage's cases
    seeds: int = 1  # random seeds per point
    title: str = ""


@dataclass(frozen=True)
class Plan:
    """What a reproduction runs. :data:`FULL` and :data:`QUICK` are the two documented plans."""

    mode: str
    contact_phases: int  # contact-start offsets per measured collision
    impact_kv: tuple[float, float, float]  # start, stop, step
    impact_methods: tuple[str, ...]
    impact_dem_periods: int
    sweeps: tuple[SweepStage, ...]
    notes: tuple[str, ...] = field(default=())

    def as_dict(self) -> dict:
        return asdict(self)


#: The full reproduction: the paper's bed (1600 seeds on 56 mm x 56 mm) everywhere,
#: three random seeds per G/H point, 100 holes per metering point, at both vacuum values the
#: paper names (2 kPa for its Fig. 9, 3 kPa at its stated optimum).
FULL = Plan(
    mode="full",
    contact_phases=16,
    impact_kv=(1.0, 4.0, 0.05),
    impact_methods=("theory", "event", "dem"),
    impact_dem_periods=60,
    sweeps=(
        SweepStage("transient", "simulate", (), (), 3, "Figs. 7–8: G(t) and H(t) from rest, paper scenario"),
        SweepStage(
            "frequency",
            "simulate",
            ("vibration.frequency=10:15:0.5",),
            ('run.transient="auto"',),
            3,
            "G0, H0 and harmonics against the vibration frequency (4 mm)",
        ),
        SweepStage(
            "layers",
            "simulate",
            ("bed.seeds=800,1600,2400,3200",),
            ('run.transient="auto"',),
            3,
            "G0 and H0 against the layer thickness (number of seeds on the patch)",
        ),
        SweepStage(
            "metering",
            "meter",
            ("vibration.frequency=10:15:0.5", "suction.vacuum=2000,3000"),
            ("suction.holes_scored=100",),
            1,
            "Fig. 9: pass, multiple and miss index against the vibration frequency",
        ),
        SweepStage(
            "air",
            "meter",
            ("vibration.frequency=10:15:0.5", "suction.air_model=law,law_fitted,cfd_field"),
            ("suction.holes_scored=100", 'suction.airflow_file="builtin"'),
            1,
            "metering with the suction law, the law fitted to CFD and the CFD field (3 kPa)",
        ),
    ),
    notes=(
        "every stage on the paper's bed: 1600 seeds, periodic 56 mm x 56 mm",
        "impact: Kv 1.0-4.0 in steps of 0.05 by closed form, event-driven map and DEM",
        "G/H studies: three random seeds per point, the periodic state found automatically",
        "metering: 100 holes per point at 2 kPa (the paper's Fig. 9) and 3 kPa (its stated optimum)",
        "air: the three air models at 3 kPa against frequency, 100 holes per point",
    ),
)

#: The quick reproduction (under 15 minutes on 2 cores): a half-width patch (56 mm x 28 mm,
#: the same layer thickness with half the seeds) for the G/H studies, one random seed per point,
#: coarser frequency grids, 30 holes per metering point on the paper's full bed, 3 kPa only.
QUICK = Plan(
    mode="quick",
    contact_phases=8,
    impact_kv=(1.0, 4.0, 0.05),
    impact_methods=("theory", "event"),
    impact_dem_periods=60,
    sweeps=(
        SweepStage("transient", "simulate", (), (), 1, "Figs. 7–8: G(t) and H(t) from rest, paper scenario"),
        SweepStage(
            "frequency",
            "simulate",
            ("vibration.frequency=10:15:1.25",),
            ("bed.seeds=800", "tray.width=0.028", 'run.transient="auto"'),
            1,
            "G0, H0 and harmonics against the vibration frequency (4 mm)",
        ),
        SweepStage(
            "layers",
            "simulate",
            ("bed.seeds=400,800,1200",),
            ("tray.width=0.028", 'run.transient="auto"'),
            1,
            "G0 and H0 against the layer thickness (number of seeds on the patch)",
        ),
        SweepStage(
            "metering",
            "meter",
            ("vibration.frequency=10,11.5,13,14.5",),
            ("suction.holes_scored=30",),
            1,
            "Fig. 9: pass, multiple and miss index against the vibration frequency",
        ),
        SweepStage(
            "air",
            "meter",
            ("vibration.frequency=10.5", "suction.air_model=law,law_fitted,cfd_field"),
            ("suction.holes_scored=30", 'suction.airflow_file="builtin"'),
            1,
            "metering with the suction law, the law fitted to CFD and the CFD field (10.5 Hz, 3 kPa)",
        ),
    ),
    notes=(
        "transient: the paper scenario itself (1600 seeds, 56 mm x 56 mm)",
        "G/H studies on half the patch (56 mm x 28 mm): the same layer with half the seeds; "
        "one random seed per point; frequency 10-15 Hz in steps of 1.25 Hz",
        "impact: closed form and event-driven map only (no DEM)",
        "metering: 30 holes per point on the paper's bed, 10, 11.5, 13 and 14.5 Hz, 3 kPa "
        "(95 % intervals about +-0.15 wide)",
        "air: the three air models at the paper's operating point (10.5 Hz, 3 kPa), 30 holes each; "
        "against frequency in the full plan",
    ),
)

PLANS = {"full": FULL, "quick": QUICK}
