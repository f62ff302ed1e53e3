"""Named slots and codes the kernels report through: the status vector ``err``, its error
codes, and the identities of the walls (the suction plate included) a seed can touch.

The kernels write ``err`` (``int64``, :data:`ERR_SIZE` slots) and
:meth:`vibroseed.engine.Engine._check` turns it into a :class:`~vibroseed.engine.SimulationError`
whose message says what to change. A wall contact is reported in the partner slot as
:func:`wall_partner` of the wall's identity (negative, so it never collides with a seed index).
"""

from __future__ import annotations

from numba import njit

# -- slots of ``err`` -----------------------------------------------------------------------
ERR_CODE = 0  # the first trouble found this call (one of the codes below), 0 for none
ERR_SEED = 1  # the seed involved
ERR_PARTNER = 2  # its partner: a seed index >= 0, or wall_partner(wall) < 0
REBUILD_DUE = 3  # 1: the neighbour list must be rebuilt before the next force evaluation
ERR_RESERVED = 4  # unused (kept so saved states keep their layout)
REBUILDS = 5  # rebuilds made while stepping
ERR_SIZE = 6

# -- codes in ``err[ERR_CODE]`` ----------------------------------------------------------
ERR_NONE = 0
ERR_OVERLAP = 1  # an overlap beyond run.max_overlap
ERR_NAN = 2  # a non-finite position or velocity
ERR_RUNAWAY = 3  # a seed would move more than half the skin in one step
ERR_MESH = 4  # a seed touches more mesh features at once than the mesh kernel holds
ERR_ESCAPED = 5  # a seed fell through a mesh tray (below its lowest point)

# -- wall identities: the rows of the wall table (:mod:`vibroseed.engine.walls`) ----------------
# the tray's box, in this order; the slots of the per-seed wall springs are the rows
WALL_FLOOR = 0  # the tray's floor, normal +z
WALL_X0 = 1  # the side wall x = 0, normal +x
WALL_XL = 2  # the side wall x = length, normal -x
WALL_Y0 = 3  # the side wall y = 0, normal +y
WALL_YL = 4  # the side wall y = width, normal -y
N_WALLS = 5  # the tray's walls (a spring slot per seed each)
MAX_WALLS = 8  # rows of the wall table at most (a seed's wall flags are one byte)
WALL_PLATE = MAX_WALLS  # the suction plate, not a row (its springs are the plate's own)
WALL_MESH = MAX_WALLS + 1  # a triangle-mesh wall (engine.mesh_walls; its springs are the meshes' own)

#: What the messages call each wall.
WALL_NAMES = {
    WALL_FLOOR: "the floor",
    WALL_X0: "the wall x = 0",
    WALL_XL: "the wall x = length",
    WALL_Y0: "the wall y = 0",
    WALL_YL: "the wall y = width",
    WALL_PLATE: "the suction plate",
    WALL_MESH: "a mesh wall",
}


@njit(cache=True, inline="always")
def wall_partner(wall):
    """The partner code ``-1 - wall`` of a wall in ``err[ERR_PARTNER]`` (negative: never a seed)."""
    return -1 - wall


def wall_of_partner(partner: int) -> int:
    """The wall identity behind a negative partner code (inverse of :func:`wall_partner`)."""
    return -1 - partner
