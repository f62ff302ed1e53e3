"""The DEM core: state arrays, neighbour search, force kernels, integration, tray motion.

Compiled (numba) kernels live only in this package; everything else in
vibroseed orchestrates them from Python.
"""

import hashlib
import os
from pathlib import Path

import numba


def _isolate_kernel_cache() -> None:
    """Give each version of the kernel sources its own numba cache folder.

    numba invalidates a cached function only when its *own* file changes, not
    when a kernel it calls (in another module) does; a stale cache can then
    crash. Keying the folder by a hash of all engine sources avoids that. A
    user-set NUMBA_CACHE_DIR is respected.
    """
    if os.environ.get("NUMBA_CACHE_DIR"):
        return
    digest = hashlib.sha1()
    for f in sorted(Path(__file__).parent.glob("*.py")):
        digest.update(f.read_bytes())
    base = Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "vibroseed"
    numba.config.CACHE_DIR = str(base / f"numba-{digest.hexdigest()[:12]}")


_isolate_kernel_cache()

from . import params  # noqa: E402
from .plate import PlateDescription  # noqa: E402
from .system import Engine, SimulationError, StateLayoutError  # noqa: E402
from .tray import DynamicTray, SineTray, StaticTray, tray_kinematics  # noqa: E402

__all__ = [
    "DynamicTray",
    "Engine",
    "PlateDescription",
    "SimulationError",
    "StateLayoutError",
    "SineTray",
    "StaticTray",
    "params",
    "tray_kinematics",
]
