"""The containers the compiled kernels take: named tuples of arrays, built in one place each
(:class:`vibroseed.engine.Engine`'s ``_seeds`` and ``_nl``; an external force provider's arrays
are its own, :mod:`vibroseed.engine.external`).

numba compiles a named tuple like a plain one (a struct of array descriptors); kernels read
its fields by name (``nl.flags``), never by position. Only the serial drivers
(:mod:`vibroseed.engine.integrate`) take the containers; they pass the arrays one by one to
the parallel kernels, which pass them one by one to their inlined helpers. In numba 0.68 a
parallel kernel that unpacks a tuple of arrays (in its body or in an inlined helper) and
writes through them inside ``prange`` loses the writes (``tests/test_numba_pitfalls.py``
keeps both the pitfall and the engine's pattern under test).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np


class SeedArrays(NamedTuple):
    """Per-seed state (structure of arrays; vectors ``(N, 3)``, SI units)."""

    pos: np.ndarray  # centre [m]
    vel: np.ndarray  # velocity [m/s]
    omega: np.ndarray  # angular velocity [rad/s]
    vel_pred: np.ndarray  # predicted end-of-step velocity for the dashpots [m/s]
    omega_pred: np.ndarray  # predicted end-of-step angular velocity [rad/s]
    radius: np.ndarray  # (N,) [m]
    inv_mass: np.ndarray  # (N,) [1/kg]
    inv_inertia: np.ndarray  # (N,) [1/(kg m^2)]
    force: np.ndarray  # total force of the last step of a call [N]
    torque: np.ndarray  # total torque then [N m]
    floor_fz: np.ndarray  # (N,) vertical force of the tray on the seed [N]
    wall_xi: np.ndarray  # (N_WALLS, N, 3) tangential springs on the tray walls [m]


class NeighbourList(NamedTuple):
    """The packed Verlet list (:mod:`vibroseed.engine.neighbors`) and the scratch of its builds
    and of the force sweep."""

    up_start: np.ndarray  # (N + 1,) row starts of the upper rows (partners j > i)
    up_j: np.ndarray  # partner of each slot
    slot_on: np.ndarray  # 1 while the slot's pair is in contact
    contact: np.ndarray  # (slots, C_COLUMNS) spring and this step's force of each pair
    lo_start: np.ndarray  # (N + 1,) row starts of the lower rows
    lo_slot: np.ndarray  # slots of each seed's partners i < j, increasing i
    pos_build: np.ndarray  # (N, 3) positions at the last build [m]
    nbr_new: np.ndarray  # build scratch: rows of capacity + 1 partners
    nup_new: np.ndarray  # build scratch: row lengths
    start_new: np.ndarray  # build scratch: new row starts
    j_new: np.ndarray  # build scratch: new partners
    on_new: np.ndarray  # build scratch: new contact flags
    xi_new: np.ndarray  # build scratch: new springs
    scratch: np.ndarray  # (N,) the sweep's deferred seeds; a build's row counts
    boxes: np.ndarray  # (2 threads, BOX_SIZE) the sweep's boxes of displacements [m]
    flags: np.ndarray  # (2, N) uint8: forces.LOWER and forces.WALLS
    records: tuple  # layout marker, neighbors.ShortRecords or RollingRecords: a type the kernels compile for
