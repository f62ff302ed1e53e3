"""Space and bodies, each defined once: the periodic minimum image, the solid sphere's moment
of inertia and standard gravity (jax-md's ``space``).

The scalar :func:`minimum_image` is what the kernels inline; :func:`minimum_image_array` is
its numpy form for analyses outside the kernels. Both map a separation to the image nearest
zero for separations within one period of the bed's periodic sides.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .contact_laws import Real, f64

#: Standard gravity [m/s^2] (the scenario's default ``g``; the kernels take g as a parameter).
STANDARD_GRAVITY = 9.81


@njit(cache=True, error_model="numpy", inline="always")
def minimum_image(dx: Real, dy: Real, lx: Real, ly: Real):
    """The periodic image of a separation ``(dx, dy)`` [m] nearest to zero, for separations
    within one period (positions wrapped at the last rebuild; a listed pair's separation changed by
    less than a skin since, though the pair may have travelled far). ``lx``, ``ly``: periods [m]."""
    if dx > f64(0.5) * lx:
        dx -= lx
    elif dx < f64(-0.5) * lx:
        dx += lx
    if dy > f64(0.5) * ly:
        dy -= ly
    elif dy < f64(-0.5) * ly:
        dy += ly
    return dx, dy


def minimum_image_array(d: np.ndarray, lx: float, ly: float) -> np.ndarray:
    """Separations ``d[..., 0:3]`` [m] turned, in place and returned, into their periodic images
    nearest zero along x and y (periods ``lx``, ``ly`` [m]): ``d - L round(d / L)``."""
    d[..., 0] -= lx * np.round(d[..., 0] / lx)
    d[..., 1] -= ly * np.round(d[..., 1] / ly)
    return d


#: ``I = SPHERE_INERTIA_FACTOR m r^2`` of a solid sphere.
SPHERE_INERTIA_FACTOR = 0.4


def sphere_inertia(mass, radius):
    """Moment of inertia of a solid sphere, ``I = 2/5 m r^2`` [kg m^2] (mass [kg], radius [m])."""
    return SPHERE_INERTIA_FACTOR * mass * radius**2
