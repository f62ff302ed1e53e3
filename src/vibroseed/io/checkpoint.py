"""Checkpoints: the full state of a run in one HDF5 file, written atomically.

A checkpoint holds the engine's state (:meth:`vibroseed.engine.Engine.state`:
positions, velocities, every contact spring, the neighbour list, the tray and
the suction plate), the driver's state (what the command has recorded so far
and where its loop stands, including its random generator) and the resolved
scenario. The engine continues bit for bit from it, because a run split into
calls gives the same bits as one call (tested), so a resumed run equals the
uninterrupted one exactly at a fixed thread count (tested).

The file is written beside its final name and moved over it in one
``os.replace``: a kill or Ctrl-C during a write leaves the previous
checkpoint intact. Layout: group ``engine`` (one dataset per array, ints as
attributes), group ``driver`` (arrays as datasets, everything else as one
JSON attribute), attribute ``scenario`` (TOML), ``kind`` (``simulate`` or
``meter``), ``vibroseed_version``.

Checkpoints are triggered by simulated time (``--checkpoint-every`` seconds
of vibration), the first once vibration has started: settling is not
checkpointed (it is short, and a resumed run settles nothing).
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np

from vibroseed import __version__
from vibroseed.engine.params import READABLE_LAYOUTS as PARAMS_READABLE_LAYOUTS

CHECKPOINT_NAME = "checkpoint.h5"


class CheckpointError(RuntimeError):
    """A checkpoint that cannot be used; the message says why."""


def save_checkpoint(path: str | Path, kind: str, scenario_toml: str, engine_state: dict, driver: dict) -> None:
    """Write the checkpoint atomically (temporary file, then ``os.replace``)."""
    import h5py

    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    arrays = {k: v for k, v in driver.items() if isinstance(v, np.ndarray)}
    rest = {k: v for k, v in driver.items() if not isinstance(v, np.ndarray)}
    with h5py.File(tmp, "w") as fh:
        fh.attrs["kind"] = kind
        fh.attrs["scenario"] = scenario_toml
        fh.attrs["vibroseed_version"] = __version__
        g = fh.create_group("engine")
        for k, v in engine_state.items():
            if isinstance(v, np.ndarray):
                g.create_dataset(k, data=v)
            else:
                g.attrs[k] = v
        d = fh.create_group("driver")
        for k, v in arrays.items():
            d.create_dataset(k, data=v)
        d.attrs["json"] = json.dumps(rest)
        fh.flush()
    os.replace(tmp, path)


def load_checkpoint(path: str | Path, kind: str) -> tuple[str, dict, dict]:
    """``(scenario_toml, engine_state, driver)`` of a checkpoint written by ``kind``."""
    import h5py

    path = Path(path)
    if not path.is_file():
        raise CheckpointError(
            f"no checkpoint to resume from: {path} does not exist (runs write one with --checkpoint-every SECONDS)"
        )
    try:
        with h5py.File(path, "r") as fh:
            if fh.attrs.get("kind") != kind:
                raise CheckpointError(f"{path} is a checkpoint of '{fh.attrs.get('kind')}', not of '{kind}'")
            scenario = str(fh.attrs["scenario"])
            eng = {k: np.array(v) for k, v in fh["engine"].items()}
            eng.update({k: v if isinstance(v, str) else int(v) for k, v in fh["engine"].attrs.items()})
            driver = {k: np.array(v) for k, v in fh["driver"].items()}
            driver.update(json.loads(fh["driver"].attrs["json"]))
            written_by = str(fh.attrs.get("vibroseed_version", "unknown"))
    except OSError as err:
        raise CheckpointError(f"{path} cannot be read as a checkpoint ({err})") from err
    layout = int(eng.get("params_layout", 1))  # states of vibroseed 0.1 carry no layout: 1
    if layout not in PARAMS_READABLE_LAYOUTS:
        raise CheckpointError(
            f"{path} holds an engine state with parameter layout {layout}; vibroseed {__version__} reads "
            f"layouts {', '.join(map(str, PARAMS_READABLE_LAYOUTS))}: resume it with the version that wrote it "
            f"({written_by}), or run again without --resume"
        )
    return scenario, eng, driver
