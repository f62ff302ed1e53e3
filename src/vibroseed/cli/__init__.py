"""The ``vibroseed`` command: the typer app and one module per command group.

:mod:`.app` holds the app, the shared options and helpers; each ``*_commands`` module
registers its commands on it when imported here. Nothing in vibroseed imports this package.
"""

from vibroseed.cli import (
    airflow_commands,
    design_commands,
    lammps_commands,
    material_commands,
    reproduce_command,
    run_commands,
    study_commands,
)
from vibroseed.cli.app import app

__all__ = [
    "airflow_commands",
    "app",
    "design_commands",
    "lammps_commands",
    "main",
    "material_commands",
    "reproduce_command",
    "run_commands",
    "study_commands",
]


def main() -> None:  # pragma: no cover
    app()
