"""The bed in vibroseed and in LAMMPS, side by side: the same ``simulate`` protocol in both codes.

:func:`compare_beds` runs the tray-1k scenario (:mod:`vibroseed.studies.bench`) for random
seeds 1..K in each code (vibroseed's engine; LAMMPS through ``simulate --engine lammps``'s
path, :func:`vibroseed.lammps.run_simulation_lammps`), each from the same inserted seeds
(each code settles them itself); :func:`compare_table` gives, per quantity (G0, H0, the
amplitude of H at f, the transient periods, h_s), each code's mean and standard deviation over
the seeds, the difference of the means and the *spread*, the two standard deviations combined
(``sqrt(sd_v^2 + sd_l^2)``). ``benchmarks/compare_lammps.py`` prints it; the CI validation tier
asserts it (``tests/test_validation.py``).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

#: The compared quantities: summary key, label, scale for printing.
QUANTITIES = (
    ("G0", "G0 [mm]", 1e3),
    ("H0", "H0 [-]", 1.0),
    ("H1", "H at f, amp [-]", 1.0),
    ("transient_periods", "transient periods", 1.0),
    ("h_s", "h_s [-]", 1.0),
)


def _record(seed: int, sm: dict) -> dict:
    h1 = next((h["amplitude"] for h in sm["H_harmonics"] if h["label"] == "f"), None) if sm["H_harmonics"] else None
    return {
        "seed": seed,
        "G0": sm["G0"],
        "H0": sm["H0"],
        "H1": h1,
        "h_s": sm["h_s"],
        "transient_periods": sm["transient_periods"],
    }


def compare_beds(
    seeds: int,
    transient: float,
    sample: float,
    work: Path,
    log: Callable[[str], None] = lambda m: None,
    threads: int = 2,
    ranks: int = 2,
) -> dict[str, list[dict]]:
    """``{"vibroseed": [...], "lammps": [...]}``: one record per random seed 1..``seeds`` of the
    tray-1k bed with ``transient`` [s] and ``sample`` [s], vibroseed on ``threads`` numba
    threads, LAMMPS on ``ranks`` MPI ranks (its decks and logs under ``work``)."""
    import numba

    from vibroseed.lammps import run_simulation_lammps
    from vibroseed.runs.simulate import run_simulation
    from vibroseed.studies.bench import bench_scenario

    out: dict[str, list[dict]] = {"vibroseed": [], "lammps": []}
    for k in range(1, seeds + 1):
        s = bench_scenario(1000, [f"run.random_seed={k}", f"run.transient={transient}", f"run.sample={sample}"])
        numba.set_num_threads(min(threads, numba.config.NUMBA_NUM_THREADS))
        t0 = time.perf_counter()
        v = run_simulation(s).summary
        log(f"physics seed {k}: vibroseed done in {time.perf_counter() - t0:.0f} s")
        t0 = time.perf_counter()
        lm = run_simulation_lammps(s, Path(work) / f"physics-seed{k}", mpi=ranks).summary
        log(f"physics seed {k}: LAMMPS done in {time.perf_counter() - t0:.0f} s")
        out["vibroseed"].append(_record(k, v))
        out["lammps"].append(_record(k, lm))
    return out


def _stats(vals) -> tuple[float | None, float, int]:
    vals = [x for x in vals if x is not None]
    if not vals:
        return None, math.nan, 0
    return float(np.mean(vals)), (float(np.std(vals, ddof=1)) if len(vals) > 1 else math.nan), len(vals)


def compare_table(records: dict[str, list[dict]]) -> list[dict]:
    """Per quantity: ``key``, ``label``, ``scale``, each code's ``mean``/``sd``/``n``, the
    ``difference`` (LAMMPS minus vibroseed) and the ``spread`` (NaN with fewer than two values)."""
    rows = []
    for key, label, scale in QUANTITIES:
        mv, sv, nv = _stats([r[key] for r in records["vibroseed"]])
        ml, sl, nl = _stats([r[key] for r in records["lammps"]])
        both = mv is not None and ml is not None
        rows.append(
            {
                "key": key,
                "label": label,
                "scale": scale,
                "vibroseed": {"mean": mv, "sd": sv, "n": nv},
                "lammps": {"mean": ml, "sd": sl, "n": nl},
                "difference": ml - mv if both else None,
                "spread": math.sqrt(sv**2 + sl**2) if both and nv > 1 and nl > 1 else math.nan,
            }
        )
    return rows
