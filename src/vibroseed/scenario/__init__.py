"""The scenario: a validated, fully-defaulted description of one run (DESIGN §2.1).

:mod:`.schema` holds the pydantic models (every key with its unit, default and allowed
range); :mod:`.loading` reads TOML, applies ``--set`` overrides and writes scenarios back.
"""

from vibroseed.scenario.loading import (
    apply_overrides,
    dump_scenario,
    load_scenario,
    parse_override,
    scenario_from_dict,
    with_overrides,
)
from vibroseed.scenario.schema import (
    DEFAULT_SEEDS,
    GRAVITY,
    PAPER_CONTACT,
    Bed,
    Contact,
    ContactPair,
    Run,
    Scenario,
    ScenarioError,
    Seed,
    SizeDistribution,
    Suction,
    Tray,
    Vibration,
    max_radius,
    min_radius,
    n_seeds,
)

__all__ = [
    "DEFAULT_SEEDS",
    "GRAVITY",
    "PAPER_CONTACT",
    "Bed",
    "Contact",
    "ContactPair",
    "Run",
    "Scenario",
    "ScenarioError",
    "Seed",
    "SizeDistribution",
    "Suction",
    "Tray",
    "Vibration",
    "apply_overrides",
    "dump_scenario",
    "load_scenario",
    "max_radius",
    "min_radius",
    "n_seeds",
    "parse_override",
    "scenario_from_dict",
    "with_overrides",
]
