"""Finding and running OpenFOAM: its executables and environment, a case's mesh and solver run
with progress, and the checks that the mesh is sound and the solution converged."""

from __future__ import annotations

import math
import os
import re
import shutil
import subprocess
from collections.abc import Callable
from pathlib import Path

INSTALL_HINT = "install it with 'apt-get install -y openfoam' (Debian's OpenFOAM, v1912 or later)"
#: where Debian's package keeps OpenFOAM's etc/ (its controlDict, cellModels); the tools need
#: ``WM_PROJECT_DIR`` to find it when OpenFOAM's bashrc was not sourced
DEBIAN_PROJECT_DIR = Path("/usr/share/openfoam")
TOOLS = ("blockMesh", "checkMesh", "simpleFoam")


class OpenFoamError(RuntimeError):
    """OpenFOAM missing or failing, a mesh it rejects, or a solution that did not converge."""


def find_openfoam() -> dict[str, str]:
    """Paths of the OpenFOAM tools vibroseed runs, or an :class:`OpenFoamError` naming the
    package to install."""
    found = {t: shutil.which(t) for t in TOOLS}
    missing = [t for t, p in found.items() if p is None]
    if missing:
        raise OpenFoamError(f"OpenFOAM not found: {', '.join(missing)} not on PATH; {INSTALL_HINT}")
    return {t: str(p) for t, p in found.items()}


def openfoam_env() -> dict[str, str]:
    """The environment for OpenFOAM's tools: this one, with ``WM_PROJECT_DIR`` set to Debian's
    location when unset; one thread (the cases are small and run one at a time)."""
    env = dict(os.environ)
    if "WM_PROJECT_DIR" not in env and (DEBIAN_PROJECT_DIR / "etc" / "controlDict").is_file():
        env["WM_PROJECT_DIR"] = str(DEBIAN_PROJECT_DIR)
    env.setdefault("OMP_NUM_THREADS", "1")
    return env


def openfoam_version() -> str:
    """OpenFOAM's version as its tools print it (``Build  : ...``), or ``unknown``."""
    tools = find_openfoam()
    try:
        out = subprocess.run(
            [tools["blockMesh"], "-help"], capture_output=True, text=True, timeout=60, env=openfoam_env()
        ).stdout
    except (OSError, subprocess.TimeoutExpired):
        return "unknown"
    # Debian's build prints "Using: OpenFOAM- (1912)" and "Build: (patch=200626)"
    using = re.search(r"Using:\s*OpenFOAM-(\S*)\s*(\(\S+\))?", out)
    build = re.search(r"Build:?\s*(.+)", out)
    parts = [using.group(1) or (using.group(2) or "").strip("()")] if using else []
    if build:
        parts.append(build.group(1).strip())
    return " ".join(p for p in parts if p) or "unknown"


def run_tool(
    tool: str, case: Path, log_name: str, on_line: Callable[[str], None] | None = None, timeout: float = 3600.0
) -> str:
    """Run one OpenFOAM tool on ``case``, its output to ``case/log_name``; returns the log.
    A failure is an :class:`OpenFoamError` with the log's last lines."""
    exe = find_openfoam().get(tool) or shutil.which(tool)
    if exe is None:
        raise OpenFoamError(f"OpenFOAM's {tool} not found on PATH; {INSTALL_HINT}")
    log_path = case / log_name
    lines: list[str] = []
    with open(log_path, "w") as log:
        proc = subprocess.Popen(
            [exe, "-case", str(case)],
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
            env=openfoam_env(),
        )
        try:
            assert proc.stdout is not None
            for line in proc.stdout:
                log.write(line)
                lines.append(line)
                if on_line is not None:
                    on_line(line)
            rc = proc.wait(timeout=timeout)
        except BaseException:
            proc.kill()
            proc.wait()
            raise
    text = "".join(lines)
    if rc != 0 or "FOAM FATAL" in text:
        tail = "".join(lines[-25:])
        raise OpenFoamError(f"{tool} failed (exit {rc}) on {case}; see {log_path}. Its last lines:\n{tail}")
    return text


def check_mesh(case: Path) -> dict[str, float]:
    """``checkMesh`` on the case: its cell count and quality figures; a mesh that fails the
    check is an :class:`OpenFoamError` with the failed checks."""
    text = run_tool("checkMesh", case, "log.checkMesh")
    if "Mesh OK." not in text:
        failed = [ln.strip() for ln in text.splitlines() if ln.strip().startswith("***")]
        raise OpenFoamError(f"checkMesh rejects the mesh of {case}: " + "; ".join(failed or ["see log.checkMesh"]))

    def number(pattern: str) -> float:
        m = re.search(pattern, text)
        return float(m.group(1)) if m else math.nan

    return {
        "cells": number(r"cells:\s+(\d+)"),
        "max_non_orthogonality": number(r"non-orthogonality Max:\s*([\d.eE+-]+)"),
        "max_skewness": number(r"Max skewness = ([\d.eE+-]+)"),
        "max_aspect_ratio": number(r"Max aspect ratio = ([\d.eE+-]+)"),
    }
