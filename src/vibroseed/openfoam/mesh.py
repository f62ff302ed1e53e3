"""The suction hole's axisymmetric mesh: a wedge of blocks for OpenFOAM's ``blockMesh``.

The hole is drawn in its meridian half-plane, radius ``r`` [m] from the hole's axis and height
``z`` [m] above the plate's face (``z > 0`` the bed's side, the air coming from there):

* the **far field**, a quarter circle of radius ``R`` about the mouth's centre, where the air
  is at rest at the room's pressure;
* the plate's **face** from the mouth's rim ``(r_m, 0)`` to ``(R, 0)``;
* the **cone**-shaped mouth from the rim down to the throat ``(r_h, -c)``, the **throat** down
  to the plate's underside ``z = -t``, and below it a **plenum** (the vacuum chamber) whose
  open sides are at the vacuum;
* with a seed, a **sphere** of radius ``a`` on the axis, centre ``(0, z_c)``.

Each layout is a handful of quadrilateral blocks (:class:`Block`) in that half-plane, curved
sides as arcs, turned into a 5-degree wedge about the axis: blocks that touch the axis collapse
into prisms there, as in OpenFOAM's axisymmetric cases (its User Guide, "2D and axisymmetric
problems"). Counts of cells are set by one length, the cell size at the rim, so a coarse and a
fine case share the same topology. Everything here is plain geometry; the case's dictionaries
are written by :mod:`vibroseed.openfoam.case`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

#: half the wedge's angle [deg] (OpenFOAM's guidance: below 5 degrees in all)
WEDGE_HALF_ANGLE = 2.5
#: the full circle over the wedge: a patch's flow or axial force times this is the hole's
WEDGE_FACTOR = 360.0 / (2.0 * WEDGE_HALF_ANGLE)


class MeshError(ValueError):
    """A hole or seed position the mesh cannot be built for (the message names the key)."""


@dataclass(frozen=True)
class HoleShape:
    """The hole and its surroundings in the meridian plane [m]."""

    throat_radius: float  # r_h
    mouth_radius: float  # r_m = r_h + c tan(alpha / 2)
    cone_depth: float  # c
    plate_thickness: float  # t
    far_radius: float  # R, the far field's radius about the mouth's centre
    plenum_radius: float  # the vacuum chamber's radius below the plate
    plenum_depth: float  # and its depth


@dataclass(frozen=True)
class SeedPlace:
    """A sphere of radius ``radius`` on the hole's axis with its centre at ``centre_height``
    above the plate's face [m]."""

    radius: float
    centre_height: float

    def rim_clearance(self, shape: HoleShape) -> float:
        """Distance [m] from the mouth's rim to the sphere's surface (0 = touching it)."""
        return math.hypot(shape.mouth_radius, self.centre_height) - self.radius


@dataclass
class Block:
    """A quadrilateral block: corners p0..p3 (names of points, counter-clockwise), cells along
    p0->p1 (``n01``) and along p0->p3 (``n03``), and the expansion of each side (last cell over
    first, in the direction p0->p1, p3->p2, p0->p3, p1->p2; a tuple of (length, cells, ratio)
    fractions for a side graded in parts)."""

    corners: tuple[str, str, str, str]
    n01: int
    n03: int
    grading: tuple = (1.0, 1.0, 1.0, 1.0)


@dataclass
class Layout:
    """The blocks of one mesh: points ``{name: (r, z)}``, blocks, curved sides (``arcs``:
    ``{(a, b): (r, z) of a point between them}``) and patches (``{patch: [(block index, side)]}``)."""

    points: dict[str, tuple[float, float]] = field(default_factory=dict)
    blocks: list[Block] = field(default_factory=list)
    arcs: dict[tuple[str, str], tuple[float, float]] = field(default_factory=dict)
    polylines: dict[tuple[str, str], list[tuple[float, float]]] = field(default_factory=dict)
    patches: dict[str, list[tuple[int, str]]] = field(default_factory=dict)

    def add(self, block: Block, **sides: str) -> None:
        """Add a block; ``sides`` names the patch of a boundary side (``s01="plate"``)."""
        self.blocks.append(block)
        for side, patch in sides.items():
            self.patches.setdefault(patch, []).append((len(self.blocks) - 1, side[1:]))


def _cells(length: float, size: float, least: int = 2) -> int:
    return max(least, math.ceil(length / size))


def _growth_cells(length: float, first: float, last: float) -> tuple[int, float]:
    """Cells and expansion ratio (last / first) of a side of ``length`` whose cells grow
    geometrically from ``first`` to at most ``last`` [m]."""
    if length <= first:
        return 1, 1.0
    ratio = max(1.0, last / first)
    if ratio == 1.0:
        return _cells(length, first, 1), 1.0
    # cells n with growth q: length = first (q^n - 1)/(q - 1), q^(n-1) = ratio
    n = 2
    while True:
        q = ratio ** (1.0 / (n - 1))
        total = first * (q**n - 1.0) / (q - 1.0)
        if total >= length or n > 400:
            break
        n += 1
    # blockMesh fits the n cells with this ratio to the length: the first is at most ``first``
    return n, ratio


def _double(ratio: float) -> tuple:
    """Graded towards both ends: half the cells in each half, fine at both walls."""
    return ((0.5, 0.5, ratio), (0.5, 0.5, 1.0 / ratio))


def _on_circle(centre: tuple[float, float], radius: float, angle: float) -> tuple[float, float]:
    """The point at ``angle`` [rad] (from the +r direction, counter-clockwise) on a circle."""
    return (centre[0] + radius * math.cos(angle), centre[1] + radius * math.sin(angle))


def _lower_part(lay: Layout, shape: HoleShape, size: float, z_a: float, n_r: int) -> None:
    """The throat below ``z_a`` and the plenum: blocks shared by both layouts."""
    rh, t = shape.throat_radius, shape.plate_thickness
    zp = -t - shape.plenum_depth
    lay.points.update(
        {
            "t0": (0.0, -t),
            "t1": (rh, -t),
            "p0": (0.0, zp),
            "p1": (rh, zp),
            "p2": (shape.plenum_radius, zp),
            "p3": (shape.plenum_radius, -t),
        }
    )
    n_t = _cells(z_a + t, size)
    lay.add(Block(("t0", "t1", "B", "A"), n_r, n_t), s12="throat", s30="axis")
    n_pz, g_pz = _growth_cells(shape.plenum_depth, size, 8.0 * size)
    n_pr, g_pr = _growth_cells(shape.plenum_radius - rh, size, 8.0 * size)
    # cells grow away from the plate's underside (towards p0) and from the throat's edge
    lay.add(Block(("p0", "p1", "t1", "t0"), n_r, n_pz, (1.0, 1.0, 1.0 / g_pz, 1.0 / g_pz)), s01="vacuum", s30="axis")
    lay.add(
        Block(("p1", "p2", "p3", "t1"), n_pr, n_pz, (g_pr, g_pr, 1.0 / g_pz, 1.0 / g_pz)),
        s01="vacuum",
        s12="chamber",
        s23="underside",
    )


def open_hole(shape: HoleShape, size: float) -> Layout:
    """The layout of a hole with no seed; ``size`` [m] is the cell size at the mouth."""
    rh, rm, c, R = shape.throat_radius, shape.mouth_radius, shape.cone_depth, shape.far_radius
    lay = Layout()
    # with no cone, a cut a quarter into the throat stands in for the cone's foot
    z_a = -c if c > 0.1 * shape.plate_thickness else -0.25 * shape.plate_thickness
    hq = rm  # the core block's top
    phi = math.radians(45.0)
    lay.points.update(
        {
            "A": (0.0, z_a),
            "B": (rh, z_a),
            "C": (rm, 0.0),
            "O": (0.0, 0.0),
            "M": (rm, hq),
            "Z": (0.0, hq),
            "G": (R, 0.0),
            "W": _on_circle((0.0, 0.0), R, phi),
            "T": (0.0, R),
        }
    )
    if z_a < -c:
        lay.polylines[("B", "C")] = [(rh, -c)]
    n_r = _cells(rm, size, 4)
    n_c = _cells(math.hypot(rm - rh, -z_a), size)
    n_m = _cells(hq, size)
    n_out, g_out = _growth_cells(R - math.hypot(rm, hq), size, R / 12.0)
    _lower_part(lay, shape, size, z_a, n_r)
    lay.add(Block(("A", "B", "C", "O"), n_r, n_c), s12="cone", s30="axis")
    lay.add(Block(("O", "C", "M", "Z"), n_r, n_m), s30="axis")
    lay.arcs[("G", "W")] = _on_circle((0.0, 0.0), R, 0.5 * phi)
    lay.arcs[("W", "T")] = _on_circle((0.0, 0.0), R, 1.5 * phi)
    lay.add(Block(("C", "G", "W", "M"), n_out, n_m, (g_out, g_out, 1.0, 1.0)), s01="plate", s12="far")
    # M->W and Z->T grow outwards; Z->M (p3->p0 of this block) runs against the core's Z->M
    lay.add(Block(("M", "W", "T", "Z"), n_out, n_r, (g_out, g_out, 1.0, 1.0)), s12="far", s23="axis")
    return lay


def seeded_hole(shape: HoleShape, seed: SeedPlace, size: float) -> Layout:
    """The layout of a hole with a seed on its axis; ``size`` [m] is the cell size at the mouth.
    Cells are graded towards the walls across the gap between the rim and the seed."""
    rh, rm, c, t, R = (
        shape.throat_radius,
        shape.mouth_radius,
        shape.cone_depth,
        shape.plate_thickness,
        shape.far_radius,
    )
    a, zc = seed.radius, seed.centre_height
    clearance = seed.rim_clearance(shape)
    if clearance <= 0.0:
        raise MeshError(f"the seed cuts the hole's rim (clearance {clearance:.3g} m): it must sit above the rim")
    if zc + a >= 0.5 * R:
        raise MeshError(f"the seed (top at {zc + a:.3g} m) is too far out for the far field at {R:.3g} m")
    z_bot = zc - a
    margin = 0.25 * rh
    z_a = min(-c, z_bot - margin) if c > 0.0 else min(-0.25 * t, z_bot - margin)
    if z_a <= -t + margin:
        raise MeshError(f"the seed reaches {z_bot:.3g} m, through the throat of a {t:.3g} m plate")
    # sphere points: D nearest the rim, P2 halfway from it to the sphere's foot, Q halfway
    # from it to the equator; H on the plate below Q, between the foot of the vertical and of
    # the normal through Q (so that the corners at Q and H stay near 60 degrees or more)
    to_rim = math.atan2(-zc, rm)  # angle of the rim seen from the sphere's centre
    foot = -0.5 * math.pi
    mid = 0.5 * (to_rim + foot)
    up = 0.5 * to_rim
    centre = (0.0, zc)
    q = _on_circle(centre, a, up)
    normal_foot = zc / -math.sin(up) * math.cos(up) if up < 0.0 else q[0] + zc
    r_h = 0.5 * (q[0] + normal_foot)
    phi_w = math.radians(20.0)
    lay = Layout()
    lay.points.update(
        {
            "A": (0.0, z_a),
            "B": (rh, z_a),
            "C": (rm, 0.0),
            "D": _on_circle(centre, a, to_rim),
            "P2": _on_circle(centre, a, mid),
            "Q": q,
            "H": (r_h, 0.0),
            "E": (0.0, z_bot),
            "F": (0.0, zc + a),
            "G": (R, 0.0),
            "W": _on_circle((0.0, 0.0), R, phi_w),
            "T": (0.0, R),
        }
    )
    if r_h >= 0.5 * R:
        raise MeshError(f"the seed (at {zc:.3g} m) is too large for the far field at {R:.3g} m")
    if z_a < -c:
        lay.polylines[("B", "C")] = [(rh, -c)]
    lay.arcs[("E", "P2")] = _on_circle(centre, a, 0.5 * (mid + foot))
    lay.arcs[("P2", "D")] = _on_circle(centre, a, 0.5 * (to_rim + mid))
    lay.arcs[("D", "Q")] = _on_circle(centre, a, 0.5 * (to_rim + up))
    lay.arcs[("Q", "F")] = _on_circle(centre, a, 0.5 * (up + 0.5 * math.pi))
    lay.arcs[("G", "W")] = _on_circle((0.0, 0.0), R, 0.5 * phi_w)
    lay.arcs[("W", "T")] = _on_circle((0.0, 0.0), R, 0.5 * (phi_w + 0.5 * math.pi))
    # across the gap: a dozen cells or more, graded to both walls when it is wide
    n_gap = max(12, _cells(clearance, size))
    g_gap = min(8.0, max(1.0, clearance / size))
    gap = _double(g_gap)
    first = min(size, max(clearance, size / 4.0))
    n_r = _cells(rm, size, 4)
    n_c = _cells(math.hypot(rm - rh, -z_a), size)
    n_w, g_w = _growth_cells(a * (up - to_rim), first, 4.0 * size)
    n_out, g_out = _growth_cells(R - r_h, 4.0 * size, R / 12.0)
    n_sph = _cells(a * (0.5 * math.pi - up), 2.0 * size, 8)
    _lower_part(lay, shape, size, z_a, n_r)
    lay.add(Block(("A", "B", "P2", "E"), n_r, n_gap, (1.0, 1.0, 1.0, gap)), s23="seed", s30="axis")
    lay.add(Block(("B", "C", "D", "P2"), n_c, n_gap, (1.0, 1.0, gap, gap)), s01="cone", s23="seed")
    lay.add(Block(("C", "H", "Q", "D"), n_w, n_gap, (g_w, g_w, gap, gap)), s01="plate", s23="seed")
    lay.add(Block(("H", "G", "W", "Q"), n_out, n_gap, (g_out, g_out, gap, gap)), s01="plate", s12="far")
    lay.add(Block(("Q", "W", "T", "F"), n_out, n_sph, (g_out, g_out, 1.0, 1.0)), s12="far", s23="axis", s30="seed")
    return lay


def _plane(r: float, z: float, sign: int) -> tuple[float, float, float]:
    """A meridian point on the wedge's back (+1) or front (-1) plane; the axis is z."""
    h = math.radians(WEDGE_HALF_ANGLE)
    return (r * math.cos(h), sign * r * math.sin(h), z)


def _fmt(p: tuple[float, ...]) -> str:
    return "(" + " ".join(f"{x:.10g}" for x in p) + ")"


def _grading(g) -> str:
    if isinstance(g, tuple):
        return "(" + " ".join(f"({a:.6g} {b:.6g} {c:.6g})" for a, b, c in g) + ")"
    return f"{g:.6g}"


def block_mesh_dict(lay: Layout) -> str:
    """The ``system/blockMeshDict`` of a layout, turned into the wedge (lengths in metres)."""
    index: dict[tuple[str, int], int] = {}
    verts: list[tuple[float, float, float]] = []
    for name, (r, z) in lay.points.items():
        for sign in (1, -1):
            if r == 0.0 and sign == -1:
                index[(name, sign)] = index[(name, 1)]  # the axis: one vertex for both planes
                continue
            index[(name, sign)] = len(verts)
            verts.append(_plane(r, z, sign))

    def hexa(b: Block) -> list[int]:
        return [index[(p, 1)] for p in b.corners] + [index[(p, -1)] for p in b.corners]

    lines = ["FoamFile { version 2.0; format ascii; class dictionary; object blockMeshDict; }", "scale 1;", ""]
    lines.append("vertices\n(")
    lines += [f"    {_fmt(v)}  // {i}" for i, v in enumerate(verts)]
    lines.append(");\n\nblocks\n(")
    for b in lay.blocks:
        g01, g32, g03, g12 = b.grading
        # edgeGrading: x1 edges 0-1 3-2 7-6 4-5, x2 edges 0-3 1-2 5-6 4-7, x3 edges
        eg = [g01, g32, g32, g01, g03, g12, g12, g03, 1.0, 1.0, 1.0, 1.0]
        lines.append(
            f"    hex ({' '.join(map(str, hexa(b)))}) ({b.n01} {b.n03} 1) edgeGrading ({' '.join(map(_grading, eg))})"
        )
    lines.append(");\n\nedges\n(")
    for (pa, pb), (r, z) in lay.arcs.items():
        for sign in (1, -1):
            lines.append(f"    arc {index[(pa, sign)]} {index[(pb, sign)]} {_fmt(_plane(r, z, sign))}")
    for (pa, pb), mids in lay.polylines.items():
        for sign in (1, -1):
            pts = " ".join(_fmt(_plane(r, z, sign)) for r, z in mids)
            lines.append(f"    polyLine {index[(pa, sign)]} {index[(pb, sign)]} ({pts})")
    lines.append(");\n\nboundary\n(")
    kinds = {"far": "patch", "vacuum": "patch", "axis": "empty"}
    for patch, sides in lay.patches.items():
        faces = []
        for bi, side in sides:
            h = hexa(lay.blocks[bi])
            i, j = int(side[0]), int(side[1])
            faces.append(f"({h[i]} {h[j]} {h[j + 4]} {h[i + 4]})")
        kind = kinds.get(patch, "wall")
        lines.append(f"    {patch}\n    {{\n        type {kind};\n        faces ({' '.join(faces)});\n    }}")
    for patch, sign in (("back", 1), ("front", -1)):
        faces = []
        for b in lay.blocks:
            h = hexa(b)
            faces.append(f"({h[0]} {h[3]} {h[2]} {h[1]})" if sign == 1 else f"({h[4]} {h[5]} {h[6]} {h[7]})")
        lines.append(f"    {patch}\n    {{\n        type wedge;\n        faces ({' '.join(faces)});\n    }}")
    lines.append(");\n\nmergePatchPairs ();")
    return "\n".join(lines) + "\n"
