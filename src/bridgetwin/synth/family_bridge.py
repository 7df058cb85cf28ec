"""Truth meshes of a family bridge (:mod:`bridgetwin.synth.family`), built with manifold3d.

Every solid is built in the straightened frame S = (σ, t, h) (station from the start of
the superstructure, offset right of the axis, height above the axis), where the deck is a
straight prism and a support line is a straight line; booleans happen there. Then each
solid's edges are refined to ``mesh_step`` and its vertices mapped to the project CRS by
the axis frame, so the deck follows the plan curve and the grade: a face that is flat in
S (a cap top under the girders) follows the grade as the girder soffit does, and faces
that touch in S touch in the CRS. Skew: the superstructure and the abutments are sheared
(σ += t tan skew), pier caps and walls are rotated about the pier centre.

The meshes are made with manifold3d and trimesh only (:mod:`bridgetwin.synth.solids`, not
bridgetwin.mesh), so the ground truth does not depend on the code it is used to measure.
"""

from __future__ import annotations

import math

import numpy as np

from bridgetwin.axis.frame import AxisFrame, axis_frame
from bridgetwin.core.errors import ParameterError
from bridgetwin.core.types import Alignment, ElementMesh
from bridgetwin.synth.family import (
    BeamSlabDeck,
    BentPier,
    BoxDeck,
    ColumnPier,
    FamilyParams,
    Guardrail,
    HammerheadPier,
    Parapet,
    Railing,
    SlabDeck,
    WallPier,
)
from bridgetwin.synth.solids import along, circle, rectangle, section, shear, stadium, union, vertical

FINE = 0.1  # terrain grid step where the ground meets the wing walls, metres


# --- the frame ---------------------------------------------------------------------------


def _extension(p: FamilyParams) -> float:
    """σ of the alignment start below 0: the abutment reaches this far behind the deck."""
    a, g = p.abutment, p.geometry
    reach = max(a.approach_length, a.wing_length * math.cos(math.radians(a.wing_flare_deg)))
    wide = p.deck.width / 2 + a.wing_thickness + a.wing_length * math.sin(math.radians(a.wing_flare_deg))
    return a.gap + a.back_thickness + reach + wide * abs(math.tan(math.radians(g.skew_deg))) + 1.0


def family_alignment(p: FamilyParams, step: float = 1.0) -> Alignment:
    """The axis (deck top centreline, continued over the abutments) from σ = -extension to
    length + extension: an arc or a line in plan, a constant grade; deck top at mid-length
    ``geometry.height`` above the valley floor. (M, 3) float64, CRS."""
    g = p.geometry
    e0 = _extension(p)
    total = g.length + 2 * e0
    s = np.linspace(0.0, total, max(int(np.ceil(total / step)) + 1, 2))
    heading = np.radians(g.heading_deg)
    if math.isfinite(g.radius):
        angle = heading + s / g.radius
        x = p.origin_e + g.radius * (np.sin(angle) - np.sin(heading))
        y = p.origin_n - g.radius * (np.cos(angle) - np.cos(heading))
    else:
        x = p.origin_e + s * np.cos(heading)
        y = p.origin_n + s * np.sin(heading)
    slope = g.grade_percent / 100.0
    z = p.valley_elevation + g.height + slope * (s - total / 2)
    return Alignment(np.column_stack([x, y, z]))


class _Frame:
    """S frame (σ, t, h) -> CRS through the axis frame (σ = station - e0)."""

    def __init__(self, frame: AxisFrame, e0: float) -> None:
        self.frame, self.e0 = frame, e0

    def xyz(self, sth: np.ndarray) -> np.ndarray:
        sth = np.asarray(sth, dtype=np.float64).reshape(-1, 3)
        return self.frame.from_sth(sth + np.array([self.e0, 0.0, 0.0]))


def _element(solid, frame: _Frame, step: float, class_name: str, instance: int) -> ElementMesh:
    """The closed mesh of ``solid`` (S frame), refined to ``step`` and mapped to the CRS,
    faces counter-clockwise seen from outside."""
    import trimesh

    if solid.is_empty():
        raise ParameterError(f"family bridge: {class_name} {instance} came out empty; check its parameters")
    mesh = solid.refine_to_length(step).to_mesh()
    vertices = frame.xyz(np.asarray(mesh.vert_properties[:, :3], dtype=np.float64))
    faces = np.asarray(mesh.tri_verts, dtype=np.int64)
    centre = vertices.mean(axis=0)
    if trimesh.Trimesh(vertices - centre, faces, process=False).volume < 0:
        faces = faces[:, ::-1].copy()
    return ElementMesh(vertices, faces, class_name, instance)


# --- cross-sections (t, h) ----------------------------------------------------------------


def deck_top(p: FamilyParams, t) -> np.ndarray:
    """h of the deck top (crowned) at offsets t, metres."""
    return -p.geometry.cross_fall_percent / 100.0 * np.abs(np.asarray(t, dtype=np.float64))


def _crowned(p: FamilyParams, half: float, thickness: float) -> np.ndarray:
    """A crowned slab from -half to half, ``thickness`` thick, (6, 2) (t, h)."""
    e = float(deck_top(p, half))
    return np.array([[-half, e - thickness], [0.0, -thickness], [half, e - thickness], [half, e], [0.0, 0.0], [-half, e]])


def girder_offsets(deck: BeamSlabDeck) -> np.ndarray:
    """(G,) t of the girder axes, left first, metres."""
    first = -deck.width / 2 + deck.overhang
    return first + deck.spacing * np.arange(deck.girders)


def girder_profile(p: FamilyParams, deck: BeamSlabDeck, t0: float, into_slab: float = 0.0) -> np.ndarray:
    """Outline (P, 2) of the girder at offset t0: web (and flanges) from the slab soffit
    (crowned, so the top follows it; ``into_slab`` metres higher) down to the common
    bottom h = -depth."""
    soffit = lambda t: float(deck_top(p, t)) - deck.slab_thickness + into_slab  # noqa: E731
    bottom = -deck.depth
    w = deck.web_width / 2
    (tf_w, tf_t), (bf_w, bf_t) = deck.top_flange, deck.bottom_flange
    top_half = tf_w / 2 if tf_w > 0 else w
    edge = [t0 - top_half, t0 + top_half]
    top = [(edge[0], soffit(edge[0]))]
    if edge[0] < 0 < edge[1]:
        top.append((0.0, soffit(0.0)))
    top.append((edge[1], soffit(edge[1])))
    right: list[tuple[float, float]] = []
    low_top = min(soffit(edge[0]), soffit(edge[1]))
    if tf_w > 0:
        right += [(t0 + tf_w / 2, low_top - tf_t), (t0 + w, low_top - tf_t)]
    if bf_w > 0:
        right += [(t0 + w, bottom + bf_t), (t0 + bf_w / 2, bottom + bf_t), (t0 + bf_w / 2, bottom)]
    else:
        right += [(t0 + w, bottom)]
    left = [(2 * t0 - t, h) for t, h in reversed(right)]
    return np.array([*top, *right, *left])


def box_profile(p: FamilyParams, deck: BoxDeck) -> tuple[np.ndarray, list[np.ndarray]]:
    """Outer outline and cell voids of a multi-cell box, (t, h)."""
    b, d, half = deck.bottom_width / 2, deck.depth, deck.width / 2
    web_top = b + deck.web_flare
    root = deck.cantilever_root - float(deck_top(p, web_top))
    edge = float(deck_top(p, half))
    outer = np.array([
        [-b, -d], [b, -d], [web_top, -root], [half, edge - deck.cantilever_tip], [half, edge], [0.0, 0.0],
        [-half, edge], [-half, edge - deck.cantilever_tip], [-web_top, -root],
    ])
    tw = deck.web_thickness
    h_bottom = -d + deck.bottom_thickness
    h_top = -deck.top_thickness + float(deck_top(p, web_top))
    c = deck.haunch

    def outer_inner(h):  # inner face of the right outer web at height h
        return b + deck.web_flare * (h + d) / (d - root) - tw

    width = deck.cell_width
    cells = []
    for k in range(deck.cells):
        left_base = -(b - tw) + k * (width + tw)
        right_base = left_base + width

        def left(h, k=k, base=left_base):
            return -outer_inner(h) if k == 0 else base

        def right(h, k=k, base=right_base):
            return outer_inner(h) if k == deck.cells - 1 else base

        cells.append(np.array([
            [left(h_bottom), h_bottom], [right(h_bottom), h_bottom], [right(h_top - c), h_top - c],
            [right(h_top) - c, h_top], [left(h_top) + c, h_top], [left(h_top - c), h_top - c],
        ]))
    return outer, cells


def slab_profile(p: FamilyParams, deck: SlabDeck) -> np.ndarray:
    half, bottom = deck.width / 2, deck.bottom_half_width
    edge = float(deck_top(p, half))
    soffit = -deck.depth
    return np.array([
        [-bottom, soffit], [bottom, soffit], [half, edge - deck.edge_thickness], [half, edge], [0.0, 0.0],
        [-half, edge], [-half, edge - deck.edge_thickness],
    ])


def superstructure_bottom(p: FamilyParams) -> float:
    """h of the superstructure's lowest face (girder, box or slab soffit), metres."""
    return -p.deck.depth


# --- terrain -----------------------------------------------------------------------------


class FamilyTerrain:
    """The ground: a valley (like :class:`bridgetwin.synth.bridge.Terrain`) with a road
    embankment behind each abutment, held between the wing walls and falling at 1:1.5
    beyond their ends. Heights are above the axis, in the S frame."""

    def __init__(self, p: FamilyParams, rng: np.random.Generator) -> None:
        self.p = p
        k = 3
        self.waves = np.column_stack([
            rng.uniform(40, 120, k) * rng.choice([-1, 1], k), rng.uniform(30, 90, k) * rng.choice([-1, 1], k),
            rng.uniform(0, 2 * np.pi, k), np.full(k, 1.0 / k),
        ])
        self.drop = p.deck.depth + p.abutment.ground_drop
        self.tan_skew = math.tan(math.radians(p.geometry.skew_deg))

    def natural(self, s, t):
        p = self.p
        u = np.clip(np.asarray(s) / p.length, 0.0, 1.0)
        base = -self.drop - (p.geometry.height - self.drop) * np.sin(np.pi * u) ** 0.8
        wave = sum(w * np.sin(2 * np.pi * (np.asarray(s) / ls + np.asarray(t) / lt) + ph) for ls, lt, ph, w in self.waves)
        return base + p.terrain_roughness * wave

    def h(self, s, t):
        """(N,) ground height at (σ, t), metres above the axis."""
        s, t = np.asarray(s, dtype=np.float64), np.asarray(t, dtype=np.float64)
        p, a = self.p, self.p.abutment
        nat = self.natural(s, t)
        out = nat.copy()
        theta = math.radians(a.wing_flare_deg)
        d0 = -(a.gap + a.back_thickness)
        tail = d0 - a.wing_length * math.cos(theta)
        thick = a.wing_thickness / math.cos(theta)  # across t
        half = p.deck.width / 2
        road = deck_top(p, t)
        at = np.abs(t)
        for end in (0, 1):
            d = (s - t * self.tan_skew) if end == 0 else (p.length - (s - t * self.tan_skew))
            zone = d < d0
            if not zone.any():
                continue
            inner = half + (d0 - np.maximum(d, tail)) * math.tan(theta)
            fill = road - np.where((d >= d0 - a.approach_length) & (at <= half + 1e-9), a.approach_thickness, 0.0)
            x = (at - inner) / thick  # 0 at the inner face of the wall, 1 at its outer face
            held = np.clip((0.5 - x) / 0.3, 0.0, 1.0)  # 1 inside, 0 from mid-wall outwards
            beside = np.where(d >= tail, 0.0, np.clip((tail - d) / 2.0, 0.0, 1.0))
            slope = np.maximum(nat, fill - np.maximum(at - inner, 0.0) / 1.5)
            outside = nat + beside * (slope - nat)
            value = held * fill + (1 - held) * outside
            out = np.where(zone, value, out)
        return out


def _grid(p: FamilyParams, e0: float) -> tuple[np.ndarray, np.ndarray]:
    """σ and t nodes of the terrain grid: coarse, and fine where the ground meets the
    abutments."""
    a = p.abutment
    theta = math.radians(a.wing_flare_deg)
    wide = p.deck.width / 2 + a.wing_length * math.sin(theta) + a.wing_thickness / math.cos(theta)
    reach_t = wide + p.terrain_margin
    tan = abs(math.tan(math.radians(p.geometry.skew_deg)))
    s_lo, s_hi = -e0 - p.terrain_margin, p.length + e0 + p.terrain_margin
    s = [np.arange(s_lo, s_hi + 1e-9, p.terrain_step), [s_hi]]
    shift = (wide + 1.0) * tan
    d0 = -(a.gap + a.back_thickness)
    tail = d0 - a.wing_length * math.cos(theta)
    lo, hi = tail - 3.0 - shift, a.seat_front + 0.5 + shift
    s += [np.arange(lo, hi, FINE), p.length - np.arange(lo, hi, FINE)]
    t = [np.arange(-reach_t, reach_t + 1e-9, p.terrain_step), [reach_t, 0.0]]
    band = np.arange(p.deck.width / 2 - 0.3, wide + 0.5, FINE)
    t += [band, -band]
    s = np.unique(np.round(np.concatenate(s), 6))
    t = np.unique(np.round(np.concatenate(t), 6))
    return s, t


def terrain_mesh(p: FamilyParams, frame: _Frame, terrain: FamilyTerrain) -> ElementMesh:
    """The ground as an open grid surface (class "ground") facing the sky."""
    s, t = _grid(p, frame.e0)
    ss, tt = np.meshgrid(s, t, indexing="ij")
    vertices = frame.xyz(np.column_stack([ss.ravel(), tt.ravel(), terrain.h(ss.ravel(), tt.ravel())]))
    ns, nt = len(s), len(t)
    idx = np.arange(ns * nt).reshape(ns, nt)
    a, b, c, d = idx[:-1, :-1].ravel(), idx[1:, :-1].ravel(), idx[1:, 1:].ravel(), idx[:-1, 1:].ravel()
    faces = np.concatenate([np.column_stack([a, b, c]), np.column_stack([a, c, d])])
    tri = vertices[faces[:1]]
    if np.cross(tri[0, 1] - tri[0, 0], tri[0, 2] - tri[0, 0])[2] < 0:
        faces = faces[:, ::-1].copy()
    return ElementMesh(vertices, faces, "ground", 1)


# --- supports ----------------------------------------------------------------------------


def _placed(solid, station: float, skew_deg: float):
    """A solid built about (σ, t) = (0, 0) with 'along' = +σ, rotated by the skew about
    the vertical and moved to the support axis at ``station``."""
    a = math.radians(skew_deg)
    # along = (cos a, -sin a), across = (sin a, cos a) in (σ, t)
    matrix = np.array([[math.cos(a), math.sin(a), 0.0, station], [-math.sin(a), math.cos(a), 0.0, 0.0],
                       [0.0, 0.0, 1.0, 0.0]])
    return solid.transform(matrix)


def _footprint_ground(terrain: FamilyTerrain, plan_local: np.ndarray, station: float, skew_deg: float) -> float:
    """Lowest natural ground under a local plan polygon (along, across) placed at the pier."""
    a = math.radians(skew_deg)
    u, v = plan_local[:, 0], plan_local[:, 1]
    s = station + u * math.cos(a) + v * math.sin(a)
    t = -u * math.sin(a) + v * math.cos(a)
    s = np.append(s, station)
    t = np.append(t, 0.0)
    return float(terrain.natural(s, t).min())


def _column_plan(shape: str, size: float, thickness: float, segments: int, centre_v: float = 0.0) -> np.ndarray:
    if shape == "round":
        return circle(size / 2, segments, (0.0, centre_v))
    return rectangle(thickness / 2, size / 2) + np.array([0.0, centre_v])


def _pier_solids(p: FamilyParams, terrain: FamilyTerrain, station: float) -> list[tuple[str, object]]:
    """(class, solid) of the pier at support ``station``, S frame, columns left first."""
    pier, deck = p.pier, p.deck
    skew = p.geometry.skew_deg
    top = superstructure_bottom(p)
    segments = p.circle_segments
    embed = p.abutment.embedment
    reach = deck.bottom_half_width
    # the sheared superstructure: its bottom spans the support line over 'reach' / cos(skew)
    reach = reach / math.cos(math.radians(skew))
    out: list[tuple[str, object]] = []

    def foot(plan) -> float:  # embedded below the lowest ground under the column
        return _footprint_ground(terrain, plan, station, skew) - embed

    if isinstance(pier, BentPier):
        half = reach + pier.cap_overhang
        cap_bottom = top - pier.cap_depth
        cap = _placed(vertical(rectangle(pier.cap_width / 2, half), cap_bottom, top), station, skew)
        edge = half - max(pier.column_size / 2 + 0.3, pier.cap_overhang + pier.column_size / 2)
        offsets = np.linspace(-edge, edge, pier.columns)
        columns = []
        for v in offsets:
            plan = _column_plan(pier.column_shape, pier.column_size, pier.column_thickness, segments, float(v))
            bottom = foot(plan)
            into = 0.05 if pier.cap_class == pier.column_class else 0.0  # one solid when one element
            columns.append(_placed(vertical(plan, bottom, cap_bottom + into), station, skew))
        if pier.cap_class == pier.column_class:
            out.append((pier.column_class, union([cap, *columns])))
        else:
            out += [(pier.column_class, c) for c in columns]
            out.append((pier.cap_class, cap))
        return out
    if isinstance(pier, HammerheadPier):
        half = reach + pier.head_overhang
        head_bottom = top - pier.head_depth
        col_half = pier.column_size / 2
        tip_bottom = top - pier.head_tip_depth
        elevation = np.array([[-col_half, head_bottom], [col_half, head_bottom], [half, tip_bottom], [half, top],
                              [-half, top], [-half, tip_bottom]])
        from manifold3d import Manifold

        # (across, h) extruded along z -> (along = z - w/2, across, h)
        head = Manifold.extrude(section(elevation), pier.head_width).transform(
            np.array([[0.0, 0.0, 1.0, -pier.head_width / 2], [1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0]]))
        head = _placed(head, station, skew)
        plan = _column_plan(pier.column_shape, pier.column_size, pier.column_thickness, segments)
        bottom = foot(plan)
        one = pier.head_class == pier.column_class
        shaft = _placed(vertical(plan, bottom, head_bottom + (0.05 if one else 0.0)), station, skew)
        if one:
            return [(pier.column_class, union([shaft, head]))]
        return [(pier.column_class, shaft), (pier.head_class, head)]
    if isinstance(pier, ColumnPier):
        plan = _column_plan(pier.shape, pier.size, pier.thickness, segments)
        bottom = foot(plan)
        return [(pier.column_class, _placed(vertical(plan, bottom, top), station, skew))]
    if isinstance(pier, WallPier):
        width = pier.width if pier.width > 0 else 2 * deck.bottom_half_width - 0.2
        r = pier.thickness / 2
        plan = stadium(width / 2 - r, r, segments) if pier.rounded else rectangle(r, width / 2)
        bottom = foot(plan)
        return [(pier.column_class, _placed(vertical(plan, bottom, top), station, skew))]
    raise ParameterError(f"family bridge: unknown pier type {type(pier).__name__}")


def _abutment_solids(p: FamilyParams, terrain: FamilyTerrain, end: int) -> list[tuple[str, object]]:
    """(class, solid) of the abutment at the start (end 0) or end (1): seat, back wall,
    wing walls (left, right) and approach slab; S frame, sheared by the skew."""
    a, deck = p.abutment, p.deck
    half = deck.width / 2
    theta = math.radians(a.wing_flare_deg)
    d0 = -(a.gap + a.back_thickness)
    seat_top = superstructure_bottom(p)
    wide = half + a.wing_thickness  # the seat and back wall reach under the wing walls
    tan = math.tan(math.radians(p.geometry.skew_deg))

    def placed(solid):
        if end == 1:  # mirror d -> length - d
            solid = solid.transform(np.array([[-1.0, 0.0, 0.0, p.length], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0]]))
        return shear(solid, tan)

    def lowest(d_range, t_range) -> float:
        dd, tt = np.meshgrid(np.linspace(*d_range, 5), np.linspace(*t_range, 9), indexing="ij")
        s = dd if end == 0 else p.length - dd
        s = s + tt * tan
        return float(terrain.natural(s.ravel(), tt.ravel()).min()) - a.embedment

    bottom = lowest((d0, a.seat_front), (-wide, wide))
    seat = along(np.array([[-wide, bottom], [wide, bottom], [wide, seat_top], [-wide, seat_top]]), d0, a.seat_front)
    one = a.seat_class == a.back_class
    foot = seat_top - (0.05 if one else 0.0)  # one element: the wall reaches into the seat
    edge = float(deck_top(p, wide))
    back = along(np.array([[-wide, foot], [wide, foot], [wide, edge], [0.0, 0.0], [-wide, edge]]), d0, -a.gap)
    if one:
        parts = [(a.back_class, placed(union([seat, back])))]
    else:
        parts = [(a.seat_class, placed(seat)), (a.back_class, placed(back))]
    thick = a.wing_thickness / math.cos(theta)
    direction = np.array([-math.cos(theta), math.sin(theta)])  # (d, |t|) away from the bridge
    top = float(deck_top(p, half))
    wings = []
    for side in (-1, 1):
        root_in = np.array([d0, half])
        root_out = np.array([d0, half + thick])
        corners = np.array([root_in, root_out, root_out + a.wing_length * direction, root_in + a.wing_length * direction])
        wall_bottom = lowest((corners[:, 0].min(), d0), tuple(sorted((side * half, side * corners[:, 1].max()))))
        plan = np.column_stack([corners[:, 0], side * corners[:, 1]])
        wings.append((a.wing_class, placed(vertical(plan, wall_bottom, top))))
    parts += wings
    approach = along(_crowned(p, half, a.approach_thickness), d0 - a.approach_length, d0)
    parts.append((a.approach_class, placed(approach)))
    return parts


# --- superstructure and barriers -------------------------------------------------------


def _deck_solids(p: FamilyParams) -> list[tuple[str, object]]:
    deck, length = p.deck, p.length
    if isinstance(deck, BeamSlabDeck):
        slab = along(_crowned(p, deck.width / 2, deck.slab_thickness), 0.0, length)
        one = deck.girder_class == deck.slab_class  # labelled as one element: slab and girders
        lap = deck.slab_thickness / 2 if one else 0.0  # reaching into the slab, the union is one solid
        girders = [along(girder_profile(p, deck, float(t0), lap), 0.0, length) for t0 in girder_offsets(deck)]
        if one:
            return [(deck.slab_class, union([slab, *girders]))]
        return [(deck.slab_class, slab), *((deck.girder_class, g) for g in girders)]
    if isinstance(deck, BoxDeck):
        outer, cells = box_profile(p, deck)
        return [(deck.box_class, along(outer, 0.0, length, cells))]
    if isinstance(deck, SlabDeck):
        slab = along(slab_profile(p, deck), 0.0, length)
        if deck.voids:
            r = deck.void_diameter / 2
            centre_h = -deck.depth / 2 - 0.05
            reach = deck.bottom_half_width - 0.3 - r
            offsets = np.linspace(-reach, reach, deck.voids) if deck.voids > 1 else np.zeros(1)
            voids = [along(circle(r, p.circle_segments, (float(t), centre_h)), deck.void_end, length - deck.void_end)
                     for t in offsets]
            slab = slab - union(voids)
        return [(deck.slab_class, slab)]
    raise ParameterError(f"family bridge: unknown deck type {type(deck).__name__}")


def post_stations(p: FamilyParams) -> np.ndarray:
    """(K,) σ of the barrier posts on the (unsheared) deck, metres; empty for a parapet."""
    b, length = p.barrier, p.length
    if not isinstance(b, (Railing, Guardrail)):
        return np.zeros(0)
    count = int(math.floor((length - 0.3) / b.post_spacing)) + 1
    first = (length - (count - 1) * b.post_spacing) / 2
    return first + b.post_spacing * np.arange(count)


def _barrier_solids(p: FamilyParams, side: int):
    """The barrier on the left (side -1) or right (+1) deck edge, S frame, unsheared."""
    from manifold3d import Manifold

    b, half, length = p.barrier, p.deck.width / 2, p.length
    if isinstance(b, Parapet):
        edge = float(deck_top(p, half))
        inner = half - b.base_width
        base = float(deck_top(p, inner))
        profile = np.array([[half, edge], [inner, base], [half - b.top_width, base + b.height], [half, base + b.height]])
        return along(profile * np.array([side, 1.0]), 0.0, length)
    if isinstance(b, Railing):
        t0 = side * (half - b.inset)
        base = float(deck_top(p, abs(t0) - b.post_size / 2))  # the post's higher foot corner
        rails = []
        for k in range(b.rails):
            h = base + b.height - k * (b.height - 0.2) / max(b.rails, 1) if k else base + b.height
            r = b.rail_size / 2
            rails.append(along(np.array([[t0 - r, h - 2 * r], [t0 + r, h - 2 * r], [t0 + r, h], [t0 - r, h]]),
                               0.05, length - 0.05))
        posts = [Manifold.cube((b.post_size, b.post_size, b.height)).translate(
            (s - b.post_size / 2, t0 - b.post_size / 2, base)) for s in post_stations(p)]
        return union([*rails, *posts])
    if isinstance(b, Guardrail):
        t0 = side * (half - b.inset)
        base = float(deck_top(p, abs(t0) - b.post_size / 2))
        posts = [Manifold.cube((b.post_size, b.post_size, b.height)).translate(
            (s - b.post_size / 2, t0 - b.post_size / 2, base)) for s in post_stations(p)]
        face = t0 - side * (b.post_size / 2 - 0.01)  # the beam reaches 1 cm into the posts
        road = face - side * b.beam_depth
        top = base + b.height - b.beam_top
        beam = along(np.array([[face, top - b.beam_height], [road, top - b.beam_height], [road, top], [face, top]]),
                     0.05, length - 0.05)
        return union([beam, *posts])
    raise ParameterError(f"family bridge: unknown barrier type {type(b).__name__}")


# --- the bridge ---------------------------------------------------------------------------


def build_family_bridge(p: FamilyParams, rng: np.random.Generator | None = None):
    """Every element mesh of the family bridge ``p`` and its ground.

    rng : draws the terrain undulation; None = a fixed seed.
    Instances are numbered along the stations, left before right at one station.
    Returns a :class:`bridgetwin.synth.bridge.SynthBridge` whose ``design_stations``
    name the stations design templates are cut at (alignment stations, metres).
    """
    from bridgetwin.synth.types import SynthBridge

    rng = np.random.default_rng(0) if rng is None else rng
    alignment = family_alignment(p)
    e0 = _extension(p)
    frame = _Frame(axis_frame(alignment, step=0.5), e0)
    terrain = FamilyTerrain(p, rng)
    g = p.geometry
    tan = math.tan(math.radians(g.skew_deg))
    step = p.mesh_step
    numbered: dict[str, int] = {}
    elements: list[ElementMesh] = []

    def add(class_name, solid):
        numbered[class_name] = numbered.get(class_name, 0) + 1
        elements.append(_element(solid, frame, step, class_name, numbered[class_name]))

    for class_name, solid in _deck_solids(p):
        add(class_name, shear(solid, tan))
    for side in (-1, 1):
        add(p.barrier.barrier_class, shear(_barrier_solids(p, side), tan))
    supports = g.support_stations
    for station in supports[1:-1]:
        for class_name, solid in _pier_solids(p, terrain, station):
            add(class_name, solid)
    for end in (0, 1):
        for class_name, solid in _abutment_solids(p, terrain, end):
            add(class_name, solid)
    a = p.abutment
    d0 = -(a.gap + a.back_thickness)
    first_span = 0.5 * (supports[0] + supports[1])
    theta = math.radians(a.wing_flare_deg)
    wing_t = -(p.deck.width / 2 + 0.5 * a.wing_thickness / math.cos(theta) + 0.5 * a.wing_length * math.sin(theta))
    stations = {
        "span": first_span,
        "seat": supports[0] * 0.5 + 0.5 * min(a.seat_front, supports[0] + 0.3),
        "back_wall": d0 + 0.5 * a.back_thickness,
        # through the middle of the left wing wall of the first abutment (a skewed
        # abutment moves it along the axis)
        "wing": d0 - 0.5 * a.wing_length * math.cos(theta) + wing_t * tan,
        "approach": d0 - 0.5 * a.approach_length,
    }
    if len(supports) > 2:
        stations["pier"] = supports[1]
    posts = post_stations(p)
    if len(posts):
        # railing posts stand apart: one section through a post of the left barrier, the
        # span section midway between two
        left = -(p.deck.width / 2 - p.barrier.inset)
        k = int(np.argmin(np.abs(posts - first_span)))
        stations["post"] = float(posts[k]) + left * tan
        stations["span"] = stations["post"] + 0.5 * p.barrier.post_spacing
    return SynthBridge(
        params=p,
        alignment=alignment,
        elements=tuple(elements),
        terrain=terrain_mesh(p, frame, terrain),
        pier_stations=tuple(float(s + e0) for s in supports[1:-1]),
        support_stations=tuple(float(s + e0) for s in supports),
        design_stations={k: float(v + e0) for k, v in stations.items()},
    )
