"""The OpenFOAM bridge: the suction hole's air flow from a CFD solver. The hole's
axisymmetric mesh (:mod:`.mesh`), the case's dictionaries (:mod:`.case`), finding and running
OpenFOAM (:mod:`.runner`), its results read back (:mod:`.readback`) and the ``vibroseed
airflow`` job (:mod:`.airflow_run`)."""

from vibroseed.openfoam.airflow_run import (
    DEFAULT_CLEARANCES,
    FIELD_NAME,
    LAW_NAME,
    RESOLUTIONS,
    SUMMARY_NAME,
    AirflowResult,
    fit_law,
    hole_shape,
    run_airflow,
    seed_place,
)
from vibroseed.openfoam.runner import OpenFoamError, find_openfoam

__all__ = [
    "DEFAULT_CLEARANCES",
    "FIELD_NAME",
    "LAW_NAME",
    "RESOLUTIONS",
    "SUMMARY_NAME",
    "AirflowResult",
    "OpenFoamError",
    "find_openfoam",
    "fit_law",
    "hole_shape",
    "run_airflow",
    "seed_place",
]
