"""The GPU engine's parts, on NVIDIA Warp (the optional extra ``gpu``: ``pip install -e '.[gpu]'``).

:mod:`vibroseed.gpu.laws` compiles the engine's contact laws with Warp from the same source as
the CPU engine (:mod:`vibroseed.engine.contact_laws`); :mod:`vibroseed.gpu.law_check` evaluates
a batch of contacts with either compiler, for the tests and the GPU check. Nothing here is
imported by the CPU engine, and nothing imports Warp until it is asked for
(:func:`require_warp`).
"""

from __future__ import annotations

import importlib

#: The Warp release the GPU parts are tested with (``pyproject.toml``'s extra ``gpu`` pins it).
WARP_VERSION = "1.20.1"
INSTALL_HINT = "install the GPU extra: pip install -e '.[gpu]' (warp-lang " + WARP_VERSION + ")"


class WarpUnavailableError(RuntimeError):
    """NVIDIA Warp is not installed, or not the tested release; the message says what to install."""


def require_warp():
    """The ``warp`` module, initialised without its greeting, or a :class:`WarpUnavailableError`
    naming the install command."""
    try:
        wp = importlib.import_module("warp")
    except ImportError as exc:
        raise WarpUnavailableError(f"NVIDIA Warp is not installed; {INSTALL_HINT}") from exc
    if wp.__version__ != WARP_VERSION:
        raise WarpUnavailableError(
            f"NVIDIA Warp {wp.__version__} is installed, the GPU parts are tested with {WARP_VERSION}; {INSTALL_HINT}"
        )
    wp.config.log_level = wp.LOG_WARNING  # no greeting, no line per module loaded; warnings still shown
    wp.init()
    return wp
