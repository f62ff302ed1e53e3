"""The scenario: a validated, fully-defaulted description of one run.

Every key defaults to the paper's value (or, where the paper gives none, to a
documented choice), so ``Scenario()`` is the paper's rapeseed bed at 10.5 Hz
and 4 mm. Scenarios are read from TOML (:func:`load_scenario`), may be
overridden key by key (:func:`apply_overrides`, the CLI's ``--set``) and are
written back resolved (:func:`dump_scenario`). Every invalid input raises
:class:`ScenarioError`, whose message names the key, the value given and
what is allowed.
"""

from __future__ import annotations

import math
from dataclasses import replace as _dc_replace
from typing import Annotated, Any, Literal

from pydantic import Field, model_validator

from vibroseed.engine.space import STANDARD_GRAVITY
from vibroseed.physics import contact_theory as _contact
from vibroseed.physics.bed_metrics import samples_per_period
from vibroseed.scenario import presets as _presets
from vibroseed.scenario.base import Section
from vibroseed.scenario.contact_models import MODELS, HertzMindlinContact, LinearContact, PairContext
from vibroseed.scenario.materials import Interaction, Material, builtin_tables, interaction_key

GRAVITY = STANDARD_GRAVITY  # m/s^2, used throughout


class ScenarioError(ValueError):
    """An invalid scenario: the message names key, value and what is allowed."""


class SizeDistribution(Section):
    """Seed radius distribution; mass scales with r^3 (one material)."""

    kind: Literal["normal", "table"] = Field(
        "normal", description="a truncated normal distribution of radii, or a table of radii and weights"
    )
    std: float = Field(0.0, ge=0.0, description="standard deviation of the radius [m] (normal)")
    min_radius: float | None = Field(None, gt=0.0, description="truncation below [m] (normal)")
    max_radius: float | None = Field(None, gt=0.0, description="truncation above [m] (normal)")
    radii: list[float] = Field(default_factory=list, description="radii [m] (table)")
    weights: list[float] = Field(default_factory=list, description="relative frequencies (table)")

    @model_validator(mode="after")
    def _check(self) -> SizeDistribution:
        if self.kind == "table":
            if not self.radii:
                raise ValueError("kind = 'table' needs a non-empty 'radii' list [m]")
            if any(r <= 0 for r in self.radii):
                raise ValueError(f"radii {self.radii} must all be > 0 [m]")
            if self.weights and (len(self.weights) != len(self.radii) or any(w < 0 for w in self.weights)):
                raise ValueError("weights must be as many as radii and >= 0")
        return self


class Seed(Section):
    """Spherical seed. Paper: rapeseed r = 1.4 mm, m = 0.02 g."""

    preset: str | None = Field(
        None, description="a crop preset (vibroseed presets) put under this scenario; any key given here wins"
    )
    material: str | None = Field(
        None, description="the seed's material ([materials.<name>] or a built-in one; Hertz-Mindlin reads it)"
    )
    radius: float = Field(1.4e-3, gt=0.0, description="seed radius [m]")
    mass: float | None = Field(None, gt=0.0, description="seed mass [kg] (default 0.02 g)")
    density: float | None = Field(None, gt=0.0, description="seed density [kg/m^3], instead of mass")
    size_distribution: SizeDistribution | None = None

    @model_validator(mode="after")
    def _mass_or_density(self) -> Seed:
        if self.mass is not None and self.density is not None:
            raise ValueError(f"give either mass ({self.mass}) or density ({self.density}), not both")
        return self

    @property
    def seed_mass(self) -> float:
        """Mass [kg] of a seed of the nominal radius."""
        if self.density is not None:
            return self.density * 4.0 / 3.0 * math.pi * self.radius**3
        return 2.0e-5 if self.mass is None else self.mass


#: A pair type's contact section: the model's own keys (:mod:`vibroseed.scenario.contact_models`),
#: told apart by ``model``.
ContactPair = Annotated[LinearContact | HertzMindlinContact, Field(discriminator="model")]
#: The pair types: a seed against a seed, the tray's floor, its side walls, the suction plate.
PAIRS = ("seed_seed", "seed_wall", "seed_side_wall", "seed_plate")
PairName = Literal["seed_seed", "seed_wall", "seed_side_wall", "seed_plate"]


#: The paper's contact parameters (section 3 of the paper).
PAPER_CONTACT = {
    "seed_seed": {"kn": 15000.0, "cn": 0.236, "kt": 10000.0, "ct": 0.1927, "friction": 0.2},
    "seed_wall": {"kn": 30000.0, "cn": 0.3338, "kt": 20000.0, "ct": 0.2725, "friction": 0.3},
}


def _paper_seed_seed() -> LinearContact:
    return LinearContact(**PAPER_CONTACT["seed_seed"])


def _paper_seed_wall() -> LinearContact:
    return LinearContact(**PAPER_CONTACT["seed_wall"])


class Contact(Section):
    """Contact sets and the conventions that turn them into forces."""

    seed_seed: ContactPair = Field(default_factory=_paper_seed_seed)
    seed_wall: ContactPair = Field(default_factory=_paper_seed_wall)
    seed_side_wall: ContactPair | None = Field(
        None, description="the tray's side walls; none: as seed_wall (with the side walls' material)"
    )
    seed_plate: ContactPair | None = Field(
        None, description="the suction plate; none: as seed_wall (with the plate's material)"
    )
    clamp_normal_force: bool = Field(
        False,
        description="clamp f_n at >= 0 (no pull at the end of a contact); the paper's eq. 1 does not",
    )
    damping_mass: Literal["effective", "seed"] = Field(
        "effective",
        description="mass used to turn a restitution into damping: the pair's effective mass "
        "(m/2 seed-seed, m seed-wall) or the whole seed mass m (the paper's convention)",
    )

    @model_validator(mode="before")
    @classmethod
    def _fill_pair_defaults(cls, data: Any) -> Any:
        """Keys missing from a linear pair section take the paper's value (the side walls' and
        the plate's, the seed-wall one's); a given ``restitution`` replaces the paper's damping
        instead of colliding with it. A section without ``model`` is linear."""
        if not isinstance(data, dict):
            return data
        data = dict(data)
        for pair in PAIRS:
            given = data.get(pair)
            if isinstance(given, dict):
                given = {"model": "linear", **given}
                if given["model"] == "linear":
                    merged = dict(PAPER_CONTACT["seed_seed" if pair == "seed_seed" else "seed_wall"])
                    if "restitution" in given:
                        merged.pop("cn")
                        merged.pop("ct")
                    merged.update(given)
                    given = merged
                data[pair] = given
        return data


class Tray(Section):
    """The vibrating tray (a rectangle; the default is a periodic patch of it)."""

    length: float = Field(0.056, gt=0.0, description="x extent [m]")
    width: float = Field(0.056, gt=0.0, description="y extent [m]")
    sides: Literal["walls", "periodic", "mesh"] = Field(
        "periodic",
        description="four side walls moving with the tray, periodic sides (a patch of a large bed), or "
        "'mesh': no analytic floor or walls, the tray is the meshes carried by it (motion.with_tray)",
    )
    wall_height: float = Field(0.02, gt=0.0, description="side wall height [m]; a bed must fit under it")
    material: str = Field("steel", description="the floor's material (Hertz-Mindlin reads it)")
    wall_material: str | None = Field(None, description="the side walls' material; none: tray.material")
    mass: float | None = Field(
        None,
        gt=0.0,
        description="tray mass M [kg] for a dynamic tray on a suspension; none = prescribed motion "
        "z = A sin(2 pi f t) (an infinitely heavy tray, mass ratio 0)",
    )
    suspension_frequency: float = Field(
        50.0, gt=0.0, description="natural frequency of the empty tray on its suspension [Hz] (dynamic tray)"
    )
    suspension_damping_ratio: float = Field(
        0.5, ge=0.0, description="damping ratio of the suspension, c / (2 sqrt(k M)) (dynamic tray)"
    )


Vector = Annotated[list[float], Field(min_length=3, max_length=3)]


class MeshMotionSection(Section):
    """A mesh's prescribed motion: a sine translation plus a rotation at constant speed.

    Optionally the tray's vibration on top (``with_tray``)."""

    direction: Vector = Field([0.0, 0.0, 1.0], description="translation direction (normalised)")
    amplitude: float = Field(0.0, ge=0.0, description="translation amplitude A [m]: A sin(2 pi f t + phase)")
    frequency: float = Field(0.0, ge=0.0, description="translation frequency f [Hz]")
    phase: float = Field(0.0, description="translation phase [deg]")
    axis: Vector = Field([0.0, 0.0, 1.0], description="rotation axis (normalised; right-hand rule)")
    point: Vector = Field([0.0, 0.0, 0.0], description="a point on the rotation axis [m]")
    speed: float = Field(0.0, description="rotation speed [r/min] (negative: the other way)")
    with_tray: bool = Field(False, description="carried by the tray's vibration as well (a mesh tray)")
    table: str | None = Field(
        None,
        description="motion table, a CSV of t [s], x, y, z [m], rx, ry, rz [deg] (a rotation vector about "
        "point), interpolated C1; added to the sine, instead of speed (a path relative to the scenario file)",
    )
    repeat: bool = Field(False, description="the motion table repeats with its duration as the period")

    @model_validator(mode="after")
    def _unit_vectors(self) -> MeshMotionSection:
        for key in ("direction", "axis"):
            v = getattr(self, key)
            norm = math.sqrt(sum(x * x for x in v))
            if not norm > 0.0:
                raise ValueError(f"{key} = {v}: must not be the zero vector")
        if self.table is not None and self.speed != 0.0:
            raise ValueError(
                f"table = {self.table!r} with speed = {self.speed}: a motion table and a rotation speed do not "
                "combine; put the rotation in the table (or drop the table)"
            )
        return self

    def unit(self, key: str) -> tuple[float, float, float]:
        v = getattr(self, key)
        norm = math.sqrt(sum(x * x for x in v))
        return (v[0] / norm, v[1] / norm, v[2] / norm)


class MeshSection(Section):
    """A CAD mesh wall (STL or OBJ): file, units, placement, contact and motion."""

    file: str = Field(description="STL or OBJ file (a path relative to the scenario file)")
    units: Literal["m", "cm", "mm", "um", "in"] = Field("mm", description="length unit the file is drawn in")
    scale: float = Field(1.0, gt=0.0, description="scale factor applied after the units")
    rotate_axis: Vector = Field([0.0, 0.0, 1.0], description="placement: rotation axis")
    rotate_angle: float = Field(0.0, description="placement: rotation about rotate_axis [deg]")
    translate: Vector = Field([0.0, 0.0, 0.0], description="placement: translation after the rotation [m]")
    contact: Literal["seed_wall", "seed_side_wall", "seed_plate"] = Field(
        "seed_wall", description="the pair type whose contact model and parameters the mesh takes"
    )
    material: str | None = Field(
        None, description="the mesh's material (Hertz-Mindlin reads it); none: the pair type's partner material"
    )
    closed: bool = Field(False, description="refuse the mesh if it has open edges")
    motion: MeshMotionSection = Field(default_factory=MeshMotionSection)


class Bed(Section):
    """The seed layer: a number of seeds, or a number of close-packed layers."""

    seeds: int | None = Field(None, gt=0, description="number of seeds")
    layers: float | None = Field(
        None, gt=0.0, description="layers; one layer = a hexagonal monolayer, area/(2 sqrt(3) r^2) seeds"
    )

    @model_validator(mode="after")
    def _one(self) -> Bed:
        if self.seeds is not None and self.layers is not None:
            raise ValueError(f"give either seeds ({self.seeds}) or layers ({self.layers}), not both")
        return self


#: Default seed count: chosen so that the settled bed has the paper's measured
#: initial thickness h_s ~ 3.8 on the default 56 mm x 56 mm patch (README).
DEFAULT_SEEDS = 1600
#: Default bed of a scenario with a crop preset: as many layers as the paper's 1600 seeds make
#: of its seed (3.46 on the 56 mm patch), so a larger or smaller seed keeps the bed's depth in
#: seed diameters.
DEFAULT_PRESET_LAYERS = 3.46


class Vibration(Section):
    """Vertical tray motion z = A sin(2 pi f t)."""

    frequency: float = Field(10.5, gt=0.0, description="f [Hz]")
    amplitude: float = Field(4.0e-3, ge=0.0, description="A [m]")

    @property
    def vibration_intensity(self) -> float:
        """Kv = A (2 pi f)^2 / g."""
        return self.amplitude * (2.0 * math.pi * self.frequency) ** 2 / GRAVITY


class Suction(Section):
    """The suction plate of the metering device (``vibroseed meter``; DESIGN §1.7).

    Angles are measured from the pick-up point (where a hole is lowest over
    the bed, or crosses the patch centre for a horizontal plate) in the
    turning direction, in degrees. Defaults are documented choices for the
    paper's bench (1 mm cone-shaped holes, 3 kPa, 15 r/min); the geometry the
    paper does not give (plate radius, hole count, clearance) is chosen as
    described in the README. The keys marked *uncertain* are the model's
    fitting parameters: calibrate them against measurements, never tune them
    to a target index.
    """

    plate_material: str = Field("steel", description="the suction plate's material (Hertz-Mindlin reads it)")
    plate: Literal["vertical", "horizontal"] = Field(
        "vertical", description="vertical disc whose rim passes over the tray, or horizontal plate above it"
    )
    radius: float = Field(0.1, gt=0.0, description="pitch radius of the holes (vertical: the rim radius) [m]")
    width: float = Field(0.01, gt=0.0, description="rim width of the vertical disc [m]")
    holes: int = Field(30, ge=1, le=1000, description="holes on the pitch circle")
    hole_diameter: float = Field(1.0e-3, gt=0.0, description="throat diameter of a hole [m]")
    cone_angle: float = Field(60.0, ge=0.0, lt=180.0, description="full angle of the cone-shaped mouth [deg]")
    cone_depth: float = Field(0.2e-3, ge=0.0, description="depth of the cone-shaped mouth [m]")
    plate_thickness: float = Field(
        1.5e-3,
        gt=0.0,
        description="thickness of the plate at the holes: cone plus throat [m] (not given by the paper; "
        "used by 'vibroseed airflow')",
    )
    vacuum: float = Field(3000.0, ge=0.0, description="pressure difference across the plate [Pa] (paper: 3 kPa)")
    plate_speed: float = Field(15.0, gt=0.0, description="plate speed [r/min] (paper: 15)")
    clearance: float = Field(
        0.014, gt=0.0, description="height of a hole mouth at the pick-up point above the floor's mean position [m]"
    )
    vacuum_start_angle: float = Field(-30.0, ge=-180.0, le=180.0, description="vacuum starts [deg]")
    count_angle: float = Field(60.0, ge=-180.0, le=180.0, description="seeds per hole counted [deg]")
    cutoff_angle: float = Field(120.0, ge=-180.0, le=180.0, description="vacuum cut off, seeds released [deg]")
    holes_scored: int = Field(
        250, ge=1, description="hole passes to score (250: 95 % CI about +-2.4 points at a 96 % index)"
    )
    discharge_coefficient: float = Field(
        0.8, gt=0.0, le=1.0, description="C_d of the hole's throat (uncertain; 0.6 sharp, ~0.8 conical)"
    )
    gap_coefficient: float = Field(
        0.6, gt=0.0, le=1.0, description="contraction coefficient of the gap under a seed (uncertain)"
    )
    leak_gap: float = Field(
        2.0e-5, gt=0.0, description="effective gap of a seated seed: its roughness and out-of-roundness [m] (uncertain)"
    )
    gap_measure: Literal["centre", "rim"] = Field(
        "centre",
        description="the seed's gap in the suction law: from the hole's centre to its surface (the original law) "
        "or from the hole's rim, the seal circle (what CFD of the hole supports; 'vibroseed airflow')",
    )
    gap_viscous: float = Field(
        0.0,
        ge=0.0,
        description="kappa of the gap's viscous drop kappa mu Q / (pi d_seal s^2) (Stokes flow through a slit; "
        "32/pi for a slit in a thin wall); 0 = an inviscid curtain, the original law (uncertain)",
    )
    drag_reach: float = Field(5.0e-3, gt=0.0, description="no air drag beyond this distance from a hole [m]")
    air_density: float = Field(1.2, gt=0.0, description="kg/m^3")
    air_viscosity: float = Field(1.81e-5, gt=0.0, description="Pa s")
    field_file: str | None = Field(
        None,
        description="CSV of the air velocity around an open hole on a regular "
        "grid (axial, radial, u_axial, u_radial); none = sink flow",
    )
    field_flow: float | None = Field(None, gt=0.0, description="flow rate the field file was computed for [m^3/s]")
    air_model: Literal["law", "law_fitted", "cfd_field"] = Field(
        "law",
        description="law: the suction law as set above; law_fitted: its gap measure and coefficients fitted to CFD "
        "(discharge, gap, leak from airflow_file); cfd_field: those and the open hole's CFD field for the drag",
    )
    airflow_file: str | None = Field(
        None,
        description="an airflow.json written by 'vibroseed airflow' (for air_model law_fitted or cfd_field); "
        "'builtin' = vibroseed's reference run of the paper's hole",
    )
    body: str | None = Field(
        None,
        description="a mesh of [meshes] that is the plate's body (a CAD drum or plate): it turns with the plate, "
        "its contacts take the seed_plate law, and the holes are mouths in its surface; none = the analytic plate",
    )

    @model_validator(mode="after")
    def _angles(self) -> Suction:
        if not self.vacuum_start_angle < self.count_angle < self.cutoff_angle:
            raise ValueError(
                f"angles vacuum_start_angle ({self.vacuum_start_angle}) < count_angle ({self.count_angle}) < "
                f"cutoff_angle ({self.cutoff_angle}) are required"
            )
        if not self.cone_depth < self.plate_thickness:
            raise ValueError(
                f"cone_depth ({self.cone_depth}) < plate_thickness ({self.plate_thickness}) is required: the "
                "cone-shaped mouth is cut into the plate, and a throat remains below it"
            )
        if self.air_model != "law" and self.airflow_file is None:
            raise ValueError(
                f"air_model = {self.air_model!r} takes the CFD run in airflow_file: set it (an airflow.json of "
                "'vibroseed airflow', or 'builtin' for the paper's hole)"
            )
        if self.air_model == "cfd_field" and self.field_file is not None:
            raise ValueError("air_model = 'cfd_field' takes the field from airflow_file: leave field_file unset")
        if (self.field_file is None) != (self.field_flow is None):
            raise ValueError("field_file and field_flow go together (the flow the field was computed for)")
        return self


class Bench(Section):
    """The bench calibration tests, ``vibroseed drop`` and ``vibroseed slide``
    (:mod:`vibroseed.runs.bench_tests`); the plate is the tray's floor, of ``tray.material``."""

    drop_height: float = Field(0.1, gt=0.0, description="drop test: fall of the seed's bottom onto the plate [m]")
    tilt_rate: float = Field(1.0, gt=0.0, le=90.0, description="slide test: the plate's tilting rate [deg/s]")
    slide_speed: float = Field(
        1.0e-3, gt=0.0, description="slide test: the seed slides once its downhill speed exceeds this [m/s]"
    )


class Run(Section):
    """Stepping, settling, transient and sampling."""

    timestep: float = Field(1.0e-5, gt=0.0, description="fixed step [s] (paper: 0.01 ms)")
    settle: float = Field(1.0, gt=0.0, description="longest settling time with the tray at rest [s]")
    settle_energy_ratio: float = Field(
        1.0e-4, gt=0.0, description="settled when kinetic energy per seed < this x m g r"
    )
    transient: float | Literal["auto"] = Field(
        0.8, description="vibration before sampling [s], or 'auto' (detect the periodic state)"
    )
    transient_max: float = Field(5.0, gt=0.0, description="with transient='auto': longest wait [s]")
    sample: float = Field(2.0, gt=0.0, description="sampled duration [s] (rounded up to whole double periods)")
    sample_rate: float = Field(1000.0, gt=0.0, description="[Hz], rounded to whole samples per period")
    random_seed: int = Field(1, ge=0, description="seed of the random generator (insertion, hopper refill)")
    periodic_tolerance: float = Field(
        0.05,
        gt=0.0,
        description="a period of G matches an earlier one when the rms difference < this x G's rms fluctuation",
    )
    periodic_confirm: int = Field(3, ge=1, description="consecutive matching periods that mark the periodic state")
    skin: float = Field(0.3, gt=0.0, description="neighbour-list skin as a fraction of the largest radius")
    max_overlap: float = Field(0.1, gt=0.0, lt=1.0, description="stop when an overlap exceeds this x radius")

    @model_validator(mode="after")
    def _transient(self) -> Run:
        if isinstance(self.transient, float) and self.transient < 0:
            raise ValueError(f"transient = {self.transient} must be >= 0 [s] or 'auto'")
        return self


class Scenario(Section):
    """One complete run description (DESIGN §2.1)."""

    seed: Seed = Field(default_factory=Seed)
    contact: Contact = Field(default_factory=Contact)
    tray: Tray = Field(default_factory=Tray)
    bed: Bed = Field(default_factory=Bed)
    vibration: Vibration = Field(default_factory=Vibration)
    suction: Suction = Field(default_factory=Suction)
    run: Run = Field(default_factory=Run)
    bench: Bench = Field(default_factory=Bench)
    materials: dict[str, Material] = Field(
        default_factory=dict, description="materials added to (or replacing) the built-in ones, by name"
    )
    interactions: dict[str, Interaction] = Field(
        default_factory=dict, description='interactions of two materials, keyed "a/b" (either order)'
    )
    meshes: dict[str, MeshSection] = Field(
        default_factory=dict, description="CAD mesh walls (STL/OBJ) with their placement and motion, by name"
    )

    @model_validator(mode="before")
    @classmethod
    def _preset_and_material(cls, data: Any) -> Any:
        """Put ``seed.preset`` under the scenario; a seed whose material has a density and which
        gives neither mass nor density takes the material's."""
        if not isinstance(data, dict):
            return data
        data = _presets.apply_preset(data)
        seed = data.get("seed")
        if isinstance(seed, dict) and seed.get("material") and "mass" not in seed and "density" not in seed:
            name = seed["material"]
            given = data.get("materials", {}).get(name)
            density = given.get("density") if isinstance(given, dict) else None
            if density is None and name in builtin_tables()[0]:
                density = builtin_tables()[0][name].density
            if density is not None:
                data["seed"] = {**seed, "density": density}
        return data

    @model_validator(mode="after")
    def _consistency(self) -> Scenario:
        r = self.seed.radius
        r_max = max_radius(self)
        for key, size in (("tray.length", self.tray.length), ("tray.width", self.tray.width)):
            if self.tray.sides == "periodic":
                need = 3.0 * (2.0 * r_max * (1.0 + self.run.skin / 2.0))
                if size < need:
                    raise ValueError(
                        f"{key} = {size} m is too small for periodic sides: at least {need:.4g} m "
                        "(three neighbour cells) is allowed"
                    )
            elif size < 2.0 * r_max:
                raise ValueError(f"{key} = {size} m: must be at least a seed diameter, {2 * r_max} m")
        n = n_seeds(self)
        # a random close packing (volume fraction 0.64) must fit below the wall top
        capacity = int(0.64 * self.tray.length * self.tray.width * self.tray.wall_height / (4.0 / 3.0 * math.pi * r**3))
        if n > capacity:
            raise ValueError(
                f"bed.seeds = {n}: does not fit; a {self.tray.length} x {self.tray.width} m tray with "
                f"walls {self.tray.wall_height} m high (tray.wall_height) holds at most {capacity} "
                "seeds (random close packing 0.64)"
            )
        sd = self.seed.size_distribution
        if sd is not None and sd.kind == "normal":
            lo = sd.min_radius if sd.min_radius is not None else r - 3 * sd.std
            if lo <= 0:
                raise ValueError(
                    f"seed.size_distribution.std = {sd.std}: allows radii <= 0 [m]; "
                    "set seed.size_distribution.min_radius > 0"
                )
        for pair in PAIRS:
            try:
                self.pair_report(pair)
            except (_contact.ContactError, ValueError) as err:
                section = self.pair_section(pair)
                given = section.model_dump(exclude_none=True)
                keys = ", ".join(f"{k} = {v}" for k, v in given.items())
                raise ValueError(f"contact.{self._section_name(pair)} ({keys}): {err}") from None
        if self.tray.sides == "mesh" and not any(m.motion.with_tray for m in self.meshes.values()):
            raise ValueError(
                "tray.sides = 'mesh': the tray is its meshes, but no mesh is carried by the tray; "
                "give the tray's mesh [meshes.NAME.motion] with_tray = true"
            )
        self._check_plate_body()
        for name in self.meshes:
            try:
                self.mesh_law(name)
            except (_contact.ContactError, ValueError) as err:
                raise ValueError(f"meshes.{name}: {err}") from None
        self._check_sampling()
        return self

    def _check_plate_body(self) -> None:
        """``suction.body`` names a mesh that has no motion of its own (it turns with the plate)
        and takes the seed-plate contact."""
        name = self.suction.body
        if name is None:
            return
        if name not in self.meshes:
            have = ", ".join(sorted(self.meshes)) or "none"
            raise ValueError(f"suction.body = {name!r}: no such mesh; allowed: a mesh of [meshes] (here: {have})")
        mesh = self.meshes[name]
        if mesh.motion.model_fields_set:
            raise ValueError(
                f"suction.body = {name!r}: the plate's body turns with the plate (suction.plate_speed about the "
                f"plate's axis); remove [meshes.{name}.motion] ({', '.join(sorted(mesh.motion.model_fields_set))})"
            )
        if "contact" in mesh.model_fields_set and mesh.contact != "seed_plate":
            raise ValueError(
                f"meshes.{name}.contact = {mesh.contact!r}: the plate's body (suction.body) takes the seed_plate "
                "contact; allowed: 'seed_plate' or leave it unset"
            )

    def plate_rotation(self) -> tuple[tuple[float, float, float], tuple[float, float, float], float]:
        """The suction plate's rotation: axis (unit), a point on it [m] and speed [rad/s] (right-hand
        rule). The vertical disc turns about ``-e_y`` through ``(L/2, W/2, clearance + R)``, its
        bottom moving along +x; the horizontal plate about ``e_z`` through ``(L/2, W/2 + R,
        clearance)`` (DESIGN §1.7; :func:`vibroseed.metering.suction_plate.hole_pose`)."""
        sc = self.suction
        speed = sc.plate_speed * 2.0 * math.pi / 60.0
        xc, yc = 0.5 * self.tray.length, 0.5 * self.tray.width
        if sc.plate == "vertical":
            return (0.0, -1.0, 0.0), (xc, yc, sc.clearance + sc.radius), speed
        return (0.0, 0.0, 1.0), (xc, yc + sc.radius, sc.clearance), speed

    def _check_sampling(self) -> None:
        """At most one sample per step: whole samples per period (at least eight) of the vibration."""
        f, rate, dt = self.vibration.frequency, self.run.sample_rate, self.run.timestep
        spp = samples_per_period(rate, f)
        if 1.0 / (f * spp) >= dt:
            return
        if rate > 1.0 / dt:
            raise ValueError(
                f"run.sample_rate = {rate:g} Hz: more than one sample per step of run.timestep = {dt:g} s; "
                f"allowed: at most {1.0 / dt:g} Hz"
            )
        raise ValueError(
            f"vibration.frequency = {f:g} Hz: its period ({1.0 / f:.3g} s) needs at least 8 samples, "
            f"more than one per step of run.timestep = {dt:g} s; allowed: at most {1.0 / (8 * dt):g} Hz "
            "at this step (or a smaller run.timestep)"
        )

    # -- derived quantities -------------------------------------------------
    @property
    def seed_mass(self) -> float:
        return self.seed.seed_mass

    def restitution_mass(self, pair: PairName) -> float:
        """The mass [kg] a linear pair's restitution is turned into damping with: the pair's
        effective mass (m/2 seed-seed) or, with ``contact.damping_mass = "seed"``, the whole seed mass."""
        m = self.seed_mass
        if self.contact.damping_mass == "effective" and pair == "seed_seed":
            m = m / 2.0
        return m

    def pair_section(self, pair: PairName):
        """A pair type's contact section; the side walls and the plate fall back to seed_wall's."""
        if pair not in PAIRS:
            raise ValueError(f"pair {pair!r}: allowed {', '.join(PAIRS)}")
        section = getattr(self.contact, pair)
        return self.contact.seed_wall if section is None else section

    def _section_name(self, pair: PairName) -> str:
        return pair if getattr(self.contact, pair) is not None else "seed_wall"

    def pair_model(self, pair: PairName):
        """The registry row (:class:`vibroseed.scenario.contact_models.ContactModel`) of a pair's model."""
        return MODELS[self.pair_section(pair).model]

    def material(self, name: str, key: str) -> Material:
        """The material ``name`` (the scenario's ``[materials]`` first, then the built-in table);
        ``key`` is the scenario key that named it, for the error."""
        if name in self.materials:
            return self.materials[name]
        builtin = builtin_tables()[0]
        if name in builtin:
            return builtin[name]
        known = sorted(set(self.materials) | set(builtin))
        raise ValueError(f"{key} = {name!r}: no such material; known: {', '.join(known)} (or add [materials.{name}])")

    def interaction(self, a: str, b: str) -> Interaction | None:
        """The interaction of materials ``a`` and ``b`` (the scenario's, then the built-in), or None."""
        key = interaction_key(a, b)
        for k, v in self.interactions.items():
            x, _, y = k.partition("/")
            if interaction_key(x, y) == key:
                return v
        return builtin_tables()[1].get(key)

    def partner_material_key(self, pair: PairName) -> tuple[str, str | None]:
        """The scenario key naming a pair's partner material, and its value."""
        if pair == "seed_seed":
            return "seed.material", self.seed.material
        if pair == "seed_wall":
            return "tray.material", self.tray.material
        if pair == "seed_side_wall":
            if self.tray.wall_material is not None:
                return "tray.wall_material", self.tray.wall_material
            return "tray.material", self.tray.material
        return "suction.plate_material", self.suction.plate_material

    @property
    def reference_speed(self) -> float:
        """The impact speed [m/s] a Hertzian contact's report is sized at: the tray's peak speed
        ``2 pi f A``, or the speed of a fall of one seed diameter if that is larger."""
        v = self.vibration
        return max(2.0 * math.pi * v.frequency * v.amplitude, math.sqrt(2.0 * GRAVITY * 2.0 * self.seed.radius))

    def pair_context(self, pair: PairName) -> PairContext:
        """What a pair type's contact is between (:class:`~vibroseed.scenario.contact_models.PairContext`)."""
        m, r = self.seed_mass, self.seed.radius
        seed_mat = partner_mat = inter = None
        partner_key, partner_name = self.partner_material_key(pair)
        if self.pair_model(pair).uses_materials:
            if self.seed.material is not None:
                seed_mat = self.material(self.seed.material, "seed.material")
            if partner_name is not None:
                partner_mat = self.material(partner_name, partner_key)
            if self.seed.material is not None and partner_name is not None:
                inter = self.interaction(self.seed.material, partner_name)
        return PairContext(
            pair=pair,
            seed_mass=m,
            seed_radius=r,
            partner_mass=m if pair == "seed_seed" else None,
            partner_radius=r if pair == "seed_seed" else None,
            damping_mass=self.restitution_mass(pair),
            clamp=self.contact.clamp_normal_force,
            timestep=self.run.timestep,
            reference_speed=self.reference_speed,
            seed_material=seed_mat,
            partner_material=partner_mat,
            interaction=inter,
            material_keys=("seed.material", partner_key),
            interaction_key=interaction_key(str(self.seed.material), str(partner_name)),
        )

    def pair_parameters(self, pair: PairName) -> tuple[float, ...]:
        """A pair type's model parameters, damping resolved from restitution if needed; for the
        linear model ``(kn, cn, kt, ct, friction)``, for Hertz-Mindlin ``(E*, gamma_n, G*,
        gamma_t, friction, rolling code, mu_r, k_r, c_r)``."""
        return self.pair_model(pair).resolve(self.pair_section(pair), self.pair_context(pair))

    def pair_law(self, pair: PairName) -> tuple[float, ...]:
        """A pair type's law block for the engine (:mod:`vibroseed.engine.contact_laws`)."""
        return self.pair_model(pair).pack(self.pair_parameters(pair))

    def mesh_law(self, name: str) -> tuple[float, ...]:
        """The law block of mesh ``name``: its pair type's model and parameters, against the
        mesh's own material where it names one (Hertz-Mindlin)."""
        mesh = self.meshes[name]
        pair = "seed_plate" if name == self.suction.body else mesh.contact
        model = self.pair_model(pair)
        ctx = self.pair_context(pair)
        if mesh.material is not None and model.uses_materials:
            key = f"meshes.{name}.material"
            partner = self.material(mesh.material, key)
            inter = self.interaction(self.seed.material, mesh.material) if self.seed.material is not None else None
            ctx = _dc_replace(
                ctx,
                partner_material=partner,
                interaction=inter,
                material_keys=(ctx.material_keys[0], key),
                interaction_key=interaction_key(str(self.seed.material), mesh.material),
            )
        return model.pack(model.resolve(self.pair_section(pair), ctx))

    def pair_report(self, pair: PairName) -> _contact.PairReport:
        """Effective restitution, contact time and step advice for one pair type (a seed against
        a seed of the nominal mass, or against a wall)."""
        return self.pair_model(pair).report(self.pair_context(pair), self.pair_parameters(pair))

    def static_overlap(self, pair: PairName, load: float, radius: float | None = None) -> float:
        """The overlap [m] a static normal ``load`` [N] gives a seed of ``radius`` [m] (default
        the nominal one) against a wall of this pair type."""
        r = self.seed.radius if radius is None else radius
        return self.pair_model(pair).static_overlap(self.pair_parameters(pair), load, r)

    def reported_pairs(self) -> tuple[str, ...]:
        """The pair types whose contacts differ: seed-seed and seed-wall, and the side walls and
        the plate when their law is not the seed-wall one."""
        wall = self.pair_law("seed_wall")
        extra = tuple(p for p in ("seed_side_wall", "seed_plate") if self.pair_law(p) != wall)
        return ("seed_seed", "seed_wall", *extra)

    def contact_reports(self) -> list[_contact.PairReport]:
        """Effective restitution, contact time and step advice for each pair type that differs."""
        return [self.pair_report(pair) for pair in self.reported_pairs()]

    def input_warnings(self) -> list[str]:
        """Inputs a seed's literature contradicts: with a preset, values beyond its sources'
        ranges; without, the paper's rapeseed (no material named) against the rapeseed preset."""
        values = self.model_dump()
        values["seed"]["density"] = self.seed_mass / (4.0 / 3.0 * math.pi * self.seed.radius**3)
        values["seed"]["mass"] = self.seed_mass
        if self.seed.preset is not None:
            preset = _presets.get_preset(self.seed.preset)
            return _presets.range_warnings(values, preset, f"preset {preset.name!r}")
        if self.seed.material is None and "rapeseed" in _presets.presets():
            preset = _presets.get_preset("rapeseed")
            units = {"seed.radius": (1e3, "mm"), "seed.mass": (1e6, "mg"), "seed.density": (1.0, "kg/m^3")}
            beyond = [k for k in units if _presets.outside(values, preset, k)]
            if beyond:

                def show(k: str, x: float) -> str:
                    return f"{x * units[k][0]:.4g}"

                given = ", ".join(f"{k[5:]} {show(k, _presets.lookup(values, k))} {units[k][1]}" for k in beyond)
                measured = ", ".join(
                    f"{show(k, preset.ranges[k][0])}-{show(k, preset.ranges[k][1])} {units[k][1]}" for k in beyond
                )
                return [
                    f"seed: the paper's rapeseed ({given}) is not what rapeseed measures ({measured}; sources: "
                    "vibroseed presets); the paper's values stay the default, [seed] preset = 'rapeseed' gives "
                    "the measured seed"
                ]
        return []

    def warnings(self) -> list[str]:
        """Every known inconsistency of the inputs: the contact reports' and :meth:`input_warnings`."""
        return [w for r in self.contact_reports() for w in r.warnings] + self.input_warnings()


def min_radius(s: Scenario) -> float:
    """The smallest seed radius the scenario can give [m] (a normal distribution's truncation,
    or its mean less three standard deviations)."""
    sd = s.seed.size_distribution
    if sd is None:
        return s.seed.radius
    if sd.kind == "table":
        return min(sd.radii)
    return sd.min_radius if sd.min_radius is not None else s.seed.radius - 3.0 * sd.std


def max_radius(s: Scenario) -> float:
    sd = s.seed.size_distribution
    if sd is None:
        return s.seed.radius
    if sd.kind == "table":
        return max(sd.radii)
    return sd.max_radius if sd.max_radius is not None else s.seed.radius + 3.0 * sd.std


def n_seeds(s: Scenario) -> int:
    """Seed count from ``bed.seeds`` or ``bed.layers`` (default :data:`DEFAULT_SEEDS`, or with a
    crop preset :data:`DEFAULT_PRESET_LAYERS` layers)."""
    if s.bed.seeds is not None:
        return s.bed.seeds
    layers = s.bed.layers
    if layers is None and s.seed.preset is not None:
        layers = DEFAULT_PRESET_LAYERS
    if layers is not None:
        per_layer = s.tray.length * s.tray.width / (2.0 * math.sqrt(3.0) * s.seed.radius**2)
        return max(1, round(layers * per_layer))
    return DEFAULT_SEEDS


# ---------------------------------------------------------------------------
# loading, overriding, error messages
