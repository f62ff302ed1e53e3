"""The LAMMPS bridge: an equivalent LAMMPS deck for a scenario (:mod:`.deck`), its run
(:mod:`.runner`: the executable, MPI, the log), its results read back (:mod:`.readback`)."""

from vibroseed.lammps.deck import Plan, deck_text, export_deck, make_plan, normalised_deck, unsupported, write_data
from vibroseed.lammps.readback import measure_restitution, read_samples, run_simulation_lammps, single_seed, summarise
from vibroseed.lammps.runner import (
    DATA_NAME,
    DECK_NAME,
    LOG_NAME,
    PLAN_NAME,
    LammpsError,
    find_lammps,
    lammps_command,
    lammps_info,
    parse_log,
    require_granular,
    run_deck,
    timed_loops,
)

__all__ = [
    "DATA_NAME",
    "DECK_NAME",
    "LOG_NAME",
    "PLAN_NAME",
    "LammpsError",
    "Plan",
    "deck_text",
    "export_deck",
    "find_lammps",
    "lammps_command",
    "lammps_info",
    "make_plan",
    "measure_restitution",
    "normalised_deck",
    "parse_log",
    "read_samples",
    "require_granular",
    "run_deck",
    "run_simulation_lammps",
    "single_seed",
    "summarise",
    "timed_loops",
    "unsupported",
    "write_data",
]
