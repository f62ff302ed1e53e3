"""A uniform body force on every seed: the simplest external force provider.

``F`` [N], the same on every seed each step, added to gravity: the in-plane pull of gravity on
a tray tilted by a small angle (``F = m g sin(angle)`` along the slope, with gravity then
``g cos(angle)``), or the drag of a steady, uniform air stream on seeds far from any hole.
With it a seed in flight follows ``x(t) = x0 + v0 t + (F/m - g e_z) t^2 / 2`` exactly (to
rounding), which is how the seam of :mod:`vibroseed.engine.external` is checked
(``tests/test_external.py``). It is also the template of a provider: arrays, one overload,
one registered class.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit, prange
from numba.extending import overload

from .external import ExternalProvider, external_forces, is_arrays_of, register_provider


class BodyForceArrays(NamedTuple):
    """The uniform force and the external arrays it fills."""

    force: np.ndarray  # (3,) the force on every seed [N]
    ext_force: np.ndarray  # (N, 3) [N]
    ext_torque: np.ndarray  # (N, 3) [N m], zero


@njit(cache=True, parallel=True)
def uniform_force(force, ext_force):
    """``ext_force[i] = force`` for every seed i."""
    for i in prange(ext_force.shape[0]):
        ext_force[i, 0] = force[0]
        ext_force[i, 1] = force[1]
        ext_force[i, 2] = force[2]


@overload(external_forces, jit_options={"cache": True})
def _body_force(ext, pos, vel_pred, omega_pred, radius, inv_mass, p, t, tray_z, tray_v, dt_hist, err):
    if not is_arrays_of(ext, BodyForceArrays):
        return None

    def impl(ext, pos, vel_pred, omega_pred, radius, inv_mass, p, t, tray_z, tray_v, dt_hist, err):
        uniform_force(ext.force, ext.ext_force)

    return impl


@register_provider
class BodyForce(ExternalProvider):
    """The force ``force`` = (Fx, Fy, Fz) [N] on each of ``n`` seeds."""

    name = "body_force"

    def __init__(self, n: int, force):
        force = np.array(force, dtype=np.float64)
        if force.shape != (3,) or not np.all(np.isfinite(force)):
            raise ValueError(f"BodyForce: force {force.tolist()} must be three finite numbers [N]")
        self._arrays = BodyForceArrays(force, np.zeros((n, 3)), np.zeros((n, 3)))

    @property
    def arrays(self) -> BodyForceArrays:
        return self._arrays

    def state(self) -> dict[str, np.ndarray]:
        return {"body_force": self._arrays.force.copy(), "body_force_ext": self._arrays.ext_force.copy()}

    @classmethod
    def from_state(cls, st: dict) -> BodyForce:
        prov = cls(len(st["body_force_ext"]), st["body_force"])
        prov._arrays.ext_force[:] = st["body_force_ext"]
        return prov

    def forget(self, seeds: np.ndarray) -> None:
        pass  # nothing of a seed is kept: the force is the same everywhere
