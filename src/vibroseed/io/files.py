"""Result files: output folders that never lose finished work, CSV and JSON writers."""

from __future__ import annotations

import json
import math
import os
from pathlib import Path

import numpy as np


class OutputError(RuntimeError):
    """An output folder that would overwrite finished results."""


def prepare_out_dir(
    out: str | Path, marker: str, force: bool = False, resume: bool = False, traces: tuple[str, ...] = ()
) -> Path:
    """Create ``out`` for a run; refuse a folder that holds one unless ``force`` or ``resume``.

    A folder holds a run when ``marker`` (its summary, written when the run ends: complete,
    interrupted or failed) or any of ``traces`` (files or folders a run leaves as it goes: its
    scenario, checkpoint, frames) is there. ``resume`` continues the run it holds (a finished
    one is still refused); ``force`` replaces it: its traces are removed first, so nothing of
    the old run (a stale checkpoint, old frames) is taken for the new one's.
    """
    path = Path(out)
    if path.exists() and not path.is_dir():
        raise OutputError(f"--out {path}: is a file, not a folder; choose a folder")
    done = path / marker
    status = None
    if done.is_file():
        try:
            status = json.loads(done.read_text()).get("status")
        except (json.JSONDecodeError, OSError, AttributeError):
            status = "unreadable"
    found = [t for t in traces if (path / t).exists()]
    if not force:
        if status == "complete":
            raise OutputError(
                f"{path} already holds a finished run ({done}); choose another --out or pass --force to overwrite it"
            )
        if not resume and (status is not None or found):
            what = f"{marker} with status {status!r}" if status is not None else ", ".join(found)
            raise OutputError(
                f"{path} holds another run ({what}); --resume continues it, --force replaces it, "
                "or choose another --out"
            )
    else:
        import shutil

        for t in found:
            (shutil.rmtree if (path / t).is_dir() else os.remove)(path / t)
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise OutputError(f"--out {path}: cannot be created ({err.strerror}); choose another folder") from err
    return path


def _clean(obj):
    if isinstance(obj, dict):
        return {k: _clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_clean(v) for v in obj]
    if isinstance(obj, (np.floating, float)):
        v = float(obj)
        return v if math.isfinite(v) else None
    if isinstance(obj, np.integer):
        return int(obj)
    return obj


def write_json(path: Path, data: dict) -> None:
    """Write JSON atomically (temporary file, then rename); non-finite numbers become null."""
    tmp = path.with_suffix(path.suffix + ".tmp")
    tmp.write_text(json.dumps(_clean(data), indent=2) + "\n")
    os.replace(tmp, path)


def write_rows(
    path: Path, rows: list[dict], fields: list[str] | None = None, empty_fields: tuple[str, ...] = ()
) -> Path:
    """Write rows of dicts as CSV, atomically (temporary file, then rename).

    The columns are ``fields``, or else every key any row has, in order of first appearance
    (``empty_fields`` when there are no rows); a row without a column leaves it empty."""
    import csv

    names = (
        list(fields) if fields is not None else (list(dict.fromkeys(k for r in rows for k in r)) or list(empty_fields))
    )
    tmp = path.with_suffix(path.suffix + ".tmp")
    with open(tmp, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=names, restval="")
        w.writeheader()
        w.writerows(rows)
    os.replace(tmp, path)
    return path


def write_csv(path: Path, columns: dict[str, np.ndarray]) -> None:
    """Write equal-length columns as CSV with a header line, atomically."""
    names = list(columns)
    data = np.column_stack([np.asarray(columns[k], dtype=float) for k in names])
    tmp = path.with_suffix(path.suffix + ".tmp")
    np.savetxt(tmp, data, delimiter=",", header=",".join(names), comments="", fmt="%.10g")
    os.replace(tmp, path)
