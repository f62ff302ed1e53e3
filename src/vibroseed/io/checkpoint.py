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
``meter``), ``vibroseed_version``, and ``sha256``: a digest of everything else (every
dataset's name, type, shape and bytes, every attribute), recomputed on load, so a file
damaged in place is refused instead of resumed with wrong numbers (checkpoints of vibroseed
0.2 and earlier carry none and are read unchecked).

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
    meta = {"kind": kind, "scenario": scenario_toml, "vibroseed_version": __version__}
    engine_arrays = {k: v for k, v in engine_state.items() if isinstance(v, np.ndarray)}
    engine_attrs = {k: v for k, v in engine_state.items() if not isinstance(v, np.ndarray)}
    driver_json = json.dumps(rest)
    with h5py.File(tmp, "w") as fh:
        for k, v in meta.items():
            fh.attrs[k] = v
        g = fh.create_group("engine")
        for k, v in engine_arrays.items():
            g.create_dataset(k, data=v)
        for k, v in engine_attrs.items():
            g.attrs[k] = v
        d = fh.create_group("driver")
        for k, v in arrays.items():
            d.create_dataset(k, data=v)
        d.attrs["json"] = driver_json
        fh.attrs["sha256"] = _digest(meta, engine_arrays, engine_attrs, arrays, driver_json)
        fh.flush()
    os.replace(tmp, path)


def _digest(meta: dict, engine_arrays: dict, engine_attrs: dict, driver_arrays: dict, driver_json: str) -> str:
    """SHA-256 of a checkpoint's contents, in a canonical order (names sorted; arrays by type,
    shape and C-order bytes; attributes as text)."""
    import hashlib

    h = hashlib.sha256()

    def text(x: str) -> None:
        h.update(x.encode())
        h.update(b"\0")

    for k in sorted(meta):
        text(f"{k}={meta[k]}")
    for group, arrays, attrs in (("engine", engine_arrays, engine_attrs), ("driver", driver_arrays, {})):
        for k in sorted(arrays):
            a = np.ascontiguousarray(arrays[k])
            text(f"{group}/{k}:{a.dtype.str}:{a.shape}")
            h.update(a.tobytes())
        for k in sorted(attrs):
            v = attrs[k]
            text(f"{group}@{k}={v if isinstance(v, str) else int(v)}")
    text(driver_json)
    return h.hexdigest()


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
            written_by = str(fh.attrs.get("vibroseed_version", "unknown"))
            stored = fh.attrs.get("sha256")
            eng = {k: np.array(v) for k, v in fh["engine"].items()}
            attrs = {k: v if isinstance(v, str) else int(v) for k, v in fh["engine"].attrs.items()}
            driver_arrays = {k: np.array(v) for k, v in fh["driver"].items()}
            driver_json = str(fh["driver"].attrs["json"])
            if stored is not None:
                meta = {"kind": kind, "scenario": scenario, "vibroseed_version": written_by}
                if _digest(meta, eng, attrs, driver_arrays, driver_json) != str(stored):
                    raise CheckpointError(
                        f"{path} is damaged: its contents no longer match the checksum written with it; "
                        "it cannot be resumed (the folder is left as it is): run again without --resume, "
                        "with --force"
                    )
            eng.update(attrs)
            driver = {**driver_arrays, **json.loads(driver_json)}
    except (OSError, KeyError, ValueError) as err:
        raise CheckpointError(f"{path} cannot be read as a checkpoint ({type(err).__name__}: {err})") from err
    layout = int(eng.get("params_layout", 1))  # states of vibroseed 0.1 carry no layout: 1
    if layout not in PARAMS_READABLE_LAYOUTS:
        raise CheckpointError(
            f"{path} holds an engine state with parameter layout {layout}; vibroseed {__version__} reads "
            f"layouts {', '.join(map(str, PARAMS_READABLE_LAYOUTS))}: resume it with the version that wrote it "
            f"({written_by}), or run again without --resume"
        )
    return scenario, eng, driver
