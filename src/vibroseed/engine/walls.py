"""Walls as a table: one row per wall, its kind, geometry, contact law and motion.

The force sweep (:mod:`vibroseed.engine.forces`) loops over the rows of the table and asks
:func:`wall_contact` for each seed's overlap with each wall; nothing in the kernels names a
particular wall. Row ``w`` is also the wall's identity: seed i's tangential spring on it is
``wall_xi[w, i]``, bit ``w`` of the seed's wall flags says whether that spring may be set
(so at most :data:`MAX_WALLS` rows), and an overlap error names it by
:func:`~vibroseed.engine.codes.wall_partner`. The tray's box (:func:`tray_walls`) keeps the
order of :mod:`vibroseed.engine.codes` (``WALL_FLOOR``, ``WALL_X0``, ...).

Columns (``WALL_*``):

* ``WALL_KIND``: the geometry: ``PLANE`` (``n . x = offset``, ``n`` the unit normal pointing
  into the tray) or ``FLOOR``, the plane of normal ``+z``, which every bed rests on. When the
  floor is row 0 (as in the tray's box) the sweep evaluates it before the loop over the other
  rows, with the normal's components written as constants (:func:`floor_contact`), which the
  compiler folds into the contact law: the old kernel's code for the one wall of a periodic
  bed (lock-step measurements in ``docs/decisions.md``). A row's kind follows from its normal
  (:meth:`PlaneWall.row`). A new kind is a code, a branch in :func:`wall_contact` and a class
  here with its row.
* ``WALL_NX``, ``WALL_NY``, ``WALL_NZ``, ``WALL_OFFSET`` [m]: the plane with the tray at
  rest at height 0.
* ``WALL_LAW``: where the wall's contact law starts in the parameter vector (a pair-type
  block, :mod:`vibroseed.engine.params`; the tray's floor uses ``SEED_WALL_LAW``, its side
  walls ``SEED_SIDE_WALL_LAW``).
* ``WALL_MOTION``: ``FIXED`` or ``WITH_TRAY`` (carried vertically by the tray: its plane
  shifted by the tray's height, its surface moving at the tray's velocity, its vertical
  force on the seeds part of the tray's load).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from . import params as P
from .codes import MAX_WALLS, WALL_FLOOR, WALL_NAMES, WALL_X0, WALL_XL, WALL_Y0, WALL_YL
from .contact_laws import Index, Real, Table, f64

WALL_KIND, WALL_NX, WALL_NY, WALL_NZ, WALL_OFFSET, WALL_LAW, WALL_MOTION = range(7)
WALL_COLUMNS = 7

#: wall kinds (``WALL_KIND``)
FLOOR = 0
PLANE = 1
#: wall motions (``WALL_MOTION``)
FIXED = 0
WITH_TRAY = 1
#: The codes above as the table holds them (float64): what the GPU engine's compiler binds as
#: float64 constants (:mod:`vibroseed.gpu.laws`; the vocabulary ``Table``, ``Index``, ``Real``,
#: ``f64`` is :mod:`vibroseed.engine.contact_laws`').
FLOAT_CODES = ("FLOOR", "PLANE", "FIXED", "WITH_TRAY")


@njit(cache=True, error_model="numpy", inline="always")
def floor_contact(walls: Table, w: Index, z: Real, r: Real, tray_z: Real, tray_vz: Real):
    """A seed of radius ``r`` [m] at height ``z`` [m] against the ``FLOOR`` row ``w`` (the plane
    ``z = offset``, raised by ``tray_z`` [m] when it moves with the tray, moving then at
    ``tray_vz`` [m/s]): the overlap ``delta = r - (z - offset)`` [m] and the floor's vertical
    velocity [m/s]; the normal is ``e_z``."""
    if walls[w, WALL_MOTION] == WITH_TRAY:
        return r - (z - (walls[w, WALL_OFFSET] + tray_z)), tray_vz
    return r - (z - walls[w, WALL_OFFSET]), f64(0.0)


@njit(cache=True, error_model="numpy", inline="always")
def wall_contact(walls: Table, w: Index, x: Real, y: Real, z: Real, r: Real, tray_z: Real, tray_vz: Real):
    """A seed of radius ``r`` [m] centred at ``(x, y, z)`` [m] against wall row ``w``, the tray
    at height ``tray_z`` [m] moving at ``tray_vz`` [m/s].

    Returns ``(nx, ny, nz, delta, vz)``: the unit normal from the wall to the seed, the
    overlap ``delta`` [m] (positive in contact) and the wall surface's vertical velocity
    [m/s]. A plane: ``delta = r - (n . x - offset)``, its offset raised by ``nz tray_z`` when
    it moves with the tray (exact for the tray's axis-aligned walls: products with 0 and 1
    are exact, so the overlap is the plain ``r - (z - tray_z)`` or ``r - (length - x)``).
    """
    nx = walls[w, WALL_NX]
    ny = walls[w, WALL_NY]
    nz = walls[w, WALL_NZ]
    lifted = walls[w, WALL_MOTION] == WITH_TRAY
    offset = walls[w, WALL_OFFSET] + nz * tray_z if lifted else walls[w, WALL_OFFSET]
    delta = f64(-1.0)  # an unknown kind touches nothing (the table is checked when it is built)
    if walls[w, WALL_KIND] == PLANE or walls[w, WALL_KIND] == FLOOR:
        delta = r - ((nx * x + ny * y + nz * z) - offset)
    return nx, ny, nz, delta, tray_vz if lifted else f64(0.0)


@dataclass(frozen=True)
class PlaneWall:
    """A plane wall ``n . x = offset`` [m] (``normal`` a unit vector into the tray), touched
    through the contact law starting at ``law`` in the parameter vector, fixed or carried
    by the tray (``moves_with_tray``); ``name`` is how messages call it."""

    normal: tuple[float, float, float]
    offset: float
    name: str
    law: int = P.SEED_WALL_LAW
    moves_with_tray: bool = True

    def __post_init__(self):
        if not np.isclose(np.linalg.norm(self.normal), 1.0, rtol=0.0, atol=1e-12):
            raise ValueError(f"wall {self.name!r}: normal {self.normal} must be a unit vector")
        if self.law not in P.LAW_STARTS:
            raise ValueError(f"wall {self.name!r}: law {self.law} is not the start of a pair type's law")

    def row(self) -> np.ndarray:
        """The wall's row of the table."""
        r = np.zeros(WALL_COLUMNS)
        r[WALL_KIND] = FLOOR if tuple(self.normal) == (0.0, 0.0, 1.0) else PLANE
        r[[WALL_NX, WALL_NY, WALL_NZ]] = self.normal
        r[WALL_OFFSET] = self.offset
        r[WALL_LAW] = self.law
        r[WALL_MOTION] = WITH_TRAY if self.moves_with_tray else FIXED
        return r


def tray_walls(lx: float, ly: float, periodic: bool) -> list[PlaneWall]:
    """The tray's walls, carried by the tray: its floor ``z = 0`` and, unless the sides are
    periodic, the side walls ``x = 0``, ``x = lx``, ``y = 0``, ``y = ly`` [m] (normals inwards),
    in the order of the ``WALL_*`` identities."""
    walls = [PlaneWall((0.0, 0.0, 1.0), 0.0, WALL_NAMES[WALL_FLOOR])]
    if not periodic:
        walls += [
            PlaneWall((1.0, 0.0, 0.0), 0.0, WALL_NAMES[WALL_X0], law=P.SEED_SIDE_WALL_LAW),
            PlaneWall((-1.0, 0.0, 0.0), -lx, WALL_NAMES[WALL_XL], law=P.SEED_SIDE_WALL_LAW),
            PlaneWall((0.0, 1.0, 0.0), 0.0, WALL_NAMES[WALL_Y0], law=P.SEED_SIDE_WALL_LAW),
            PlaneWall((0.0, -1.0, 0.0), -ly, WALL_NAMES[WALL_YL], law=P.SEED_SIDE_WALL_LAW),
        ]
    return walls


def wall_table(walls: list[PlaneWall]) -> np.ndarray:
    """The table the kernels take, one row per wall (at least one, at most :data:`MAX_WALLS`)."""
    if not 1 <= len(walls) <= MAX_WALLS:
        raise ValueError(f"{len(walls)} walls: the engine takes 1 to {MAX_WALLS}")
    return np.ascontiguousarray(np.array([w.row() for w in walls]))
