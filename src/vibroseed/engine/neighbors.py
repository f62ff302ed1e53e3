"""Verlet neighbour lists with a skin, built from a cell list in O(N), stored packed.

A build finds, for each seed ``i``, every seed ``j > i`` whose surface was
closer than ``skin`` when the list was built. The pairs are kept in *slots*,
packed row after row in seed order (CSR layout, no unused slots): row ``i``
is ``s in [up_start[i], up_start[i + 1])``, with partner ``up_j[s]``, the
contact flag ``slot_on[s]`` and the record ``contact[s]`` (columns ``C_*``:
the pair's one tangential spring, then the force on i and ``n x f`` of the
current step). So one step reads a seed's pairs, springs and results as one
stream through memory, in the order the seeds are swept. The *lower* rows
list, for each seed ``j``, the slots of its partners ``i < j``:
``lo_slot[lo_start[j]:lo_start[j + 1]]``, in increasing ``i``, so a
contact evaluated once, by the lower-numbered seed, is gathered by the other
seed's own thread without write races.

A build (:func:`build_upper_rows`, then :func:`row_starts`,
:func:`adopt_upper_rows` and :func:`fill_lower_rows`) searches the cells
only for higher-numbered partners, so each pair is tested once, into rows of
a fixed capacity (scratch); those are packed, carrying each pair's contact
state, and transposed into the lower rows in one serial pass, in a fixed
order (the same list for any thread count). A row beyond the capacity, or
more pairs than the slot arrays hold, is reported before anything is
changed; the caller grows the arrays and builds again, so no contact is ever
dropped.

Cells are at least ``2 r_max + skin`` wide; in z the grid spans the bed's
current extent. Periodic sides need three cells per side (validated by the
scenario).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit, prange, types
from numba.extending import intrinsic

from .space import minimum_image, minimum_image_array

#: Most cells along z; seeds above are folded into the top cell (still exact,
#: only slower), so a seed tossed far up cannot blow up memory.
MAX_CELLS_Z = 4096
#: The grid has at most ``CELLS_PER_SEED`` cells per seed plus ``CELLS_SPARE`` (memory linear
#: in the seeds): a sparse bed on a large tray gets fewer, larger columns (at least three per
#: side where the tray has three cells; still exact, only slower), and z at most
#: ``max(MIN_CELLS_Z, budget / columns)`` cells. A bed of a layer or more never reaches it.
CELLS_PER_SEED = 64
CELLS_SPARE = 1024
MIN_CELLS_Z = 64
#: Columns of a slot's record in ``contact``: the pair's tangential spring [m] (three
#: columns from ``C_XI``), then the result of the current step, the force on the
#: lower-numbered seed i [N] and ``n x f`` [N] (``n`` the unit normal from j to i).
#: When a law has rolling resistance the record has ``C_COLUMNS_ROLLING`` columns: also the
#: pair's rolling spring [m] (from ``C_XR``) and the rolling torque on i [N m] (``C_MX``...; on j
#: it is the negative). Without, the record stays as short, so a bed without rolling streams
#: no more bytes.
C_XI = 0
C_FX, C_FY, C_FZ, C_CX, C_CY, C_CZ = 3, 4, 5, 6, 7, 8
C_COLUMNS = 9
C_XR = 9
C_MX, C_MY, C_MZ = 12, 13, 14
C_COLUMNS_ROLLING = 15
#: Columns of a spring on a wall (``wall_xi[w, i]``) or the plate: the tangential spring, and
#: with rolling resistance the rolling spring from ``XI_ROLLING``.
XI_COLUMNS = 3
XI_ROLLING = 3
XI_COLUMNS_ROLLING = 6


class ShortRecords(NamedTuple):
    """The records' layout, as a type the force kernels are compiled for: no law has rolling
    resistance, so the contact records have ``C_COLUMNS`` columns and the wall springs
    ``XI_COLUMNS``. The kernels compiled for it hold no rolling code at all (:func:`rolls`)."""

    columns: int  # C_COLUMNS


class RollingRecords(NamedTuple):
    """The records' layout when some law has rolling resistance: ``C_COLUMNS_ROLLING`` columns in
    the contact records, ``XI_COLUMNS_ROLLING`` in the wall springs."""

    columns: int  # C_COLUMNS_ROLLING


def record_layout(rolling: bool) -> ShortRecords | RollingRecords:
    """The layout marker of an engine whose laws have (``rolling``) or have not rolling resistance."""
    return RollingRecords(C_COLUMNS_ROLLING) if rolling else ShortRecords(C_COLUMNS)


@intrinsic
def rolls(typingctx, records):
    """Whether the records carry rolling columns, as a constant of the compiled code: True for
    :class:`RollingRecords`, False for :class:`ShortRecords`, decided by the marker's *type* when
    a kernel is compiled (like an external provider's arrays, :mod:`vibroseed.engine.external`).
    The compiler drops the branches it guards, so a bed without rolling resistance runs kernels
    with no trace of it. Call it where the flag is used (inside a ``prange`` body, not before it:
    a value computed outside reaches the loop's outlined body as a run-time argument)."""
    if not (isinstance(records, types.BaseNamedTuple) and records.instance_class in (ShortRecords, RollingRecords)):
        return None
    on = records.instance_class is RollingRecords
    sig = types.boolean(records)

    def codegen(context, builder, signature, args):
        return context.get_constant(types.boolean, on)

    return sig, codegen


@njit(cache=True, error_model="numpy")
def _cell_of(x, y, z, zmin, csx, csy, csz, nx, ny, nz):
    cx = int(x / csx)
    cy = int(y / csy)
    cz = int((z - zmin) / csz)
    cx = min(max(cx, 0), nx - 1)
    cy = min(max(cy, 0), ny - 1)
    cz = min(max(cz, 0), nz - 1)
    return cx, cy, cz


@njit(cache=True, error_model="numpy")
def wrap_positions(pos, lx, ly):
    """Map x, y into [0, L) (periodic sides)."""
    for i in range(pos.shape[0]):
        pos[i, 0] -= lx * np.floor(pos[i, 0] / lx)
        pos[i, 1] -= ly * np.floor(pos[i, 1] / ly)
        if pos[i, 0] >= lx:
            pos[i, 0] = 0.0
        if pos[i, 1] >= ly:
            pos[i, 1] = 0.0


@njit(cache=True, error_model="numpy")
def _bin(pos, radius, lx, ly, skin):
    """Counting sort of the seeds into cells: the grid, each seed's cell (its number and its
    three indices) and ``order`` (seeds by cell, by index within).

    Cells are numbered x-major, ``c = (cx ny + cy) nz + cz``, like the seeds (in
    slabs along x), and so that the three cells of a column in z are adjacent.
    """
    n = pos.shape[0]
    rmax = 0.0
    zmin = np.inf
    zmax = -np.inf
    for i in range(n):
        rmax = max(rmax, radius[i])
        zmin = min(zmin, pos[i, 2])
        zmax = max(zmax, pos[i, 2])
    cut = 2.0 * rmax + skin
    nx = max(1, int(lx / cut))
    ny = max(1, int(ly / cut))
    budget = CELLS_PER_SEED * n + CELLS_SPARE
    if nx * ny > budget:
        shrink = np.sqrt(nx * ny / budget)
        nx = max(min(nx, 3), int(nx / shrink))
        ny = max(min(ny, 3), int(ny / shrink))
    nz_cap = min(MAX_CELLS_Z, max(MIN_CELLS_Z, budget // (nx * ny)))
    nz = min(max(1, int((zmax - zmin) / cut) + 1), nz_cap)
    csx = lx / nx
    csy = ly / ny
    csz = cut
    ncell = nx * ny * nz
    cell = np.empty(n, dtype=np.int64)
    cxyz = np.empty((n, 3), dtype=np.int64)
    start = np.zeros(ncell + 1, dtype=np.int64)
    for i in range(n):
        cx, cy, cz = _cell_of(pos[i, 0], pos[i, 1], pos[i, 2], zmin, csx, csy, csz, nx, ny, nz)
        c = (cx * ny + cy) * nz + cz
        cell[i] = c
        cxyz[i, 0] = cx
        cxyz[i, 1] = cy
        cxyz[i, 2] = cz
        start[c + 1] += 1
    for c in range(ncell):
        start[c + 1] += start[c]
    fill = start[:-1].copy()
    order = np.empty(n, dtype=np.int64)
    for i in range(n):
        c = cell[i]
        order[fill[c]] = i
        fill[c] += 1
    return nx, ny, nz, cell, cxyz, start, order


@njit(cache=True, error_model="numpy", inline="always")
def _scan_run(a, b, i, xi, yi, zi, ri, cpos, order, wrap, lx, ly, nbr, cap, count):
    """Candidates ``a <= s < b`` (in cell order) for seed i's row; returns the row's new count.

    Branch-free: every candidate is written at the row's end, ``nbr[i, min(count, cap)]``, and
    the count grows by the test's outcome, so a later partner overwrites a candidate that
    failed (column ``cap`` is the spare that takes writes past a full row). A test true for
    about one candidate in eight, taken as a branch, was mispredicted often enough to cost
    a large part of the build (``docs/decisions.md``). ``wrap``:
    apply the periodic minimum image (only seeds in the grid's outer cells need it).
    """
    for s in range(a, b):
        ddx = xi - cpos[s, 0]
        ddy = yi - cpos[s, 1]
        if wrap:
            ddx, ddy = minimum_image(ddx, ddy, lx, ly)
        ddz = zi - cpos[s, 2]
        rc = ri + cpos[s, 3]
        j = order[s]
        nbr[i, min(count, cap)] = j
        count += (ddx * ddx + ddy * ddy + ddz * ddz < rc * rc) & (j > i)
    return count


@njit(cache=True, error_model="numpy", parallel=True)
def build_upper_rows(pos, radius, lx, ly, periodic, skin, nbr, nup):
    """Fill ``nbr[i, :nup[i]]`` with the partners ``j > i`` within ``r_i + r_j + skin``.

    The row capacity is ``nbr.shape[1] - 1``: the last column is a spare the branch-free
    scan writes into (:func:`_scan_run`). Returns the largest row count: above the capacity
    means overflow (rows were truncated and must be rebuilt with a larger capacity). The
    seeds are visited in cell order and the candidates read from a copy of
    positions and radii in cell order: each of the nine columns of three
    cells around a seed is one contiguous run, and the next seed's runs
    are next to them in memory.
    """
    n = pos.shape[0]
    cap = nbr.shape[1] - 1
    nx, ny, nz, cell, cxyz, start, order = _bin(pos, radius, lx, ly, skin)
    cpos = np.empty((n, 4))
    for s in prange(n):
        j = order[s]
        cpos[s, 0] = pos[j, 0]
        cpos[s, 1] = pos[j, 1]
        cpos[s, 2] = pos[j, 2]
        cpos[s, 3] = radius[j]
    for si in prange(n):
        i = order[si]
        cx = cxyz[i, 0]  # (integer division is slow)
        cy = cxyz[i, 1]
        cz = cxyz[i, 2]
        za = max(cz - 1, 0)
        zb = min(cz + 1, nz - 1)
        xi = cpos[si, 0]
        yi = cpos[si, 1]
        zi = cpos[si, 2]
        ri = cpos[si, 3] + skin
        count = 0
        # away from the grid's outer cells no separation can exceed half a period (five cells
        # or more per side: two cells are at most 0.4 of it), where the minimum image is the
        # identity: it is skipped there, the same bits
        wrap = periodic and (nx < 5 or ny < 5 or cx == 0 or cy == 0 or cx == nx - 1 or cy == ny - 1)
        # the three columns x2, cy - 1 .. cy + 1 lie side by side in memory when no y wraps
        # around and the z range spans the whole column: then one run instead of three
        # (the same candidates in the same order, so the same rows)
        whole = za == 0 and zb == nz - 1 and cy >= 1 and cy + 1 < ny
        for dx in range(-1, 2):
            x2 = cx + dx
            if x2 < 0 or x2 >= nx:
                if not periodic:
                    continue
                x2 = x2 + nx if x2 < 0 else x2 - nx  # (no integer modulo: it is slow)
            if whole:
                col = (x2 * ny + cy - 1) * nz
                count = _scan_run(
                    start[col], start[col + 3 * nz], i, xi, yi, zi, ri, cpos, order, wrap, lx, ly, nbr, cap, count
                )
                continue
            for dy in range(-1, 2):
                y2 = cy + dy
                if y2 < 0 or y2 >= ny:
                    if not periodic:
                        continue
                    y2 = y2 + ny if y2 < 0 else y2 - ny
                col = (x2 * ny + y2) * nz
                count = _scan_run(
                    start[col + za], start[col + zb + 1], i, xi, yi, zi, ri, cpos, order, wrap, lx, ly, nbr, cap, count
                )
        nup[i] = count
    most = 0
    for i in range(n):
        most = max(most, nup[i])
    return most


@njit(cache=True, error_model="numpy")
def row_starts(nup, start):
    """``start[i]``: where row i begins in the packed slot arrays (``start[0] = 0``,
    ``start[n]`` the total), the prefix sum of the row lengths ``nup``. Returns the total."""
    n = nup.shape[0]
    start[0] = 0
    for i in range(n):
        start[i + 1] = start[i] + nup[i]
    return start[n]


@njit(cache=True, error_model="numpy", parallel=True)
def adopt_upper_rows(up_start, up_j, slot_on, contact, nbr_new, nup_new, start_new, j_new, on_new, xi_new):
    """Replace the packed upper rows by the new ones (``nbr_new[i, :nup_new[i]]``, to be
    packed from ``start_new[i]``), carrying each pair's contact state.

    A pair keeps its contact flag and its tangential spring (columns ``C_XI`` of its slot
    in ``contact``, kept in the lower-numbered seed's row) across rebuilds; new pairs start
    out of contact. The new rows are first assembled in the scratch ``j_new``, ``on_new``,
    ``xi_new`` (rows are short, so a linear search of the old row is fastest), then copied
    over the old ones. The stored forces (``contact`` columns ``C_F*``) are not carried:
    the next pair pass writes them before anything reads them. With rolling resistance
    (``xi_new`` of ``XI_COLUMNS_ROLLING`` columns) the rolling spring (``C_XR``) is carried too, and
    zeroed in every slot out of contact (a contact starts with a relaxed one).
    """
    rolling = xi_new.shape[1] > XI_COLUMNS
    n = nup_new.shape[0]
    for i in prange(n):
        a = up_start[i]
        b = up_start[i + 1]
        for q in range(nup_new[i]):
            s = start_new[i] + q
            j = nbr_new[i, q]
            j_new[s] = j
            on_new[s] = 0
            for m in range(a, b):
                if up_j[m] == j:
                    if slot_on[m]:
                        on_new[s] = 1
                        xi_new[s, 0] = contact[m, C_XI]
                        xi_new[s, 1] = contact[m, C_XI + 1]
                        xi_new[s, 2] = contact[m, C_XI + 2]
                        if rolling:
                            xi_new[s, XI_ROLLING] = contact[m, C_XR]
                            xi_new[s, XI_ROLLING + 1] = contact[m, C_XR + 1]
                            xi_new[s, XI_ROLLING + 2] = contact[m, C_XR + 2]
                    break
    for s in prange(start_new[n]):
        up_j[s] = j_new[s]
        slot_on[s] = on_new[s]
        if on_new[s]:
            contact[s, C_XI] = xi_new[s, 0]
            contact[s, C_XI + 1] = xi_new[s, 1]
            contact[s, C_XI + 2] = xi_new[s, 2]
            if rolling:
                contact[s, C_XR] = xi_new[s, XI_ROLLING]
                contact[s, C_XR + 1] = xi_new[s, XI_ROLLING + 1]
                contact[s, C_XR + 2] = xi_new[s, XI_ROLLING + 2]
        elif rolling:  # a pair out of contact has a relaxed rolling spring (the row starts it so)
            contact[s, C_XR] = 0.0
            contact[s, C_XR + 1] = 0.0
            contact[s, C_XR + 2] = 0.0
    for i in range(n + 1):
        up_start[i] = start_new[i]


@njit(cache=True, error_model="numpy")
def fill_lower_rows(up_start, up_j, lo_start, lo_slot, fill):
    """The lower rows, by transposing the upper ones: ``lo_slot[lo_start[j]:lo_start[j + 1]]``
    lists the slots ``s`` (in the rows of seeds ``i < j``) whose partner is j.

    Serial, in increasing slot order, so each lower row lists its partners in increasing
    order, the same for any thread count; ``fill`` is scratch of one integer per seed.
    """
    n = up_start.shape[0] - 1
    for j in range(n):
        fill[j] = 0
    for s in range(up_start[n]):
        fill[up_j[s]] += 1
    lo_start[0] = 0
    for j in range(n):
        lo_start[j + 1] = lo_start[j] + fill[j]
        fill[j] = lo_start[j]
    for s in range(up_start[n]):
        j = up_j[s]
        lo_slot[fill[j]] = s
        fill[j] += 1


def brute_force_pairs(
    pos: np.ndarray, radius: np.ndarray, lx: float, ly: float, periodic: bool, skin: float
) -> set[tuple[int, int]]:
    """All pairs ``i < j`` within ``r_i + r_j + skin`` by checking every pair (tests only)."""
    d = pos[:, None, :] - pos[None, :, :]
    if periodic:
        minimum_image_array(d, lx, ly)
    r2 = np.einsum("ijk,ijk->ij", d, d)
    rc = radius[:, None] + radius[None, :] + skin
    i, j = np.nonzero(np.triu(r2 < rc * rc, k=1))
    return set(zip(i.tolist(), j.tolist()))
