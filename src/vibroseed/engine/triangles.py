"""Triangle meshes as contact surfaces: the closest point of a triangle, the topology that tells
one contact from two, and the grid that finds the triangles near a seed.

A seed touching a mesh touches *features*: a triangle's face, one of its edges, or one of its
vertices (:func:`closest_point_on_triangle` says which). Where triangles meet, several of them
report the same contact: two coplanar triangles both find the point on their shared edge, and
six triangles around a vertex all find the vertex. :mod:`vibroseed.engine.mesh_walls` keeps one
contact per touched feature with the rules of :func:`mesh_topology`'s arrays:

* an edge or vertex contact is dropped when the seed also touches a face the feature belongs
  to (the face's contact is the real one; the edge only sees the face's rim);
* an edge or vertex contact is dropped unless its normal lies in the feature's normal cone
  (the directions from which only that feature is nearest: between the outward normals of the
  faces at a convex edge, nowhere at a flat or concave one), which removes the contacts a
  seed over one face finds on an edge or vertex of its flat neighbourhood;
* the same edge or vertex found through several triangles counts once, and two face contacts
  at the same point (a seed exactly over a shared edge of coplanar triangles) count once.

A seed over a flat mesh therefore feels exactly one contact wherever it is, with the face's
normal and the overlap of the analytic plane (Hu et al., Powder Technol. 241, 2013, review the
rules; DEM-Engine issue 73 shows what goes wrong without them).

Units: metres; every array is in the mesh's own (body) frame.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .contact_laws import dot3

#: features of a triangle (abc) nearest to a point (:func:`closest_point_on_triangle`)
FACE = 0
EDGE_AB = 1
EDGE_BC = 2
EDGE_CA = 3
VERTEX_A = 4
VERTEX_B = 5
VERTEX_C = 6
#: feature kinds
KIND_FACE = 0
KIND_EDGE = 1
KIND_VERTEX = 2


@njit(cache=True, error_model="numpy", inline="always")
def feature_kind(feature):
    """``KIND_FACE``, ``KIND_EDGE`` or ``KIND_VERTEX`` of a feature code."""
    if feature == FACE:
        return KIND_FACE
    if feature <= EDGE_CA:
        return KIND_EDGE
    return KIND_VERTEX


@njit(cache=True, error_model="numpy", inline="always")
def closest_point_on_triangle(px, py, pz, ax, ay, az, bx, by, bz, cx, cy, cz):
    """The point of triangle ``abc`` nearest to ``p`` [m] and the feature it lies on.

    Ericson, *Real-Time Collision Detection* (2005), sec. 5.1.5: the Voronoi regions of the
    vertices, then of the edges, then the face, tested with the dot products of ``p - a``,
    ``p - b``, ``p - c`` with the edges ``ab`` and ``ac``. Returns ``(qx, qy, qz, feature)``.
    """
    abx = bx - ax
    aby = by - ay
    abz = bz - az
    acx = cx - ax
    acy = cy - ay
    acz = cz - az
    d1 = dot3(abx, aby, abz, px - ax, py - ay, pz - az)
    d2 = dot3(acx, acy, acz, px - ax, py - ay, pz - az)
    if d1 <= 0.0 and d2 <= 0.0:
        return ax, ay, az, VERTEX_A
    d3 = dot3(abx, aby, abz, px - bx, py - by, pz - bz)
    d4 = dot3(acx, acy, acz, px - bx, py - by, pz - bz)
    if d3 >= 0.0 and d4 <= d3:
        return bx, by, bz, VERTEX_B
    vc = d1 * d4 - d3 * d2
    if vc <= 0.0 and d1 >= 0.0 and d3 <= 0.0:
        v = d1 / (d1 - d3)
        return ax + v * abx, ay + v * aby, az + v * abz, EDGE_AB
    d5 = dot3(abx, aby, abz, px - cx, py - cy, pz - cz)
    d6 = dot3(acx, acy, acz, px - cx, py - cy, pz - cz)
    if d6 >= 0.0 and d5 <= d6:
        return cx, cy, cz, VERTEX_C
    vb = d5 * d2 - d1 * d6
    if vb <= 0.0 and d2 >= 0.0 and d6 <= 0.0:
        w = d2 / (d2 - d6)
        return ax + w * acx, ay + w * acy, az + w * acz, EDGE_CA
    va = d3 * d6 - d5 * d4
    if va <= 0.0 and d4 - d3 >= 0.0 and d5 - d6 >= 0.0:
        w = (d4 - d3) / ((d4 - d3) + (d5 - d6))
        return bx + w * (cx - bx), by + w * (cy - by), bz + w * (cz - bz), EDGE_BC
    denom = 1.0 / (va + vb + vc)
    v = vb * denom
    w = vc * denom
    return ax + abx * v + acx * w, ay + aby * v + acy * w, az + abz * v + acz * w, FACE


# -- topology ---------------------------------------------------------------------------------
class MeshError(ValueError):
    """A mesh that cannot be a contact surface (degenerate or non-manifold triangles)."""


@njit(cache=True, error_model="numpy", inline="always")
def closest_point_of(tri, vertices, faces, px, py, pz):
    """:func:`closest_point_on_triangle` for triangle ``tri`` of a mesh (``faces`` its vertex
    ids into ``vertices``): the nearest point to ``p`` and its feature code."""
    a = faces[tri, 0]
    b = faces[tri, 1]
    c = faces[tri, 2]
    return closest_point_on_triangle(
        px,
        py,
        pz,
        vertices[a, 0],
        vertices[a, 1],
        vertices[a, 2],
        vertices[b, 0],
        vertices[b, 1],
        vertices[b, 2],
        vertices[c, 0],
        vertices[c, 1],
        vertices[c, 2],
    )


@njit(cache=True, error_model="numpy")
def surface_distance(vertices, faces, points):
    """The distance [m] from each of ``points`` ``(K, 3)`` to the nearest triangle of a mesh
    (every triangle tried: for checks made once, not for the step)."""
    out = np.empty(points.shape[0])
    for k in range(points.shape[0]):
        best = np.inf
        for t in range(faces.shape[0]):
            qx, qy, qz, _ = closest_point_of(t, vertices, faces, points[k, 0], points[k, 1], points[k, 2])
            d2 = (points[k, 0] - qx) ** 2 + (points[k, 1] - qy) ** 2 + (points[k, 2] - qz) ** 2
            best = min(best, d2)
        out[k] = math.sqrt(best)
    return out


def mesh_topology(vertices: np.ndarray, faces: np.ndarray, name: str = "mesh") -> dict[str, np.ndarray]:
    """The arrays the contact kernel reads besides the vertices and triangles (``(V, 3)`` [m]
    and ``(T, 3)`` vertex indices):

    * ``normal`` ``(T, 3)``: each triangle's unit normal (its side does not matter: a seed
      touches a mesh from whichever side it is on);
    * ``tri_edge`` ``(T, 3)``: the edge ids of ``ab``, ``bc``, ``ca``; ``edge_vert`` ``(E, 2)``;
      ``edge_tri`` ``(E, 2)``: the one or two triangles of each edge (-1: an open edge);
    * ``edge_out`` ``(E, 6)``: for each of the edge's triangles, the unit vector in its plane,
      perpendicular to the edge, pointing away from it: an edge contact's normal ``u`` is in
      the edge's normal cone when ``u . out >= 0`` for both;
    * ``vert_start`` ``(V + 1,)``, ``vert_nbr``: each vertex's neighbours along edges: a vertex
      contact's normal is in the cone when ``u . (x_nbr - x_v) <= 0`` for all of them.

    A triangle of zero area or an edge shared by more than two triangles is a :class:`MeshError`.
    """
    v = np.ascontiguousarray(vertices, dtype=np.float64)
    f = np.ascontiguousarray(faces, dtype=np.int64)
    if v.ndim != 2 or v.shape[1] != 3 or f.ndim != 2 or f.shape[1] != 3 or len(f) == 0:
        raise MeshError(f"{name}: needs vertices (V, 3) and triangles (T, 3), got {v.shape} and {f.shape}")
    if f.min() < 0 or f.max() >= len(v):
        raise MeshError(f"{name}: a triangle names a vertex outside 0..{len(v) - 1}")
    a, b, c = v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]
    cr = np.cross(b - a, c - a)
    area2 = np.linalg.norm(cr, axis=1)
    scale = max(float(np.ptp(v, axis=0).max()), 1e-300)
    bad = np.flatnonzero(area2 <= 1e-12 * scale * scale)
    if len(bad):
        raise MeshError(
            f"{name}: {len(bad)} triangles have no area (the first: triangle {bad[0]}); "
            "remove degenerate triangles (trimesh: mesh.update_faces(mesh.nondegenerate_faces()))"
        )
    normal = cr / area2[:, None]
    pairs = np.stack([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]], axis=1).reshape(-1, 2)
    key = np.sort(pairs, axis=1)
    edge_vert, inverse, counts = np.unique(key, axis=0, return_inverse=True, return_counts=True)
    inverse = inverse.reshape(-1)
    if counts.max() > 2:
        e = int(np.argmax(counts))
        raise MeshError(
            f"{name}: edge {tuple(int(x) for x in edge_vert[e])} is shared by {counts[e]} triangles; "
            "a contact surface must be manifold (split the mesh into separate meshes)"
        )
    tri_edge = inverse.reshape(-1, 3).astype(np.int64)
    n_e = len(edge_vert)
    edge_tri = -np.ones((n_e, 2), dtype=np.int64)
    edge_out = np.zeros((n_e, 6))
    opposite = (2, 0, 1)  # the vertex opposite edge ab, bc, ca
    for t in range(len(f)):
        for k in range(3):
            e = tri_edge[t, k]
            side = 0 if edge_tri[e, 0] < 0 else 1
            edge_tri[e, side] = t
            p0, p1 = v[edge_vert[e, 0]], v[edge_vert[e, 1]]
            d = (p1 - p0) / np.linalg.norm(p1 - p0)
            m = np.cross(normal[t], d)
            if np.dot(m, v[f[t, opposite[k]]] - p0) > 0.0:
                m = -m
            edge_out[e, 3 * side : 3 * side + 3] = m / np.linalg.norm(m)
    nbrs = np.concatenate([edge_vert, edge_vert[:, ::-1]])
    order = np.lexsort((nbrs[:, 1], nbrs[:, 0]))
    nbrs = nbrs[order]
    vert_start = np.searchsorted(nbrs[:, 0], np.arange(len(v) + 1)).astype(np.int64)
    return {
        "normal": np.ascontiguousarray(normal),
        "tri_edge": np.ascontiguousarray(tri_edge),
        "edge_vert": np.ascontiguousarray(edge_vert.astype(np.int64)),
        "edge_tri": edge_tri,
        "edge_out": edge_out,
        "vert_start": vert_start,
        "vert_nbr": np.ascontiguousarray(nbrs[:, 1].astype(np.int64)),
    }


def open_edges(topology: dict[str, np.ndarray]) -> int:
    """How many edges belong to one triangle only (0: the mesh is closed)."""
    return int(np.count_nonzero(topology["edge_tri"][:, 1] < 0))


# -- the body-frame grid ----------------------------------------------------------------------
#: at most this many cells per mesh grid (the cell grows to keep within it)
MAX_GRID_CELLS = 2_000_000
#: a grid's geometry: its corner [m], cell size h [m], cell counts, and 1/h [1/m] (a product
#: where a quotient would be: a point within rounding of a cell's face may land in the next
#: cell, whose list holds every triangle within the reach of it too, the reach having a margin)
G_X0, G_Y0, G_Z0, G_H, G_NX, G_NY, G_NZ, G_INV_H = range(8)
GEOMETRY_SIZE = 8


def triangle_grid(vertices: np.ndarray, faces: np.ndarray, reach: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A uniform grid over the mesh, in its own frame, listing in each cell every triangle whose
    box, grown by ``reach`` [m] (the largest seed radius and a margin), meets the cell: a seed
    centre in a cell can touch only the triangles listed there. The mesh is rigid, so the grid
    is built once.

    Returns ``(geometry, cell_start, cell_tri)``: ``geometry`` the ``G_*`` values (the grid's
    corner [m], cell size [m], cell counts and inverse cell size), the row starts
    ``(cells + 1,)`` and the triangle ids of the rows.
    """
    v = np.asarray(vertices, dtype=np.float64)
    f = np.asarray(faces, dtype=np.int64)
    tv = v[f]  # (T, 3, 3)
    lo = tv.min(axis=1) - reach
    hi = tv.max(axis=1) + reach
    corner = lo.min(axis=0)
    extent = hi.max(axis=0) - corner
    h = max(float(reach), 1e-12)
    while np.prod(np.floor(extent / h) + 1.0) > MAX_GRID_CELLS:
        h *= 1.25
    dims = (np.floor(extent / h) + 1.0).astype(np.int64)
    i_lo = np.clip(np.floor((lo - corner) / h).astype(np.int64), 0, dims - 1)
    i_hi = np.clip(np.floor((hi - corner) / h).astype(np.int64), 0, dims - 1)
    cells, tris = [], []
    for t in range(len(f)):
        gx, gy, gz = np.meshgrid(
            np.arange(i_lo[t, 0], i_hi[t, 0] + 1),
            np.arange(i_lo[t, 1], i_hi[t, 1] + 1),
            np.arange(i_lo[t, 2], i_hi[t, 2] + 1),
            indexing="ij",
        )
        c = ((gx * dims[1] + gy) * dims[2] + gz).ravel()
        cells.append(c)
        tris.append(np.full(len(c), t, dtype=np.int64))
    cells_a = np.concatenate(cells)
    tris_a = np.concatenate(tris)
    order = np.lexsort((tris_a, cells_a))  # by cell, triangles in increasing order: a fixed order
    cells_a, tris_a = cells_a[order], tris_a[order]
    n_cells = int(np.prod(dims))
    cell_start = np.searchsorted(cells_a, np.arange(n_cells + 1)).astype(np.int64)
    geometry = np.array([*corner, h, *dims.astype(np.float64), 1.0 / h])
    return geometry, cell_start, np.ascontiguousarray(tris_a)


@njit(cache=True, error_model="numpy", inline="always")
def grid_cell(geometry, x, y, z):
    """The cell of a body-frame point in a :func:`triangle_grid`, or -1 outside the grid."""
    inv_h = geometry[G_INV_H]
    ix = math.floor((x - geometry[G_X0]) * inv_h)
    iy = math.floor((y - geometry[G_Y0]) * inv_h)
    iz = math.floor((z - geometry[G_Z0]) * inv_h)
    nx = geometry[G_NX]
    ny = geometry[G_NY]
    nz = geometry[G_NZ]
    if ix < 0 or iy < 0 or iz < 0 or ix >= nx or iy >= ny or iz >= nz:
        return -1
    return int((ix * ny + iy) * nz + iz)
