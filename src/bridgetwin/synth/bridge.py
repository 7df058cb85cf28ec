"""A parametric reinforced-concrete box-girder road bridge with ground truth.

Geometry is built in the station / offset / height frame of the axis (deck top centreline,
= top of the girder) with manifold3d and mapped to the project CRS with
:mod:`bridgetwin.axis.frame` (:mod:`bridgetwin.synth.solids`; not with
:mod:`bridgetwin.mesh`, whose sweeps the truth is meant to measure).
Elements touch but do not overlap: bearings sit between flat support tops and the girder
soffit, the pavement lies on the girder top between the guardrail kerbs, the divider on the
pavement, the drain pipes hang a few centimetres under the cantilevers.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bridgetwin.axis.frame import AxisFrame, axis_frame
from bridgetwin.core.types import Alignment, ElementMesh
from bridgetwin.core.errors import ParameterError
from bridgetwin.synth.params import BridgeParams
from bridgetwin.synth.types import SynthBridge
from bridgetwin.synth.solids import along, circle, mesh, swept, union, vertical


# --- axis ------------------------------------------------------------------------------


def make_alignment(p: BridgeParams, step: float = 1.0) -> Alignment:
    """The axis polyline from station 0 to the girder length, one point every ``step`` m.

    (M, 3) float64, project CRS: a circular arc (or a line) in plan, a constant slope in z.
    The deck top is ``p.height`` above the valley floor at mid-length.
    """
    length = p.length
    s = np.linspace(0.0, length, max(int(np.ceil(length / step)) + 1, 2))
    heading = np.radians(p.heading_deg)
    if np.isfinite(p.radius):
        angle = heading + s / p.radius
        x = p.origin_e + p.radius * (np.sin(angle) - np.sin(heading))
        y = p.origin_n - p.radius * (np.cos(angle) - np.cos(heading))
    else:
        x = p.origin_e + s * np.cos(heading)
        y = p.origin_n + s * np.sin(heading)
    slope = p.slope_percent / 100.0
    z_start = p.valley_elevation + p.height - slope * length / 2
    return Alignment(np.column_stack([x, y, z_start + slope * s]))


# --- profiles in (t, h) ----------------------------------------------------------------


def girder_profile(p: BridgeParams) -> tuple[np.ndarray, np.ndarray]:
    """Outer outline (P, 2) and cell void (Q, 2) of the box girder, (t, h) metres."""
    b, d, half = p.bottom_width / 2, p.girder_depth, p.deck_width / 2
    web_top = b + p.web_flare
    root, tip = p.cantilever_root_thickness, p.cantilever_tip_thickness
    outer = np.array(
        [[-b, -d], [b, -d], [web_top, -root], [half, -tip], [half, 0.0],
         [-half, 0.0], [-half, -tip], [-web_top, -root]]
    )

    def inner(h):  # half-width of the cell at height h
        return b + p.web_flare * (h + d) / (d - root) - p.web_thickness

    bottom, top, c = -d + p.bottom_slab_thickness, -p.top_slab_thickness, p.haunch
    cell = np.array(
        [[-inner(bottom), bottom], [inner(bottom), bottom], [inner(top - c), top - c],
         [inner(top) - c, top], [-(inner(top) - c), top], [-inner(top - c), top - c]]
    )
    return outer, cell


def soffit_height(p: BridgeParams, t: float) -> float:
    """Height h of the cantilever soffit at offset ``t`` (|t| beyond the web), metres."""
    web_top, half = p.bottom_width / 2 + p.web_flare, p.deck_width / 2
    f = (abs(t) - web_top) / (half - web_top)
    return -(p.cantilever_root_thickness + f * (p.cantilever_tip_thickness - p.cantilever_root_thickness))


def guardrail_profile(p: BridgeParams, side: int) -> np.ndarray:
    """Kerb and parapet on the deck edge; side -1 = left (t < 0), +1 = right. (P, 2)."""
    half = p.deck_width / 2
    a = np.array(
        [[half, 0.0], [half - p.guardrail_width, 0.0], [half - p.guardrail_width, p.kerb_height],
         [half - p.parapet_thickness, p.kerb_height], [half - p.parapet_thickness, p.guardrail_height],
         [half, p.guardrail_height]]
    )
    return a * np.array([side, 1.0])


def pavement_profile(p: BridgeParams) -> np.ndarray:
    """Asphalt layer between the guardrail kerbs on the girder top, (4, 2)."""
    inner = p.deck_width / 2 - p.guardrail_width
    return np.array([[-inner, 0.0], [inner, 0.0], [inner, p.pavement_thickness], [-inner, p.pavement_thickness]])


def divider_profile(p: BridgeParams) -> np.ndarray:
    """New-Jersey road divider standing on the pavement, (8, 2)."""
    nj = np.array(
        [[-0.30, 0.0], [0.30, 0.0], [0.30, 0.075], [0.19, 0.25], [0.075, 0.81],
         [-0.075, 0.81], [-0.19, 0.25], [-0.30, 0.075]]
    )
    scale = np.array([p.divider_base_width / 0.6, p.divider_height / 0.81])
    return nj * scale + np.array([0.0, p.pavement_thickness])


def drain_pipe_profile(p: BridgeParams, side: int) -> np.ndarray:
    """Circle of the drain pipe under the cantilever, side -1 left, +1 right. (P, 2)."""
    r = p.drain_pipe_diameter / 2
    t = side * p.drain_pipe_offset
    top = min(soffit_height(p, t - r), soffit_height(p, t + r))
    return circle(r, p.circle_segments, (t, top - p.drain_pipe_gap - r), phase=0.0)


# --- terrain ---------------------------------------------------------------------------


@dataclass(frozen=True)
class Terrain:
    """The valley: ground height as a function of station and offset.

    Height above the axis at station s: ``-drop`` at and beyond the abutments, falling to
    ``-height`` at mid-length; plus a smooth random undulation of amplitude ``roughness``.
    """

    length: float
    drop: float
    depth: float
    roughness: float
    waves: np.ndarray  # (K, 4): wavelength along s, wavelength along t, phase, weight

    def h(self, s: np.ndarray, t: np.ndarray) -> np.ndarray:
        """Ground height above the axis at (s, t), metres; arrays of one shape."""
        u = np.clip(np.asarray(s) / self.length, 0.0, 1.0)
        base = -self.drop - (self.depth - self.drop) * np.sin(np.pi * u) ** 0.8
        wave = sum(
            w * np.sin(2 * np.pi * (np.asarray(s) / ls + np.asarray(t) / lt) + phase)
            for ls, lt, phase, w in self.waves
        )
        return base + self.roughness * wave

    def z(self, frame: AxisFrame, xy: np.ndarray) -> np.ndarray:
        """(N,) ground elevation under plan points ``xy`` (N, 2), metres, CRS."""
        xy = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
        sth = frame.to_sth(np.column_stack([xy, np.zeros(len(xy))]))
        return frame.position(sth[:, 0])[:, 2] + self.h(sth[:, 0], sth[:, 1])


def make_terrain(p: BridgeParams, rng: np.random.Generator) -> Terrain:
    """The valley under bridge ``p`` with random undulations drawn from ``rng``."""
    k = 3
    waves = np.column_stack(
        [rng.uniform(40, 120, k) * rng.choice([-1, 1], k), rng.uniform(30, 90, k) * rng.choice([-1, 1], k),
         rng.uniform(0, 2 * np.pi, k), np.full(k, 1.0 / k)]
    )
    drop = p.girder_depth + p.bearing_height + p.abutment_ground_drop
    return Terrain(p.length, drop, p.height, p.terrain_roughness, waves)


def terrain_mesh(p: BridgeParams, frame: AxisFrame, terrain: Terrain) -> ElementMesh:
    """The ground as an open grid surface (class "ground"), following the axis in plan and
    reaching ``terrain_margin`` beyond the deck edges and the abutments."""
    reach = p.abutment_gap + p.abutment_back_thickness + p.terrain_margin
    s = np.linspace(-reach, p.length + reach, int(np.ceil((p.length + 2 * reach) / p.terrain_step)) + 1)
    half = p.deck_width / 2 + p.terrain_margin
    t = np.linspace(-half, half, int(np.ceil(2 * half / p.terrain_step)) + 1)
    ss, tt = np.meshgrid(s, t, indexing="ij")
    vertices = frame.from_sth(np.column_stack([ss.ravel(), tt.ravel(), terrain.h(ss, tt).ravel()]))
    ns, nt = len(s), len(t)
    idx = np.arange(ns * nt).reshape(ns, nt)
    a, b, c, d = idx[:-1, :-1].ravel(), idx[1:, :-1].ravel(), idx[1:, 1:].ravel(), idx[:-1, 1:].ravel()
    faces = np.concatenate([np.column_stack([a, b, c]), np.column_stack([a, c, d])])
    normal_z = np.cross(vertices[faces[0, 1]] - vertices[faces[0, 0]], vertices[faces[0, 2]] - vertices[faces[0, 0]])[2]
    if normal_z < 0:  # face the sky
        faces = faces[:, ::-1].copy()
    return ElementMesh(vertices, faces, "ground", 1)


# --- elements --------------------------------------------------------------------------


def _stations(start: float, end: float, step: float) -> np.ndarray:
    return np.linspace(start, end, max(int(np.ceil((end - start) / step)) + 1, 2))


def _sweep(frame: AxisFrame, outer: np.ndarray, holes: list[np.ndarray], stations: np.ndarray, what: str):
    """The profile ``outer`` (P, 2) (t, h) with voids ``holes`` swept along the axis
    through ``stations`` (S,): vertices (S * P', 3) CRS and outward faces."""
    return mesh(swept(outer, stations, holes), frame.from_sth, what)


def _hull(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Convex hull of (N, 3) points as an outward mesh, computed about their centroid."""
    import trimesh

    centre = points.mean(axis=0)
    hull = trimesh.convex.convex_hull(points - centre)
    return np.asarray(hull.vertices) + centre, np.asarray(hull.faces)


@dataclass(frozen=True)
class _Support:
    station: float
    across: np.ndarray  # (2,) unit vector along the bearing line in plan, pointing right
    along: np.ndarray  # (2,) unit vector normal to it (forward)
    top_z: float  # the flat top the bearings stand on


def _support(p: BridgeParams, frame: AxisFrame, station: float, skew_deg: float) -> _Support:
    right = frame.right(np.array([station]))[0]
    angle = np.radians(skew_deg)
    rot = np.array([[np.cos(angle), -np.sin(angle)], [np.sin(angle), np.cos(angle)]])
    across = rot @ right
    along = np.array([-across[1], across[0]])
    top_z = float(frame.position(np.array([station]))[0, 2]) - p.girder_depth - p.bearing_height
    return _Support(station, across, along, top_z)


def _bearing_offset(p: BridgeParams, pier: bool) -> float:
    """|distance| of the bearing centres from the axis along the bearing line, metres:
    under the webs, but every corner at least 5 cm inside the girder soffit and the pier."""
    a = p.bearing_size / 2
    skew = np.radians(abs(p.pier_skew_deg)) if pier else 0.0
    reach = a * (np.cos(skew) + np.sin(skew))  # half-extent of a bearing across the axis
    offset = min(p.bottom_width / 2 - p.web_thickness / 2, (p.bottom_width / 2 - 0.05 - reach) / np.cos(skew))
    if pier and p.pier_shape == "circular" and p.pier_head_height == 0:
        return min(offset, p.pier_width / 2 - a * np.sqrt(2) - 0.05)
    if pier and p.pier_shape == "circular":
        return offset  # on the pier head, under the webs
    if pier:
        return min(offset, p.pier_width / 2 - a - 0.1)
    return offset


def _bearings(p: BridgeParams, frame: AxisFrame, support: _Support, offset: float) -> list[tuple]:
    """Two bearings on a support (left first): bottom flat on the support top, top on the
    girder soffit."""
    centre = frame.position(np.array([support.station]))[0, :2]
    a = p.bearing_size / 2
    corners = np.array([[-a, -a], [a, -a], [a, a], [-a, a]])
    meshes = []
    for side in (-1, 1):
        c = centre + side * offset * support.across
        xy = c + corners[:, :1] * support.along + corners[:, 1:] * support.across
        s = frame.to_sth(np.column_stack([xy, np.zeros(4)]))[:, 0]
        top = frame.position(s)[:, 2] - p.girder_depth
        points = np.concatenate(
            [np.column_stack([xy, np.full(4, support.top_z)]), np.column_stack([xy, top])]
        )
        meshes.append(_hull(points))
    return meshes


def _rectangle(along: float, across: float) -> np.ndarray:
    """(4, 2) corners (along, across) of a centred rectangle, counter-clockwise."""
    a, b = along / 2, across / 2
    return np.array([[-a, -b], [a, -b], [a, b], [-a, b]])


def pier_head_width(p: BridgeParams) -> float:
    """Across-axis width of the head of a circular pier: the bearings plus 10 cm, metres."""
    return 2 * (_bearing_offset(p, True) + p.bearing_size / 2 + 0.1)


def _pier(p: BridgeParams, frame: AxisFrame, terrain: Terrain, support: _Support):
    """A rectangular pier, or a circular column with a rectangular head; flat top at the
    support height, bottom ``pier_embedment`` below the lowest ground under it."""
    centre = frame.position(np.array([support.station]))[0, :2]

    def plan(local):
        return centre + local[:, :1] * support.along + local[:, 1:] * support.across

    circular = p.pier_shape == "circular"
    if circular:
        local = circle(p.pier_width / 2, p.circle_segments, phase=0.0)
    else:
        local = _rectangle(p.pier_thickness, p.pier_width)
    footprint = plan(local)
    probe = np.concatenate([footprint, centre[None]])
    bottom = float(terrain.z(frame, probe).min()) - p.pier_embedment
    head = p.pier_head_height if circular else 0.0
    if support.top_z - head - bottom < 1.0 + p.pier_embedment:
        raise ParameterError(
            f"bridge parameter 'pier_head_height': the pier at station {support.station:.1f} m is "
            "too short for its head; lower the head or raise the deck ('height')"
        )
    # built about (centre, top), for precision in the CRS
    origin = np.array([*centre, support.top_z])

    def place(v: np.ndarray) -> np.ndarray:
        return v + origin

    what = f"pier at station {support.station:.1f} m"
    if head == 0:
        return mesh(vertical(footprint - centre, bottom - support.top_z, 0.0), place, what)
    overlap = 0.05  # the column reaches into the head, so the union is one solid
    column = vertical(footprint - centre, bottom - support.top_z, overlap - head)
    cap = vertical(plan(_rectangle(p.pier_width, pier_head_width(p))) - centre, -head, 0.0)
    return mesh(union([column, cap]), place, what)


def _abutment(p: BridgeParams, frame: AxisFrame, terrain: Terrain, end: int, seat_z: float):
    """L-shaped abutment (seat and back wall) at the start (end=0) or end (end=1)."""
    station = 0.0 if end == 0 else p.length
    direction = 1.0 if end == 0 else -1.0  # from the abutment towards the span
    position = frame.position(np.array([station]))[0]
    tangent = frame.tangent(np.array([station]))[0]
    right = frame.right(np.array([station]))[0]
    half = p.deck_width / 2
    back = p.abutment_gap + p.abutment_back_thickness
    # the seat's plan corners, for the ground below it
    ds = np.array([-back, p.abutment_seat_front]) * direction
    plan = np.array([position[:2] + a * tangent + b * right for a in ds for b in (-half, 0.0, half)])
    bottom = float(terrain.z(frame, plan).min()) - p.pier_embedment
    # a straight local axis across the bridge, from the left deck edge: its stations run
    # along `right`, its offsets along -tangent, its heights from the girder top at the end
    start = np.array([*(position[:2] - half * right), position[2]])
    basis = np.array([[*right, 0.0], [*(-tangent), 0.0], [0.0, 0.0, 1.0]])

    def place(v: np.ndarray) -> np.ndarray:
        return start + v @ basis

    top = p.pavement_thickness
    seat = seat_z - position[2]
    low = bottom - position[2]
    # profile in (distance along the tangent from the girder end, h); offset t' = -distance
    profile = np.array(
        [[-back, low], [p.abutment_seat_front, low], [p.abutment_seat_front, seat],
         [-p.abutment_gap, seat], [-p.abutment_gap, top], [-back, top]]
    )
    profile[:, 0] *= -direction  # distance towards the span -> along the tangent -> t'
    return mesh(along(profile, 0.0, p.deck_width), place, f"abutment {end + 1}")


def build_bridge(params: BridgeParams | FamilyParams, rng: np.random.Generator | None = None) -> SynthBridge:
    """Build every element mesh of the bridge described by ``params``.

    rng : draws the terrain undulation; None = a fixed seed (the same bridge every time).
    Instances are numbered along the stations (pier 1 nearest the start); left before
    right where two share a station (guardrail 1 and drain pipe 1 are on the left, t < 0).
    """
    from bridgetwin.synth.family import FamilyParams

    if isinstance(params, FamilyParams):
        from bridgetwin.synth.family_bridge import build_family_bridge

        return build_family_bridge(params, rng)
    p = params
    rng = np.random.default_rng(0) if rng is None else rng
    alignment = make_alignment(p)
    frame = axis_frame(alignment, step=0.5)
    terrain = make_terrain(p, rng)
    length = p.length
    deck = _stations(0.0, length, p.mesh_step)
    elements: list[ElementMesh] = []

    def add(class_name, part, instance):
        elements.append(ElementMesh(part[0], part[1], class_name, instance))

    outer, cell = girder_profile(p)
    add("box_girder", _sweep(frame, outer, [cell], deck, "box girder"), 1)
    add("pavement", _sweep(frame, pavement_profile(p), [], deck, "pavement"), 1)
    add("road_divider", _sweep(frame, divider_profile(p), [], deck, "road divider"), 1)
    for k, side in enumerate((-1, 1), start=1):
        add("guardrail", _sweep(frame, guardrail_profile(p, side), [], deck, f"guardrail {k}"), k)
    pipe = _stations(p.bearing_end_distance, length - p.bearing_end_distance, p.mesh_step)
    for k, side in enumerate((-1, 1), start=1):
        add("drain_pipe", _sweep(frame, drain_pipe_profile(p, side), [], pipe, f"drain pipe {k}"), k)

    e = p.bearing_end_distance
    pier_stations = [e + k * p.span_length for k in range(1, p.spans)]
    support_stations = [e, *pier_stations, length - e]
    bearing_number = 0
    for k, station in enumerate(support_stations):
        is_pier = 0 < k < len(support_stations) - 1
        support = _support(p, frame, station, p.pier_skew_deg if is_pier else 0.0)
        if is_pier:
            add("pier", _pier(p, frame, terrain, support), k)
        else:
            add("abutment", _abutment(p, frame, terrain, 0 if k == 0 else 1, support.top_z), 1 if k == 0 else 2)
        for mesh in _bearings(p, frame, support, _bearing_offset(p, is_pier)):
            bearing_number += 1
            add("bearing", mesh, bearing_number)

    order = {name: i for i, name in enumerate(
        ["box_girder", "pier", "bearing", "abutment", "guardrail", "road_divider", "pavement", "drain_pipe"])}
    elements.sort(key=lambda m: (order.get(m.class_name, 99), m.instance))
    return SynthBridge(
        params=p,
        alignment=alignment,
        elements=tuple(elements),
        terrain=terrain_mesh(p, frame, terrain),
        pier_stations=tuple(float(s) for s in pier_stations),
        support_stations=tuple(float(s) for s in support_stations),
    )
