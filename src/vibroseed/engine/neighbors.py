"""Verlet neighbour lists with a skin, built from a cell list in O(N).

The list is a *full* list in fixed-capacity rows (ELL layout): row ``i``
holds every seed ``j != i`` whose surface was closer than ``skin`` when the
list was built, ``nbr[i, :nnbr[i]]``. Each pair appears in both rows, linked
by ``mirror`` (:func:`build_mirror`), so a contact evaluated once from one
side can be gathered by the other seed's own thread without write races. A
row that needs more than the capacity sets ``nnbr[i]`` to the true count
and the build reports overflow; the caller grows the capacity and builds
again, so no contact is ever dropped.

Cells are at least ``2 r_max + skin`` wide; in z the grid spans the bed's
current extent. Periodic sides need three cells per side (validated by the
scenario).
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

#: Most cells along z; seeds above are folded into the top cell (still exact,
#: only slower), so a seed tossed far up cannot blow up memory.
MAX_CELLS_Z = 4096


@njit(cache=True)
def _cell_of(x, y, z, zmin, csx, csy, csz, nx, ny, nz):
    cx = int(x / csx)
    cy = int(y / csy)
    cz = int((z - zmin) / csz)
    cx = min(max(cx, 0), nx - 1)
    cy = min(max(cy, 0), ny - 1)
    cz = min(max(cz, 0), nz - 1)
    return cx, cy, cz


@njit(cache=True)
def wrap_positions(pos, lx, ly):
    """Map x, y into [0, L) (periodic sides)."""
    for i in range(pos.shape[0]):
        pos[i, 0] -= lx * np.floor(pos[i, 0] / lx)
        pos[i, 1] -= ly * np.floor(pos[i, 1] / ly)
        if pos[i, 0] >= lx:
            pos[i, 0] = 0.0
        if pos[i, 1] >= ly:
            pos[i, 1] = 0.0


@njit(cache=True, parallel=True)
def build_neighbor_list(pos, radius, lx, ly, periodic, skin, nbr, nnbr):
    """Fill ``nbr``/``nnbr`` (full list, pairs within ``r_i + r_j + skin``).

    Returns the largest row count: above ``nbr.shape[1]`` means overflow
    (rows were truncated and must be rebuilt with a larger capacity).
    """
    n = pos.shape[0]
    cap = nbr.shape[1]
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
    nz = min(max(1, int((zmax - zmin) / cut) + 1), MAX_CELLS_Z)
    csx = lx / nx
    csy = ly / ny
    csz = cut
    ncell = nx * ny * nz
    cell = np.empty(n, dtype=np.int64)
    start = np.zeros(ncell + 1, dtype=np.int64)
    for i in range(n):
        cx, cy, cz = _cell_of(pos[i, 0], pos[i, 1], pos[i, 2], zmin, csx, csy, csz, nx, ny, nz)
        c = (cz * ny + cy) * nx + cx
        cell[i] = c
        start[c + 1] += 1
    for c in range(ncell):
        start[c + 1] += start[c]
    fill = start[:-1].copy()
    order = np.empty(n, dtype=np.int64)
    for i in range(n):  # serial: seeds sorted by index within each cell
        c = cell[i]
        order[fill[c]] = i
        fill[c] += 1
    half_x = 0.5 * lx
    half_y = 0.5 * ly
    for i in prange(n):
        c = cell[i]
        cx = c % nx
        cy = (c // nx) % ny
        cz = c // (nx * ny)
        xi = pos[i, 0]
        yi = pos[i, 1]
        zi = pos[i, 2]
        ri = radius[i]
        count = 0
        for dz in range(-1, 2):
            z2 = cz + dz
            if z2 < 0 or z2 >= nz:
                continue
            for dy in range(-1, 2):
                y2 = cy + dy
                if y2 < 0 or y2 >= ny:
                    if not periodic:
                        continue
                    y2 = y2 + ny if y2 < 0 else y2 - ny  # (no integer modulo: it is slow)
                for dx in range(-1, 2):
                    x2 = cx + dx
                    if x2 < 0 or x2 >= nx:
                        if not periodic:
                            continue
                        x2 = x2 + nx if x2 < 0 else x2 - nx
                    c2 = (z2 * ny + y2) * nx + x2
                    for s in range(start[c2], start[c2 + 1]):
                        j = order[s]
                        if j == i:
                            continue
                        ddx = xi - pos[j, 0]
                        ddy = yi - pos[j, 1]
                        if periodic:
                            if ddx > half_x:
                                ddx -= lx
                            elif ddx < -half_x:
                                ddx += lx
                            if ddy > half_y:
                                ddy -= ly
                            elif ddy < -half_y:
                                ddy += ly
                        ddz = zi - pos[j, 2]
                        rc = ri + radius[j] + skin
                        if ddx * ddx + ddy * ddy + ddz * ddz < rc * rc:
                            if count < cap:
                                nbr[i, count] = j
                            count += 1
        nnbr[i] = count
    most = 0
    for i in range(n):
        most = max(most, nnbr[i])
    return most


@njit(cache=True, parallel=True)
def adopt_list(nbr, nnbr, nup, pair_xi, pair_on, nbr_new, nnbr_new, xi_new, on_new):
    """Replace the list by the freshly built one, carrying each pair's contact state.

    A pair keeps its contact flag and accumulated elongation across
    rebuilds; new pairs start out of contact. Each new row is stored with its
    higher-numbered partners first (``nup[i]`` of them, in build order), then
    the lower-numbered ones, so the pair pass walks ``nbr[i, :nup[i]]``
    without a branch per slot. Row i of the old list is read only while row
    i is replaced, so one parallel pass does it in place (``xi_new``,
    ``on_new`` are scratch). Rows are short, so a linear search of the old
    row is fastest.
    """
    n = nbr.shape[0]
    for i in prange(n):
        for k in range(nnbr_new[i]):
            j = nbr_new[i, k]
            on_new[i, k] = 0
            for m in range(nnbr[i]):
                if nbr[i, m] == j:
                    if pair_on[i, m]:
                        on_new[i, k] = 1
                        xi_new[i, k, 0] = pair_xi[i, m, 0]
                        xi_new[i, k, 1] = pair_xi[i, m, 1]
                        xi_new[i, k, 2] = pair_xi[i, m, 2]
                    break
        q = 0
        for upper in (True, False):
            for k in range(nnbr_new[i]):
                if (nbr_new[i, k] > i) != upper:
                    continue
                nbr[i, q] = nbr_new[i, k]
                pair_on[i, q] = on_new[i, k]
                if on_new[i, k]:
                    pair_xi[i, q, 0] = xi_new[i, k, 0]
                    pair_xi[i, q, 1] = xi_new[i, k, 1]
                    pair_xi[i, q, 2] = xi_new[i, k, 2]
                q += 1
            if upper:
                nup[i] = q
        nnbr[i] = nnbr_new[i]


@njit(cache=True, parallel=True)
def build_mirror(nbr, nnbr, mirror):
    """``mirror[i, k] = m`` such that ``nbr[j, m] == i`` for ``j = nbr[i, k]``: the other slot of the pair.

    The list is symmetric (the pair criterion is exactly symmetric in IEEE
    arithmetic, and a truncated row is never used), so every slot has its
    mirror; rows are short, so a linear search of the partner's row is fastest.
    Returns the number of slots without a mirror (0; anything else is a bug
    the caller must report).
    """
    n = nbr.shape[0]
    missing = np.zeros(n, dtype=np.int64)
    for i in prange(n):
        for k in range(nnbr[i]):
            j = nbr[i, k]
            mirror[i, k] = -1
            for m in range(nnbr[j]):
                if nbr[j, m] == i:
                    mirror[i, k] = m
                    break
            if mirror[i, k] < 0:
                missing[i] += 1
    return missing.sum()


def brute_force_pairs(pos: np.ndarray, radius: np.ndarray, lx: float, ly: float,
                      periodic: bool, skin: float) -> set[tuple[int, int]]:
    """All pairs ``i < j`` within ``r_i + r_j + skin`` by checking every pair (tests only)."""
    d = pos[:, None, :] - pos[None, :, :]
    if periodic:
        d[..., 0] -= lx * np.round(d[..., 0] / lx)
        d[..., 1] -= ly * np.round(d[..., 1] / ly)
    r2 = np.einsum("ijk,ijk->ij", d, d)
    rc = radius[:, None] + radius[None, :] + skin
    i, j = np.nonzero(np.triu(r2 < rc * rc, k=1))
    return set(zip(i.tolist(), j.tolist()))
