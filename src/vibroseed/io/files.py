"""Result files: output folders that never lose finished work, CSV and JSON writers."""

from __future__ import annotations

import json
import math
import os
from pathlib import Path

import numpy as np


class OutputError(RuntimeError):
    """An output folder that would overwrite finished results."""


def prepare_out_dir(out: str | Path, marker: str, force: bool = False) -> Path:
    """Create ``out``; refuse when it holds a finished run (``marker`` with status complete)
    unless ``force``."""
    path = Path(out)
    done = path / marker
    if done.is_file() and not force:
        try:
            status = json.loads(done.read_text()).get("status")
        except (json.JSONDecodeError, OSError):
            status = "unreadable"
        if status == "complete":
            raise OutputError(
                f"{path} already holds a finished run ({done}); choose another --out or pass --force to overwrite it"
            )
    path.mkdir(parents=True, exist_ok=True)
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
