"""The packed Verlet list of :mod:`vibroseed.engine.neighbors`, built by NVIDIA Warp.

The same list, slot for slot: the seeds binned into the CPU engine's grid (its sizes are computed
on the host by the same arithmetic, from the bed's extent, reduced on the device), sorted by cell
with a stable radix sort (so within a cell by seed index, as the CPU engine's counting sort
leaves them), each seed's row found in the CPU engine's cell order, the rows packed by count
and scan, each pair's contact state carried over, and the lower rows the stable sort of the
slots by partner (so in increasing slot order, as the CPU engine's serial transposition gives
them). Integer atomics count; no float is summed. A row or a list that does not fit is
reported before anything changes, as on the CPU.
"""

import numpy as np

from ..engine import neighbors as cpu
from ..engine.neighbors import C_XI, C_XR, XI_ROLLING
from . import laws as wl
from . import require_warp

wp = require_warp()
wp.set_module_options(wl.MODULE_OPTIONS)
L = wl.compile_laws()

f64 = wp.float64
Vec = wp.array2d(dtype=f64)
Col = wp.array(dtype=f64)
Ints = wp.array(dtype=wp.int32)


@wp.kernel
def wrap_positions(pos: Vec, lx: f64, ly: f64):
    """x, y into [0, L) (periodic sides), as :func:`vibroseed.engine.neighbors.wrap_positions`."""
    i = wp.tid()
    x = pos[i, 0] - lx * wp.floor(pos[i, 0] / lx)
    y = pos[i, 1] - ly * wp.floor(pos[i, 1] / ly)
    if x >= lx:
        x = f64(0.0)
    if y >= ly:
        y = f64(0.0)
    pos[i, 0] = x
    pos[i, 1] = y


@wp.kernel
def extent(pos: Vec, radius: Col, out: Col):
    """``out = (max radius, min z, max z)`` by atomic min and max (exact in any order)."""
    i = wp.tid()
    wp.atomic_max(out, 0, radius[i])
    wp.atomic_min(out, 1, pos[i, 2])
    wp.atomic_max(out, 2, pos[i, 2])


@wp.kernel
def bin_seeds(
    pos: Vec,
    zmin: f64,
    csx: f64,
    csy: f64,
    csz: f64,
    nx: wp.int32,
    ny: wp.int32,
    nz: wp.int32,
    cell: Ints,
    cxyz: wp.array2d(dtype=wp.int32),
    order: Ints,
    counts: Ints,
):
    """Each seed's cell (``c = (cx ny + cy) nz + cz``) and indices, as ``neighbors._cell_of``."""
    i = wp.tid()
    cx = wp.min(wp.max(wp.int32(pos[i, 0] / csx), 0), nx - 1)
    cy = wp.min(wp.max(wp.int32(pos[i, 1] / csy), 0), ny - 1)
    cz = wp.min(wp.max(wp.int32((pos[i, 2] - zmin) / csz), 0), nz - 1)
    c = (cx * ny + cy) * nz + cz
    cell[i] = c
    cxyz[i, 0] = cx
    cxyz[i, 1] = cy
    cxyz[i, 2] = cz
    order[i] = i
    wp.atomic_add(counts, c, 1)


@wp.kernel
def cell_ordered(pos: Vec, radius: Col, order: Ints, cpos: Vec):
    """Positions and radii in cell order (the candidates' runs)."""
    s = wp.tid()
    j = order[s]
    cpos[s, 0] = pos[j, 0]
    cpos[s, 1] = pos[j, 1]
    cpos[s, 2] = pos[j, 2]
    cpos[s, 3] = radius[j]


@wp.func
def scan_run(
    a: wp.int32,
    b: wp.int32,
    i: wp.int32,
    xi: f64,
    yi: f64,
    zi: f64,
    ri: f64,
    cpos: Vec,
    order: Ints,
    wrap: wp.bool,
    lx: f64,
    ly: f64,
    nbr: wp.array2d(dtype=wp.int32),
    cap: wp.int32,
    count: wp.int32,
):
    """Candidates ``a <= s < b`` for seed i's row (``neighbors._scan_run``); the row's new count."""
    n = count
    for s in range(a, b):
        ddx = xi - cpos[s, 0]
        ddy = yi - cpos[s, 1]
        if wrap:
            ddx, ddy = L.minimum_image(ddx, ddy, lx, ly)
        ddz = zi - cpos[s, 2]
        rc = ri + cpos[s, 3]
        j = order[s]
        if ddx * ddx + ddy * ddy + ddz * ddz < rc * rc and j > i:
            nbr[i, wp.min(n, cap)] = j
            n += 1
    return n


@wp.func
def neighbour_cell(c: wp.int32, n: wp.int32, periodic: wp.bool):
    """A neighbouring cell's index along one side of ``n`` cells, wrapped round when the sides
    are periodic, and whether there is such a cell."""
    if c < 0:
        return c + n, periodic
    if c >= n:
        return c - n, periodic
    return c, True


@wp.kernel
def upper_rows(
    cpos: Vec,
    order: Ints,
    cxyz: wp.array2d(dtype=wp.int32),
    start: Ints,
    nx: wp.int32,
    ny: wp.int32,
    nz: wp.int32,
    lx: f64,
    ly: f64,
    periodic: wp.bool,
    skin: f64,
    nbr: wp.array2d(dtype=wp.int32),
    nup: Ints,
    most: Ints,
):
    """Row of the seed at place ``si`` of the cell order: its partners ``j > i`` within
    ``r_i + r_j + skin``, in the CPU engine's order (``neighbors.build_upper_rows``)."""
    si = wp.tid()
    cap = nbr.shape[1] - 1
    i = order[si]
    cx = cxyz[i, 0]
    cy = cxyz[i, 1]
    cz = cxyz[i, 2]
    za = wp.max(cz - 1, 0)
    zb = wp.min(cz + 1, nz - 1)
    xi = cpos[si, 0]
    yi = cpos[si, 1]
    zi = cpos[si, 2]
    ri = cpos[si, 3] + skin
    count = wp.int32(0)
    wrap = periodic and (nx < 5 or ny < 5 or cx == 0 or cy == 0 or cx == nx - 1 or cy == ny - 1)
    for dx in range(-1, 2):
        x2, in_x = neighbour_cell(cx + dx, nx, periodic)
        if in_x:
            for dy in range(-1, 2):
                y2, in_y = neighbour_cell(cy + dy, ny, periodic)
                if in_y:
                    col = (x2 * ny + y2) * nz
                    count = scan_run(
                        start[col + za],
                        start[col + zb + 1],
                        i,
                        xi,
                        yi,
                        zi,
                        ri,
                        cpos,
                        order,
                        wrap,
                        lx,
                        ly,
                        nbr,
                        cap,
                        count,
                    )
    nup[i] = count
    wp.atomic_max(most, 0, count)


@wp.kernel
def adopt_rows(
    up_start: wp.array(dtype=wp.int64),
    up_j: Ints,
    slot_on: wp.array(dtype=wp.uint8),
    contact: Vec,
    nbr_new: wp.array2d(dtype=wp.int32),
    nup_new: Ints,
    start_new: wp.array(dtype=wp.int64),
    j_new: Ints,
    on_new: wp.array(dtype=wp.uint8),
    xi_new: Vec,
    rolling: wp.bool,
):
    """Row i of the new list assembled in the scratch, each pair's contact state carried
    (``neighbors.adopt_upper_rows``, first loop)."""
    i = wp.tid()
    a = wp.int32(up_start[i])
    b = wp.int32(up_start[i + 1])
    for q in range(nup_new[i]):
        s = wp.int32(start_new[i]) + q
        j = nbr_new[i, q]
        j_new[s] = j
        on_new[s] = wp.uint8(0)
        for m in range(a, b):
            if up_j[m] == j:
                if slot_on[m] != wp.uint8(0):
                    on_new[s] = wp.uint8(1)
                    xi_new[s, 0] = contact[m, C_XI]
                    xi_new[s, 1] = contact[m, C_XI + 1]
                    xi_new[s, 2] = contact[m, C_XI + 2]
                    if rolling:
                        xi_new[s, XI_ROLLING] = contact[m, C_XR]
                        xi_new[s, XI_ROLLING + 1] = contact[m, C_XR + 1]
                        xi_new[s, XI_ROLLING + 2] = contact[m, C_XR + 2]
                break


@wp.kernel
def install_rows(
    up_j: Ints,
    slot_on: wp.array(dtype=wp.uint8),
    contact: Vec,
    j_new: Ints,
    on_new: wp.array(dtype=wp.uint8),
    xi_new: Vec,
    rolling: wp.bool,
    lo_key: Ints,
    lo_value: Ints,
    lo_count: Ints,
):
    """Slot s of the new list copied over the old (``adopt_upper_rows``, second loop); its
    partner and index queued for the lower rows' sort, the partner's lower row counted."""
    s = wp.tid()
    up_j[s] = j_new[s]
    slot_on[s] = on_new[s]
    if on_new[s] != wp.uint8(0):
        contact[s, C_XI] = xi_new[s, 0]
        contact[s, C_XI + 1] = xi_new[s, 1]
        contact[s, C_XI + 2] = xi_new[s, 2]
        if rolling:
            contact[s, C_XR] = xi_new[s, XI_ROLLING]
            contact[s, C_XR + 1] = xi_new[s, XI_ROLLING + 1]
            contact[s, C_XR + 2] = xi_new[s, XI_ROLLING + 2]
    elif rolling:
        contact[s, C_XR] = f64(0.0)
        contact[s, C_XR + 1] = f64(0.0)
        contact[s, C_XR + 2] = f64(0.0)
    lo_key[s] = j_new[s]
    lo_value[s] = s
    wp.atomic_add(lo_count, j_new[s], 1)


def grid(rmax: float, zmin: float, zmax: float, n: int, lx: float, ly: float, skin: float):
    """The CPU engine's grid (``neighbors._bin``), by the same arithmetic: ``(nx, ny, nz, csx,
    csy, csz)``."""
    cut = 2.0 * rmax + skin
    nx = max(1, int(lx / cut))
    ny = max(1, int(ly / cut))
    budget = cpu.CELLS_PER_SEED * n + cpu.CELLS_SPARE
    if nx * ny > budget:
        shrink = np.sqrt(nx * ny / budget)
        nx = max(min(nx, 3), int(nx / shrink))
        ny = max(min(ny, 3), int(ny / shrink))
    nz_cap = min(cpu.MAX_CELLS_Z, max(cpu.MIN_CELLS_Z, budget // (nx * ny)))
    nz = min(max(1, int((zmax - zmin) / cut) + 1), nz_cap)
    return nx, ny, nz, lx / nx, ly / ny, cut
