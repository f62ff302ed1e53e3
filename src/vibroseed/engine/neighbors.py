"""Verlet neighbour lists with a skin, built from a cell list in O(N).

The list is a *full* list in fixed-capacity rows (ELL layout): row ``i``
holds every seed ``j != i`` whose surface was closer than ``skin`` when the
list was built, ``nbr[i, :nnbr[i]]``: first its higher-numbered partners
(``nup[i]`` of them, in cell-scan order), then the lower-numbered ones (in
increasing order). Each pair appears in both rows, linked by ``mirror``, so
a contact evaluated once from one side can be gathered by the other seed's
own thread without write races.

A build (:func:`build_upper_rows`, then :func:`lower_row_counts`,
:func:`adopt_upper_rows` and :func:`fill_lower_rows`) searches the cells
only for higher-numbered partners, so each pair is tested once; the
lower halves and ``mirror`` follow by transposing the upper halves in one
serial pass, in a fixed order (the same list for any thread count). A row
that needs more than the capacity is reported before anything is changed;
the caller grows the capacity and builds again, so no contact is ever
dropped.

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


@njit(cache=True, inline="always")
def minimum_image(dx, dy, lx, ly):
    """The periodic image of a separation ``(dx, dy)`` [m] nearest to zero, for separations
    within one period (positions wrapped at the last rebuild and moved less than a skin since)."""
    if dx > 0.5 * lx:
        dx -= lx
    elif dx < -0.5 * lx:
        dx += lx
    if dy > 0.5 * ly:
        dy -= ly
    elif dy < -0.5 * ly:
        dy += ly
    return dx, dy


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


@njit(cache=True)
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
    nz = min(max(1, int((zmax - zmin) / cut) + 1), MAX_CELLS_Z)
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


@njit(cache=True, parallel=True)
def build_upper_rows(pos, radius, lx, ly, periodic, skin, nbr, nup):
    """Fill ``nbr[i, :nup[i]]`` with the partners ``j > i`` within ``r_i + r_j + skin``.

    Returns the largest row count: above ``nbr.shape[1]`` means overflow
    (rows were truncated and must be rebuilt with a larger capacity). The
    seeds are visited in cell order and the candidates read from a copy of
    positions and radii in cell order: each of the nine columns of three
    cells around a seed is one contiguous run, and the next seed's runs
    are next to them in memory.
    """
    n = pos.shape[0]
    cap = nbr.shape[1]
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
        for dx in range(-1, 2):
            x2 = cx + dx
            if x2 < 0 or x2 >= nx:
                if not periodic:
                    continue
                x2 = x2 + nx if x2 < 0 else x2 - nx  # (no integer modulo: it is slow)
            for dy in range(-1, 2):
                y2 = cy + dy
                if y2 < 0 or y2 >= ny:
                    if not periodic:
                        continue
                    y2 = y2 + ny if y2 < 0 else y2 - ny
                col = (x2 * ny + y2) * nz
                for s in range(start[col + za], start[col + zb + 1]):
                    ddx = xi - cpos[s, 0]
                    ddy = yi - cpos[s, 1]
                    if periodic:
                        ddx, ddy = minimum_image(ddx, ddy, lx, ly)
                    ddz = zi - cpos[s, 2]
                    rc = ri + cpos[s, 3]
                    j = order[s]
                    # one test, rarely true: a separate j > i branch would be mispredicted half the time
                    if (ddx * ddx + ddy * ddy + ddz * ddz < rc * rc) & (j > i):
                        if count < cap:
                            nbr[i, count] = j
                        count += 1
        nup[i] = count
    most = 0
    for i in range(n):
        most = max(most, nup[i])
    return most


@njit(cache=True)
def lower_row_counts(nbr_up, nup, count):
    """``count[j]``: how many rows list j as a higher-numbered partner. Returns the largest
    full row, ``nup[j] + count[j]`` (above the capacity: overflow)."""
    n = nup.shape[0]
    count[:] = 0
    for i in range(n):
        for k in range(nup[i]):
            count[nbr_up[i, k]] += 1
    most = 0
    for j in range(n):
        most = max(most, nup[j] + count[j])
    return most


@njit(cache=True, parallel=True)
def adopt_upper_rows(nbr, nup, pair_xi, pair_on, nbr_new, nup_new, xi_new, on_new):
    """Replace the upper half of each row by the new one, carrying each pair's contact state.

    A pair keeps its contact flag and its tangential spring (kept in the
    lower-numbered seed's row, so in an upper slot) across rebuilds; new
    pairs start out of contact. Row i of the old list is read only while
    row i is replaced, so one parallel pass does it in place (``xi_new``,
    ``on_new`` are scratch). Rows are short, so a linear search is fastest.
    """
    n = nbr.shape[0]
    for i in prange(n):
        for q in range(nup_new[i]):
            j = nbr_new[i, q]
            on_new[i, q] = 0
            for m in range(nup[i]):
                if nbr[i, m] == j:
                    if pair_on[i, m]:
                        on_new[i, q] = 1
                        xi_new[i, q, 0] = pair_xi[i, m, 0]
                        xi_new[i, q, 1] = pair_xi[i, m, 1]
                        xi_new[i, q, 2] = pair_xi[i, m, 2]
                    break
        for q in range(nup_new[i]):
            nbr[i, q] = nbr_new[i, q]
            pair_on[i, q] = on_new[i, q]
            if on_new[i, q]:
                pair_xi[i, q, 0] = xi_new[i, q, 0]
                pair_xi[i, q, 1] = xi_new[i, q, 1]
                pair_xi[i, q, 2] = xi_new[i, q, 2]
        nup[i] = nup_new[i]


@njit(cache=True)
def fill_lower_rows(nbr, nnbr, nup, mirror, pair_on):
    """The lower halves of the rows, by transposing the upper halves, and ``mirror``.

    Slot ``(i, k)`` with ``j = nbr[i, k] > i`` gets its twin in row j after
    j's upper half: ``nbr[j, m] = i``, ``mirror[i, k] = m``, ``mirror[j, m] = k``,
    the contact flag copied. Serial, in increasing i: the same rows for any
    thread count. The caller has checked the capacity (:func:`lower_row_counts`).
    """
    n = nup.shape[0]
    for j in range(n):
        nnbr[j] = nup[j]
    for i in range(n):
        for k in range(nup[i]):
            j = nbr[i, k]
            m = nnbr[j]
            nbr[j, m] = i
            mirror[j, m] = k
            mirror[i, k] = m
            pair_on[j, m] = pair_on[i, k]
            nnbr[j] = m + 1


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
