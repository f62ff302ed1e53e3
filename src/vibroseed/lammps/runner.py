"""Finding and running LAMMPS: the executable, its GRANULAR styles, the command line (MPI), a
deck's run with progress, and its log parsed (thermo tables, timed loops)."""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import time
from pathlib import Path

DECK_NAME = "in.vibroseed"
DATA_NAME = "seeds.data"
PLAN_NAME = "deck.json"
LOG_NAME = "log.lammps"
EXECUTABLES = ("lmp", "lmp_serial", "lmp_mpi")
ENV_EXECUTABLE = "VIBROSEED_LAMMPS"
INSTALL_HINT = "install it with 'apt-get install -y lammps' (Debian's build includes GRANULAR)"
#: Styles the deck uses; ``lmp -h`` must list them all.
REQUIRED_STYLES = {"atom": "sphere", "pair": "granular", "fix": ("wall/gran", "nve/sphere", "gravity")}


class LammpsError(RuntimeError):
    """LAMMPS missing, unsuitable, failing, or a scenario the bridge cannot express."""


# ---------------------------------------------------------------------------
# finding LAMMPS


def find_lammps(exe: str | None = None) -> str:
    """Path of the LAMMPS executable: ``exe``, else ``$VIBROSEED_LAMMPS``, else the first of
    ``lmp``, ``lmp_serial``, ``lmp_mpi`` on PATH."""
    wanted = exe or os.environ.get(ENV_EXECUTABLE)
    if wanted:
        path = shutil.which(wanted)
        if path is None:
            src = "--lammps" if exe else f"${ENV_EXECUTABLE}"
            raise LammpsError(f"{src} = {wanted!r}: no such executable; {INSTALL_HINT}")
        return path
    for name in EXECUTABLES:
        path = shutil.which(name)
        if path:
            return path
    raise LammpsError(
        f"LAMMPS not found: none of {', '.join(EXECUTABLES)} is on PATH (or set "
        f"${ENV_EXECUTABLE} to its path); {INSTALL_HINT}"
    )


def lammps_info(exe: str) -> dict:
    """Version, installed packages and the styles the deck needs, from ``exe -h``."""
    try:
        out = subprocess.run([exe, "-h"], capture_output=True, text=True, timeout=60, env=lammps_env()).stdout
    except (OSError, subprocess.TimeoutExpired) as err:
        raise LammpsError(f"LAMMPS executable {exe!r} does not run: {err}") from None
    m = re.search(r"LAMMPS\s*-\s*(.+?)\n", out) or re.search(r"Simulator\s*-\s*(.+?)\n", out)
    version = m.group(1).strip() if m else "unknown"
    pk = re.search(r"Installed packages:\s*\n\s*\n(.*?)\n\s*\n", out, re.S)
    packages = pk.group(1).split() if pk else []

    def styles(title: str) -> set[str]:
        sec = re.search(rf"\* {title} styles:?\s*\n\s*\n(.*?)\n\s*\n", out, re.S)
        return set(sec.group(1).split()) if sec else set()

    return {
        "executable": exe,
        "version": version,
        "packages": packages,
        "atom_styles": styles("Atom"),
        "pair_styles": styles("Pair"),
        "fix_styles": styles("Fix"),
    }


def require_granular(exe: str) -> dict:
    """``lammps_info`` of ``exe``, or a :class:`LammpsError` naming what is missing."""
    info = lammps_info(exe)
    missing = []
    if "GRANULAR" not in info["packages"]:
        missing.append("package GRANULAR")
    if REQUIRED_STYLES["atom"] not in info["atom_styles"]:
        missing.append("atom_style sphere")
    if REQUIRED_STYLES["pair"] not in info["pair_styles"]:
        missing.append("pair_style granular")
    missing += [f"fix {f}" for f in REQUIRED_STYLES["fix"] if f not in info["fix_styles"]]
    if missing:
        raise LammpsError(
            f"LAMMPS at {exe} ({info['version']}) lacks {', '.join(missing)} (installed packages: "
            f"{' '.join(info['packages']) or 'none listed'}); the bridge needs the GRANULAR package: "
            f"{INSTALL_HINT}, or build LAMMPS with -D PKG_GRANULAR=on"
        )
    return info


def lammps_env() -> dict:
    env = dict(os.environ)
    env.setdefault("OMP_NUM_THREADS", "1")
    # Open MPI refuses to start as root (containers, CI) unless told it may
    env.setdefault("OMPI_ALLOW_RUN_AS_ROOT", "1")
    env.setdefault("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1")
    # ... and more ranks than it counts cores on a small CI machine
    env.setdefault("OMPI_MCA_rmaps_base_oversubscribe", "1")
    return env


def lammps_command(
    deck_dir: Path, mpi: int | None = None, exe: str | None = None, log_name: str = LOG_NAME
) -> list[str]:
    """The command line that runs ``deck_dir/in.vibroseed`` (``mpirun -np N`` for ``mpi``)."""
    lmp = find_lammps(exe)
    cmd = [lmp, "-in", DECK_NAME, "-log", log_name, "-screen", "none", "-nocite"]
    if mpi is not None:
        if mpi < 1:
            raise LammpsError(f"--mpi {mpi}: must be >= 1 MPI ranks")
        launcher = shutil.which("mpirun") or shutil.which("mpiexec")
        if launcher is None:
            raise LammpsError(
                f"--mpi {mpi}: neither mpirun nor mpiexec is on PATH (install Open MPI: "
                "apt-get install -y openmpi-bin, which 'apt-get install lammps' brings)"
            )
        cmd = [launcher, "-np", str(mpi), *cmd]
    return cmd


# ---------------------------------------------------------------------------
# the deck


_LOOP = re.compile(r"^Loop time of (\S+) on (\d+) procs for (\d+) steps with (\d+) atoms")


def parse_log(text: str) -> dict:
    """Thermo blocks (header, rows), ``VIBROSEED`` markers (in order) and Loop times of a log."""
    blocks, markers, loops = [], [], []
    cur = None
    for line in text.splitlines():
        if line.startswith("VIBROSEED "):
            markers.append((len(blocks), line[len("VIBROSEED ") :].strip()))
            continue
        m = _LOOP.match(line)
        if m:
            loops.append(
                {
                    "seconds": float(m.group(1)),
                    "procs": int(m.group(2)),
                    "steps": int(m.group(3)),
                    "atoms": int(m.group(4)),
                    "after_block": len(blocks),
                }
            )
            cur = None
            continue
        parts = line.split()
        if parts and parts[0] == "Step":
            cur = {"header": parts, "rows": []}
            blocks.append(cur)
            continue
        if cur is not None and parts:
            try:
                cur["rows"].append([float(x) for x in parts])
            except ValueError:
                if not line.startswith("WARNING"):  # a warning may interrupt a block's rows
                    cur = None
    return {"blocks": blocks, "markers": markers, "loops": loops}


def log_marker(log: dict, word: str) -> tuple[int, dict]:
    for idx, text in log["markers"]:
        parts = text.split()
        if parts and " ".join(parts[:2]).startswith(word):
            vals = {}
            for k in range(len(parts) - 1):
                try:
                    vals[parts[k]] = float(parts[k + 1])
                except ValueError:
                    pass
            return idx, vals
    raise KeyError(word)


def timed_loops(log_text: str) -> list[dict]:
    """The Loop-time records of a benchmark deck's timed runs (after its marker)."""
    log = parse_log(log_text)
    try:
        start, _ = log_marker(log, "timed runs")
    except KeyError:
        raise LammpsError("the LAMMPS log has no timed runs (did the deck finish?)") from None
    return [lp for lp in log["loops"] if lp["after_block"] > start]


def run_deck(
    deck_dir: str | Path, mpi: int | None = None, exe: str | None = None, progress=None, timeout: float | None = None
) -> str:
    """Run the deck in ``deck_dir``; returns the log text. ``progress(frac, msg)`` is fed from the log."""
    d = Path(deck_dir)
    require_granular(find_lammps(exe))
    cmd = lammps_command(d, mpi, exe)
    plan = json.loads((d / PLAN_NAME).read_text())
    log_path = d / LOG_NAME
    if log_path.exists():
        log_path.unlink()
    err_path = d / "lammps.stderr"
    t0 = time.perf_counter()
    with open(d / "lammps.stdout", "w") as so, open(err_path, "w") as se:
        proc = subprocess.Popen(cmd, cwd=d, stdout=so, stderr=se, env=lammps_env())
        try:
            while proc.poll() is None:
                time.sleep(0.5)
                if timeout is not None and time.perf_counter() - t0 > timeout:
                    proc.kill()
                    raise LammpsError(f"LAMMPS ran longer than {timeout} s; killed")
                if progress is not None and log_path.exists():
                    _report(log_path, plan, progress)
        except KeyboardInterrupt:
            proc.kill()
            raise
    text = log_path.read_text() if log_path.exists() else ""
    if proc.returncode == 3 and "VIBROSEED unsettled" in text:
        _, vals = log_marker(parse_log(text), "unsettled")
        from vibroseed.engine import SimulationError

        raise SimulationError(
            f"the bed did not settle in LAMMPS within run.settle: kinetic energy per seed "
            f"{vals.get('ke_seed', float('nan')):.3g} J is above {plan['settle_threshold']:.3g} J. "
            "Increase run.settle or run.settle_energy_ratio."
        )
    if proc.returncode != 0:
        errs = [ln for ln in (text + "\n" + err_path.read_text()).splitlines() if "ERROR" in ln]
        raise LammpsError(
            f"LAMMPS ({' '.join(cmd)}) failed with exit status {proc.returncode}"
            + (f": {errs[0].strip()}" if errs else f"; see {log_path} and {err_path}")
        )
    return text


def _report(log_path: Path, plan: dict, progress) -> None:
    try:
        text = log_path.read_text()
    except OSError:
        return
    if "VIBROSEED vibration start" not in text:
        progress(0.0, "LAMMPS: settling")
        return
    tail = text.rsplit("VIBROSEED vibration start", 1)[1]
    rows = sum(1 for ln in tail.splitlines() if ln[:1] == " " and ln.split() and ln.split()[0].isdigit())
    n = max(1, len(plan["sample_steps"]))
    progress(min(1.0, rows / n), f"LAMMPS: sample {rows}/{n}")
