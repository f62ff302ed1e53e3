"""The DEM core: state arrays, neighbour search, force kernels, integration, tray motion.

Compiled (numba) kernels live only in this package; everything else in
vibroseed orchestrates them from Python.
"""

from . import params
from .system import Engine, SimulationError
from .tray import SineTray, StaticTray, tray_kinematics

__all__ = ["Engine", "SimulationError", "SineTray", "StaticTray", "params", "tray_kinematics"]
