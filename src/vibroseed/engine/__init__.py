"""The DEM core: state arrays, neighbour search, force kernels, integration, tray motion.

Compiled (numba) kernels live in this package and in the external force providers it
compiles into its time loop (:mod:`vibroseed.engine.external`; the suction plate is one);
everything else in vibroseed orchestrates them from Python.
"""

import hashlib
import os
from pathlib import Path

import numba

#: What marks a module outside the engine as compiling kernels into it.
KERNEL_MARKS = (b"@njit", b"@overload", b"numba.extending", b"register_jitable")


def _isolate_kernel_cache() -> None:
    """Give each version of the kernel sources its own numba cache folder.

    numba invalidates a cached function only when its *own* file changes, not
    when a kernel it calls (in another module) does; a stale cache can then
    crash. Keying the folder by a hash of the sources of every module with compiled kernels
    (the engine's, and those of the external force providers it compiles into its time loop,
    :mod:`vibroseed.engine.external`) avoids that. A user-set NUMBA_CACHE_DIR is respected.
    """
    if os.environ.get("NUMBA_CACHE_DIR"):
        return
    digest = hashlib.sha1()
    engine = Path(__file__).parent
    package = engine.parent
    for f in sorted(package.rglob("*.py")):
        text = f.read_bytes()
        # the engine's modules (kernels, and the constants and types they fold in) and any
        # module that compiles a kernel; not those that only set numba's thread count
        if f.parent == engine or any(mark in text for mark in KERNEL_MARKS):
            digest.update(f.relative_to(package).as_posix().encode())
            digest.update(text)
    base = Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "vibroseed"
    numba.config.CACHE_DIR = str(base / f"numba-{digest.hexdigest()[:12]}")


_isolate_kernel_cache()


def compiled_marker(kind: str) -> Path:
    """A file in the kernel cache that marks the kernels of run ``kind`` as compiled and cached
    (touched after its first run): until it exists, a run starts by compiling for 1-2 minutes."""
    return Path(numba.config.CACHE_DIR) / f"compiled-{kind}"


from . import body_force, params  # noqa: E402  (body_force: registers its external force provider)
from .system import Engine, SimulationError, StateLayoutError  # noqa: E402
from .tray import TRAY_MOTIONS, DynamicTray, SineTray, StaticTray  # noqa: E402

__all__ = [
    "DynamicTray",
    "Engine",
    "SimulationError",
    "StateLayoutError",
    "SineTray",
    "StaticTray",
    "TRAY_MOTIONS",
    "body_force",
    "compiled_marker",
    "params",
]
