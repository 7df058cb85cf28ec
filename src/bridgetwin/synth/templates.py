"""Templates drawn from the design geometry of a synthetic bridge.

A cross-section template is what a user would draw: the section outlines of every element
(and the ground) inside a window around the target element, rasterised with the
section-image convention of :class:`bridgetwin.core.types.SectionImage`, and a mask
that is the filled section of the target element, dilated by one pixel. Small elements get
a window reaching well beyond them, so the girder, pier or deck around them is in the
template. A longitudinal template is an elevation: every surface within the slab around
its offset, seen from the side (a bearing's side face between the girder web above and the
pier head below, which is all a scanner on the ground sees of it).

A family bridge's templates are drawn as its scan shows the design instead
(:func:`_sampled_family_templates`): the surfaces the standard survey sees within each
design station's slice, cut as ``template derive`` cuts labeled sections. A wall across
the axis is then a filled face, not the rim a section outline draws.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

import cv2
import numpy as np

from bridgetwin.axis.frame import AxisFrame
from bridgetwin.core.errors import ParameterError
from bridgetwin.core.types import ElementMesh, PointCloud, SectionImage, Template
from bridgetwin.synth.bridge import SynthBridge

if TYPE_CHECKING:
    from bridgetwin.segment.templates import DeriveConfig


@dataclass(frozen=True)
class TemplateConfig:
    """Windows and rasterisation of design templates; lengths in metres.

    big_margin : window margin around large elements (box girder, pavement, abutment, pier)
    context_margin : window margin around small elements (bearing, guardrail, road divider)
    pipe_margin : window margin around a drain pipe (smaller: the left template also has to
        fit the mirrored right pipe)
    pier_window : "shaft" = a piece of the shaft ``pier_shaft_height`` high, starting
        ``pier_top_clearance`` below the pier top: it repeats down the pier, so one
        template fits piers of any height (several matches per section); "full" = the
        whole (tallest) pier from above its bearings down to the ground, with the girder
        soffit and bearings as context
    pier_shaft_height : height of the shaft template
    pier_top_clearance : the shaft piece starts this far below the pier top
    pier_head_shaft : with a shaft template, a "pier_top" template shows the top of the
        pier (its head, on circular piers) with the bearings and the girder soffit above
        it as context, down to this far below the top of the shaft template
    abutment_above_seat : the abutment window reaches this far above the seat top
    elevations : also draw a longitudinal (elevation) template of a bearing on a pier
    elevation_thickness : width across the axis of the slab a longitudinal (elevation)
        template shows; the segmentation's ``longitudinal_thickness`` should match it
    elevation_density : surface samples per square pixel when an elevation is drawn
    elevation_mask_dilation : pixels by which an elevation's element mask is grown (its
        side face is drawn filled already; grown, it reaches into the girder and pier head)
    outline_step : outline sampling step as a share of the pixel size
    mask_dilation : pixels by which the filled element section is grown
    family_drawing : how a family bridge's templates are drawn: "sampled" = as the scan
        sees its slices, every surface within the slice (a wall across the axis face-on,
        filled; the buried parts left out), with the templates cut from them as
        ``template derive`` cuts them from labeled sections; "outline" = the section
        outlines at the design station, like the box-girder presets'
    sample_spacing : spacing of the surface samples of a "sampled" drawing, metres
    viewers : a "sampled" drawing keeps the surfaces seen from one of this many nearest
        stations of the standard survey (:func:`bridgetwin.synth.scan.scan_stations`)
    same_look : a "sampled" template is dropped where one of its class kept before looks
        the same (:func:`bridgetwin.segment.templates.similarity` at least this)
    """

    big_margin: float = 0.5
    context_margin: float = 1.5
    pipe_margin: float = 1.0
    pier_window: str = "shaft"
    pier_shaft_height: float = 4.0
    pier_top_clearance: float = 0.5
    pier_head_shaft: float = 3.0
    abutment_above_seat: float = 1.0
    elevations: bool = True
    elevation_thickness: float = 2.0
    elevation_density: float = 16.0
    elevation_mask_dilation: int = 0
    outline_step: float = 0.25
    mask_dilation: int = 1
    family_drawing: str = "sampled"
    sample_spacing: float = 0.05
    same_look: float = 0.95
    viewers: int = 6


@dataclass(frozen=True)
class _Section:
    """Section outlines at one station: (t, h) segment end points per mesh."""

    station: float
    segments: dict[str, np.ndarray]  # mesh name -> (K, 2, 2) float64 (t, h)


def _plane(frame: AxisFrame, station: float) -> tuple[np.ndarray, np.ndarray]:
    origin = frame.position(np.array([station]))[0]
    tangent = frame.tangent(np.array([station]))[0]
    return origin, np.array([tangent[0], tangent[1], 0.0])


def section_outlines(frame: AxisFrame, meshes: list[ElementMesh], station: float) -> _Section:
    """Exact section outlines of ``meshes`` in the vertical plane normal to the axis at
    ``station``, as (t, h) segments (metres, axis frame)."""
    import trimesh

    origin, normal = _plane(frame, station)
    segments = {}
    for mesh in meshes:
        local = trimesh.Trimesh(mesh.vertices - origin, mesh.faces, process=False)
        lines = trimesh.intersections.mesh_plane(local, normal, np.zeros(3))
        if len(lines):
            sth = frame.to_sth(lines.reshape(-1, 3) + origin)
            segments[mesh.name] = sth[:, 1:].reshape(-1, 2, 2)
    return _Section(station, segments)


def _densify(segments: np.ndarray, step: float) -> np.ndarray:
    """(N, 2) points every ``step`` metres along (K, 2, 2) segments."""
    a, b = segments[:, 0], segments[:, 1]
    length = np.linalg.norm(b - a, axis=1)
    count = np.maximum(np.ceil(length / step).astype(np.int64), 1) + 1
    owner = np.repeat(np.arange(len(segments)), count)
    offsets = np.arange(count.sum()) - np.repeat(np.cumsum(count) - count, count)
    f = offsets / np.repeat(count - 1, count)
    return a[owner] + f[:, None] * (b[owner] - a[owner])


@dataclass(frozen=True)
class _Window:
    t0: float
    h0: float
    shape: tuple[int, int]

    def centres(self, pixel: float) -> tuple[np.ndarray, np.ndarray]:
        """(t, h) metres of every pixel's centre, each (H * W,), row by row."""
        rows, cols = np.indices(self.shape)
        return self.t0 + (cols.ravel() + 0.5) * pixel, self.h0 - (rows.ravel() + 0.5) * pixel


def _window(t_min, t_max, h_min, h_max, pixel: float) -> _Window:
    eps = 1e-6  # window edges snap to whole pixels despite rounding of the margins
    t0 = round(float(np.floor(t_min / pixel + eps)) * pixel, 9)
    h0 = round(float(np.ceil(h_max / pixel - eps)) * pixel, 9)
    width = int(np.ceil((t_max - t0) / pixel - eps))
    height = int(np.ceil((h0 - h_min) / pixel - eps))
    return _Window(t0, h0, (max(height, 1), max(width, 1)))


def _occupancy(t: np.ndarray, h: np.ndarray, pixel: float, window: _Window) -> np.ndarray:
    """(H, W) uint8 image of ``window``, 255 where at least one of the points (t, h)
    (each (N,), metres) falls, else 0; pixels as in :class:`SectionImage` (row 0 at the top
    edge ``h0``, column 0 at the left edge ``t0``); points outside are ignored. Drawn here,
    not with the segmentation's rasteriser, so the templates do not share its bugs."""
    grid = SectionImage(np.zeros(window.shape, dtype=np.uint8), pixel, window.t0, window.h0, 0.0, 0.0)
    row, col = grid.pixel_of(t, h)
    inside = (row >= 0) & (row < window.shape[0]) & (col >= 0) & (col < window.shape[1])
    grid.image[row[inside], col[inside]] = 255
    return grid.image


def _outline_image(section: _Section, names, window: _Window, pixel: float, step: float) -> np.ndarray:
    parts = [section.segments[n] for n in names if n in section.segments]
    if not parts:
        return np.zeros(window.shape, dtype=np.uint8)
    points = _densify(np.concatenate(parts), step * pixel)
    # design edges often lie exactly on pixel edges; a micrometre nudge makes their row and
    # column deterministic instead of depending on rounding noise
    nudge = 1e-6
    return _occupancy(points[:, 0] + nudge, points[:, 1] - nudge, pixel, window)


def _filled_mask(frame, section, element: ElementMesh, window: _Window, pixel, config) -> np.ndarray:
    """Pixels whose centre lies inside ``element`` or on its outline, dilated."""
    import trimesh

    t, h = window.centres(pixel)
    xyz = frame.from_sth(np.column_stack([np.full(t.size, section.station), t, h]))
    origin = element.vertices.mean(axis=0)
    local = trimesh.Trimesh(element.vertices - origin, element.faces, process=False)
    inside = local.contains(xyz - origin).reshape(window.shape)
    outline = _outline_image(section, [element.name], window, pixel, config.outline_step) > 0
    mask = (inside | outline).astype(np.uint8)
    if config.mask_dilation > 0:
        size = 2 * config.mask_dilation + 1
        mask = cv2.dilate(mask, np.ones((size, size), np.uint8))
    return mask > 0


def _rings(geometry) -> tuple[tuple[np.ndarray, ...], ...]:
    """The polygons of a shapely geometry as (outer, holes ...) rings of (K, 2) points."""
    parts = getattr(geometry, "geoms", [geometry])
    return tuple((np.asarray(g.exterior.coords)[:-1], *(np.asarray(h.coords)[:-1] for h in g.interiors))
                 for g in parts if g.geom_type == "Polygon" and not g.is_empty and g.area > 0)


def _design_section(area, window: _Window, pixel: float) -> tuple[tuple[np.ndarray, ...], ...] | None:
    """The exact section ``area`` (a shapely polygon in (t, h) or (station, h)) within
    ``window``, as :attr:`Template.section` (metres from the window's top-left corner)."""
    from shapely.affinity import translate
    from shapely.geometry import box

    height, width = window.shape
    inside = area.intersection(box(window.t0, window.h0 - height * pixel, window.t0 + width * pixel, window.h0))
    moved = translate(inside, -window.t0, -window.h0)
    return _rings(moved) or None


def _cut_area(section: _Section, name: str):
    """The area an element's section outline encloses (its voids left out)."""
    import shapely
    from shapely.geometry import MultiLineString

    return shapely.build_area(MultiLineString([tuple(map(tuple, s)) for s in section.segments[name]]))


def _side_area(frame: AxisFrame, element: ElementMesh):
    """The element's side view: its faces projected onto (station, h), merged."""
    import shapely

    sth = frame.to_sth(element.vertices)[:, [0, 2]]
    triangles = shapely.polygons(sth[element.faces])
    return shapely.union_all(triangles[shapely.area(triangles) > 1e-12]).buffer(0)


def _bounds(section: _Section, name: str) -> tuple[float, float, float, float]:
    points = section.segments[name].reshape(-1, 2)
    return points[:, 0].min(), points[:, 0].max(), points[:, 1].min(), points[:, 1].max()


@dataclass(frozen=True)
class _Spec:
    name: str
    element: ElementMesh
    station: float
    margin: float
    expected_count: int | None
    clip: tuple[float | None, float | None] = (None, None)  # (h_min, h_max) of the window
    above_ground: bool = False  # window starts above the lowest ground beside the element


def _specs(bridge: SynthBridge, frame: AxisFrame, config: TemplateConfig) -> list[_Spec]:
    p = bridge.params
    supports = bridge.support_stations
    mid_span = 0.5 * (supports[0] + supports[1])
    one = {c: bridge.of_class(c) for c in bridge.counts()}
    specs = [
        _Spec("box_girder", one["box_girder"][0], mid_span, config.big_margin, 1),
        _Spec("pavement", one["pavement"][0], mid_span, config.big_margin, 1),
        _Spec("road_divider", one["road_divider"][0], mid_span, config.context_margin, 1),
        _Spec("guardrail_left", one["guardrail"][0], mid_span, config.context_margin, 1),
        _Spec("guardrail_right", one["guardrail"][1], mid_span, config.context_margin, 1),
        _Spec("drain_pipe", one["drain_pipe"][0], mid_span, config.pipe_margin, len(one["drain_pipe"])),
    ]
    # bearings on a pier and on an abutment stand in different context; each template is
    # the left bearing (the segmentation also looks for its mirror image on the right)
    bearings = one["bearing"]

    def bearing_station(bearing: ElementMesh) -> float:
        return float(frame.to_sth(bearing.vertices.mean(axis=0)[None])[0, 0])

    if len(bearings) > 4:
        both = 2 if p.pier_skew_deg == 0 else None  # a skewed pier's bearings are cut apart
        specs.append(_Spec("bearing", bearings[2], bearing_station(bearings[2]), config.context_margin, both))
    specs.append(_Spec("bearing_abutment" if len(bearings) > 4 else "bearing", bearings[0],
                       bearing_station(bearings[0]), config.context_margin, 2))
    abutment = one["abutment"][0]
    seat = supports[0]
    seat_top = -(p.girder_depth + p.bearing_height)
    specs.append(_Spec("abutment", abutment, seat, config.big_margin, None,
                       (None, seat_top + config.abutment_above_seat)))
    # the back wall behind the girder end: a section through it is the whole wall, from
    # the ground up to the road; the slices of its faces look like this filled outline
    wall = -(p.abutment_gap + 0.5 * p.abutment_back_thickness)
    specs.append(_Spec("abutment_wall", abutment, wall, config.big_margin, None))
    if "pier" in one:
        piers = one["pier"]
        tallest = int(np.argmax([np.ptp(e.vertices[:, 2]) for e in piers]))
        station = bridge.pier_stations[tallest]
        head = p.pier_head_height if p.pier_shape == "circular" else 0.0
        top = seat_top - head  # the shaft starts under the head of a circular pier
        if config.pier_window == "full":
            clip = (None, -p.girder_depth + config.big_margin)
            specs.append(_Spec("pier", piers[tallest], station, config.big_margin, 1, clip))
        else:
            clip = (top - config.pier_top_clearance - config.pier_shaft_height,
                    top - config.pier_top_clearance)
            specs.append(_Spec("pier", piers[tallest], station, config.big_margin, None, clip))
            # the top of the pier (with its head, if any) under the bearings and the girder
            # soffit: the shaft template starts below it
            clip = (top - config.pier_top_clearance - config.pier_head_shaft, seat_top + config.big_margin)
            specs.append(_Spec("pier_top", piers[tallest], station, config.context_margin, 1, clip))
    return specs


def _ground_outside(frame: AxisFrame, section: _Section, bridge: SynthBridge) -> _Section:
    """``section`` without the ground outline inside elements: a family bridge's ground
    steps up to the embankment inside its wing walls, where no scanner sees it."""
    import trimesh

    lines = section.segments.get(bridge.terrain.name)
    if lines is None or not len(lines):
        return section
    middle = lines.mean(axis=1)
    xyz = frame.from_sth(np.column_stack([np.full(len(middle), section.station), middle]))
    inside = np.zeros(len(middle), dtype=bool)
    for element in bridge.elements:
        if element.name not in section.segments:
            continue
        origin = element.vertices.mean(axis=0)
        mesh = trimesh.Trimesh(element.vertices - origin, element.faces, process=False)
        low, high = mesh.bounds
        near = np.all((xyz - origin >= low - 0.01) & (xyz - origin <= high + 0.01), axis=1) & ~inside
        if near.any():
            inside[np.flatnonzero(near)[mesh.contains(xyz[near] - origin)]] = True
    segments = dict(section.segments)
    segments[bridge.terrain.name] = lines[~inside]
    return _Section(section.station, segments)


def _bounds_within(section: _Section, name: str, clip, default) -> tuple[float, float]:
    """Offsets (t_min, t_max) of the element's outline between heights clip (low, high)."""
    segments = section.segments[name]
    low = -np.inf if clip[0] is None else clip[0]
    high = np.inf if clip[1] is None else clip[1]
    h = segments[..., 1]
    keep = (h.max(axis=1) >= low) & (h.min(axis=1) <= high)
    if not keep.any():
        return default
    t = segments[keep][..., 0]
    return float(t.min()), float(t.max())


def _station_roles(p) -> dict[str, list[str]]:
    """The classes a family bridge's templates are cut for at each kind of design station:
    the parts that meet there (a user labels the deck at a span, the pier at a pier)."""
    from bridgetwin.synth.family import deck_classes, part_classes

    parts, deck = part_classes(p), deck_classes(p)
    return {
        "span": [*deck, *parts["barrier"]],
        "post": parts["barrier"],
        "pier": [*parts["pier"], *deck],
        "seat": [parts["abutment"][0], *deck],
        "back_wall": [parts["abutment"][1]],
        "wing": [parts["abutment"][2]],
        "approach": [parts["abutment"][3]],
    }


def _family_specs(bridge: SynthBridge, frame: AxisFrame, config: TemplateConfig) -> list[_Spec]:
    """Templates of a family bridge at its design stations: at a span (and through a
    railing post), through a pier,
    through the abutment seat, the back wall, a wing wall and the approach slab. At each station, one
    template per class of the parts that meet there, cut round the leftmost instance the
    section cuts (the segmentation also looks for the mirror image), expected as often as
    the section cuts that class, and where it cuts three or more, one more round the
    second (``_inner``: between two others, with their context). Barriers get a left and a right template; a pier column
    a shaft piece (fits any height) and its top under the cap."""
    from bridgetwin.synth.family import head_depth, part_classes

    p = bridge.params
    parts = part_classes(p)
    roles = _station_roles(p)
    head = head_depth(p.pier)
    specs: list[_Spec] = []
    for kind, classes in roles.items():
        if kind not in bridge.design_stations:
            continue
        station = bridge.design_stations[kind]
        cut = _cut_at(frame, bridge, station)
        for class_name in dict.fromkeys(classes):
            found = [(t, e) for t, e in cut if e.class_name == class_name]
            if not found:
                continue
            found.sort(key=lambda te: te[0])
            element = found[0][1]
            size = _extent(frame, element, station)
            margin = config.context_margin if max(size) < 1.5 else config.big_margin
            name = class_name if kind in ("span", "approach") or kind in class_name else f"{class_name}_{kind}"
            if class_name in parts["barrier"]:
                specs.append(_Spec(f"{name}_left", element, station, margin, 1))
                specs.append(_Spec(f"{name}_right", found[-1][1], station, margin, 1))
                continue
            is_column = kind == "pier" and class_name == parts["pier"][0]
            if is_column and config.pier_window == "shaft":
                top = -p.deck.depth - head
                clip = (top - config.pier_top_clearance - config.pier_shaft_height, top - config.pier_top_clearance)
                specs.append(_Spec(class_name, element, station, margin, None, clip, True))
                clip = (top - config.pier_top_clearance - config.pier_head_shaft, -p.deck.depth + config.big_margin)
                specs.append(_Spec(f"{class_name}_top", element, station, config.context_margin, len(found), clip, True))
                continue
            specs.append(_Spec(name, element, station, margin, len(found), (None, None), True))
            if len(found) >= 3:  # an inner one (a girder between two others) sees other context
                specs.append(_Spec(f"{name}_inner", found[1][1], station, margin, len(found) - 2, (None, None), True))
    return specs


def _cut_at(frame: AxisFrame, bridge: SynthBridge, station: float) -> list[tuple[float, ElementMesh]]:
    """(mean offset, element) of every element the section at ``station`` cuts."""
    section = section_outlines(frame, list(bridge.elements), station)
    out = []
    for element in bridge.elements:
        if element.name in section.segments:
            out.append((float(section.segments[element.name][..., 0].mean()), element))
    return out


def _extent(frame: AxisFrame, element: ElementMesh, station: float) -> tuple[float, float]:
    section = section_outlines(frame, [element], station)
    points = section.segments[element.name].reshape(-1, 2)
    return float(np.ptp(points[:, 0])), float(np.ptp(points[:, 1]))


def _ground_beside(section: _Section, t_min: float, t_max: float) -> float | None:
    """The lowest ground within 0.5 m outside the element's offsets [t_min, t_max]."""
    lines = section.segments.get("ground_1")
    if lines is None:
        return None
    points = lines.reshape(-1, 2)
    near = ((points[:, 0] >= t_min - 0.5) & (points[:, 0] <= t_min)) | (
        (points[:, 0] <= t_max + 0.5) & (points[:, 0] >= t_max))
    return float(points[near, 1].min()) if near.any() else None


def _ground_level(section: _Section, t_min: float, t_max: float) -> float | None:
    lines = section.segments.get("ground_1")
    if lines is None:
        return None
    points = lines.reshape(-1, 2)
    near = (points[:, 0] >= t_min) & (points[:, 0] <= t_max)
    return float(points[near, 1].max()) if near.any() else None


def _surface_samples(mesh: ElementMesh, frame: AxisFrame, box: np.ndarray, count_per_m2: float,
                     seed: int) -> np.ndarray:
    """(M, 3) station, offset, height of points spread over the faces of ``mesh`` that
    reach into ``box`` ((3, 2) min/max of s, t, h, metres)."""
    import trimesh

    corners = frame.to_sth(mesh.vertices)[mesh.faces]  # (F, 3 corners, 3)
    near = np.all((corners.max(axis=1) >= box[:, 0]) & (corners.min(axis=1) <= box[:, 1]), axis=1)
    if not near.any():
        return np.zeros((0, 3))
    part = trimesh.Trimesh(mesh.vertices, mesh.faces[near], process=False)
    count = max(int(np.ceil(part.area * count_per_m2)), 1)
    points, _ = trimesh.sample.sample_surface(part, count, seed=seed)
    return frame.to_sth(points)


def _elevation(bridge: SynthBridge, frame: AxisFrame, element: ElementMesh, name: str, pixel: float,
               config: TemplateConfig) -> Template:
    """Longitudinal template of ``element`` (a bearing): every surface within the slab of
    ``elevation_thickness`` around the element's offset, projected along the offset onto
    (station, height), in a window ``context_margin`` beyond the element."""
    own = frame.to_sth(element.vertices)
    offset = float(own[:, 1].mean())
    lo, hi = own.min(axis=0) - config.context_margin, own.max(axis=0) + config.context_margin
    window = _window(lo[0], hi[0], lo[2], hi[2], pixel)
    half = 0.5 * config.elevation_thickness
    box = np.array([[lo[0], hi[0]], [offset - half, offset + half], [lo[2], hi[2]]])
    density = config.elevation_density / pixel**2
    image = np.zeros(window.shape, dtype=np.uint8)
    mask = np.zeros(window.shape, dtype=np.uint8)
    for seed, mesh in enumerate([*bridge.elements, bridge.terrain]):
        sth = _surface_samples(mesh, frame, box, density, seed)
        inside = np.abs(sth[:, 1] - offset) <= half
        seen = _occupancy(sth[inside, 0], sth[inside, 2], pixel, window)
        image |= seen
        if mesh is element:
            mask |= seen
    if config.elevation_mask_dilation > 0:
        size = 2 * config.elevation_mask_dilation + 1
        mask = cv2.dilate(mask, np.ones((size, size), np.uint8))
    return Template(image, mask > 0, element.class_name, pixel, view="longitudinal", name=name,
                    anchor=(window.t0, window.h0), offset=offset,
                    section=_design_section(_side_area(frame, element), window, pixel))


def _design_cloud(bridge: SynthBridge, frame: AxisFrame, stations: list[float], reach: float,
                  spacing: float, viewers: int, survey=None) -> tuple[PointCloud, PointCloud]:
    """Two labeled clouds of the design, as a survey sees it and whole: every element's and
    the ground's surfaces within ``reach`` metres of the stations, sampled every
    ``spacing`` metres; the first keeps the points one of the ``viewers`` nearest stations
    of the survey (:func:`bridgetwin.synth.scan.scan_stations` of ``survey``, a
    :class:`~bridgetwin.synth.scan.ScanConfig`; None = the standard one) sees. That
    leaves out what the ground buries (a pier's foot, a back wall's rear face in the
    embankment), the ground under what rests on it and the faces the elements hide (a
    back wall behind the girders' ends)."""
    from bridgetwin.core.classes import DEFAULT_CLASSES, class_id
    from bridgetwin.synth.scan import _scene_of, sample_surface, scan_stations

    rng = np.random.default_rng(0)
    origin = bridge.terrain.vertices.mean(axis=0)
    centres = np.asarray(stations, dtype=np.float64)
    classes = dict(DEFAULT_CLASSES)
    xyz, label = [], []
    for mesh in [*bridge.elements, bridge.terrain]:
        s = frame.to_sth(mesh.vertices)[:, 0][mesh.faces]
        near = np.zeros(len(mesh.faces), dtype=bool)
        for centre in centres:
            near |= (s.max(axis=1) >= centre - reach) & (s.min(axis=1) <= centre + reach)
        if not near.any():
            continue
        points, _ = sample_surface(mesh.vertices - origin, mesh.faces[near], spacing, rng, jitter=0.5)
        along = frame.to_sth(points + origin)[:, 0]
        points = points[np.min(np.abs(along[:, None] - centres[None]), axis=1) <= reach]
        key, classes = class_id(classes, mesh.class_name)
        xyz.append(points)
        label.append(np.full(len(points), key, dtype=np.uint8))
    points, label = np.vstack(xyz), np.concatenate(label)
    scene = _scene_of([*bridge.elements, bridge.terrain], origin, workers=2)
    seen = _seen(points, scan_stations(bridge, survey) - origin, scene, viewers)
    return (PointCloud(points[seen] + origin, label=label[seen], classes=classes, source="design"),
            PointCloud(points + origin, label=label, classes=classes, source="design"))


def _seen(points: np.ndarray, stations: np.ndarray, scene, count: int) -> np.ndarray:
    """(N,) bool: whether a point has a clear line of sight to one of its ``count``
    nearest stations (what a survey from them would see of the design)."""
    from scipy.spatial import cKDTree

    _, nearest = cKDTree(stations).query(points, k=min(count, len(stations)))
    nearest = nearest.reshape(len(points), -1)
    seen = np.zeros(len(points), dtype=bool)
    for k in range(nearest.shape[1]):
        ray = stations[nearest[:, k]] - points
        length = np.linalg.norm(ray, axis=1)
        direction = ray / np.maximum(length, 1e-9)[:, None]
        todo = np.flatnonzero(~seen)
        start = points[todo] + 0.02 * direction[todo]  # off the surface the point lies on
        seen[todo] = ~scene.blocked(start, direction[todo], length[todo] - 0.02)
    return seen


def _sampled_family_templates(bridge: SynthBridge, frame: AxisFrame, pixel: float,
                              config: TemplateConfig, survey=None) -> list[Template]:
    """The templates of a family bridge as ``template derive`` cuts them from sections
    labeled at its design stations, on a cloud of its design (:func:`_design_cloud`), named
    ``<station kind>_<class>[_<part>]``, each with the exact design section of its element."""
    from bridgetwin.segment.templates import DeriveConfig, similarity

    derive = DeriveConfig(pixel_size=pixel)
    stations = dict(bridge.design_stations)
    reach = derive.thickness / 2 + derive.reach + 0.5
    seen, whole = _design_cloud(bridge, frame, list(stations.values()), reach, config.sample_spacing, config.viewers,
                                survey)
    every = set(whole.classes.values())
    station_roles = _station_roles(bridge.params)
    templates: list[Template] = []
    for kind, station in stations.items():
        roles = set(station_roles[kind])
        cut = _derived(seen, bridge, station, derive, every - roles)
        # a class the survey does not see there (an approach slab under the road, seen
        # from no station) is drawn whole
        cut += _derived(whole, bridge, station, derive, every - (roles - {t.class_name for t in cut}))
        for template in cut:
            if any(template.class_name == other.class_name and similarity(template, other) >= config.same_look
                   for other in templates):
                continue  # the deck at a pier looks as it does in the span
            # placed by its anchor in the design frame, as every design template is: the
            # axis a scan gives may run the other way, which a place in space (anchor_xyz)
            # would turn into the window's other corner
            named = replace(template, name=f"{kind}_{template.name}")
            templates.extend(replace(part, anchor_xyz=None) for part in _per_element(bridge, frame, named, station))
    return templates


def _derived(cloud: PointCloud, bridge: SynthBridge, station: float, config: DeriveConfig,
             skip: set[str]) -> list[Template]:
    """``template derive`` at ``station`` for the classes not in ``skip``; none where the
    cloud holds none of them there."""
    from bridgetwin.model.ontology import class_kinds
    from bridgetwin.segment.templates import derive_templates

    try:
        return derive_templates(cloud, bridge.alignment, station, config, frozenset(skip) | class_kinds().not_structural)
    except ParameterError:
        return []


def _per_element(bridge: SynthBridge, frame: AxisFrame, template: Template, station: float) -> list[Template]:
    """``template`` once per element of its class whose design section its mask covers
    (derive draws the girders of a deck as one element when one stands on the axis; a
    design knows them apart): the mask cut to that element's section grown by a pixel,
    ``_<n>`` added to the name when there are several, each with the element's exact
    section within the window. The design section is taken at ``station``, or, where
    that misses the element, at the template's slice."""
    from shapely.geometry import box

    t0, h0 = template.anchor
    px = template.pixel_size
    window = _Window(t0, h0, template.image.shape)
    rows, cols = np.nonzero(template.mask)
    extent = box(t0 + cols.min() * px, h0 - (rows.max() + 1) * px, t0 + (cols.max() + 1) * px, h0 - rows.min() * px)
    members = [e for e in bridge.elements if e.class_name == template.class_name]
    for at in (station, float(frame.to_sth(np.array([template.anchor_xyz]))[0, 0])):
        section = section_outlines(frame, members, at)
        areas = [area for area in (_cut_area(section, name) for name in section.segments)
                 if area.intersection(extent).area > 0]
        if areas:
            break
    else:
        return [replace(template, section=None)]
    masks = [template.mask & _area_mask(area.buffer(px), window, px) for area in areas]
    parts = [(area, mask) for area, mask in zip(areas, masks) if mask.any()]
    if len(parts) <= 1:
        best = max(areas, key=lambda area: area.intersection(extent).area)
        return [replace(template, section=_design_section(best, window, px))]
    parts.sort(key=lambda part: part[0].centroid.x)
    return [replace(template, name=f"{template.name}_{number}", mask=mask, section=_design_section(area, window, px))
            for number, (area, mask) in enumerate(parts, start=1)]


def _area_mask(area, window: _Window, pixel: float) -> np.ndarray:
    """(H, W) bool: where a pixel's centre lies inside ``area`` (a shapely polygon in (t, h))."""
    import shapely

    return shapely.contains_xy(area, *window.centres(pixel)).reshape(window.shape)


def design_templates(
    bridge: SynthBridge, pixel_size: float = 0.10, config: TemplateConfig = TemplateConfig(), survey=None,
) -> list[Template]:
    """One cross-section template per element class (guardrails: left and right;
    abutment: its seat and its back wall; bearing: on a pier and on an abutment), and an
    elevation of a bearing on a pier (``elevations``).

    pixel_size : metres per pixel, > 0
    Each template's image is the occupancy of all section outlines (elements and ground) in
    its window, 255 on outlines; its mask is the filled section of the target element;
    ``anchor`` is the (t, h) of the window's top-left corner at the template's station;
    ``section`` is the element's exact section within the window (the mesh stage
    completes hidden faces from it). A family bridge's templates are drawn as its scan
    shows the design (``family_drawing``, :func:`_sampled_family_templates`), seen from
    the stations of ``survey`` (its :class:`~bridgetwin.synth.scan.ScanConfig`; None = the
    standard survey): a survey of few stations sees no approach slab under the road, and
    a wing wall's template drawn with one in its context matched none of its sections.
    """
    if config.family_drawing not in ("sampled", "outline"):
        raise ParameterError(
            f"design templates: family_drawing must be 'sampled' or 'outline', got {config.family_drawing!r}"
        )
    if config.pier_window not in ("shaft", "full"):
        raise ParameterError(
            f"design templates: pier_window must be 'shaft' or 'full', got {config.pier_window!r}"
        )
    if not pixel_size > 0:
        raise ParameterError(f"design templates: pixel_size must be > 0 metres, got {pixel_size}")
    frame = bridge.frame()
    meshes = [*bridge.elements, bridge.terrain]
    names = [m.name for m in meshes]
    sections: dict[float, _Section] = {}
    templates = []
    if bridge.design_stations and config.family_drawing == "sampled":
        return _sampled_family_templates(bridge, frame, pixel_size, config, survey)
    specs = _family_specs(bridge, frame, config) if bridge.design_stations else _specs(bridge, frame, config)
    for spec in specs:
        if spec.station not in sections:
            sections[spec.station] = section_outlines(frame, meshes, spec.station)
            if bridge.design_stations:
                sections[spec.station] = _ground_outside(frame, sections[spec.station], bridge)
        section = sections[spec.station]
        if spec.element.name not in section.segments:
            raise ParameterError(
                f"design templates: {spec.element.name} is not cut at station {spec.station:.2f} m"
            )
        t_min, t_max, h_min, h_max = _bounds(section, spec.element.name)
        if spec.above_ground and spec.clip != (None, None):
            # a piece of a family pier: its own offsets within the clipped heights
            t_min, t_max = _bounds_within(section, spec.element.name, spec.clip, (t_min, t_max))
        beside = _ground_beside(section, t_min, t_max) if spec.above_ground else None
        t_min, t_max = t_min - spec.margin, t_max + spec.margin
        h_min, h_max = h_min - spec.margin, h_max + spec.margin
        low, high = spec.clip
        ground = _ground_level(section, t_min, t_max)
        if ground is not None and spec.element.class_name in ("abutment", "pier"):
            h_min = max(h_min, ground + pixel_size)  # buried parts are never scanned
        if beside is not None:
            h_min = max(h_min, beside + pixel_size)
        h_min = h_min if low is None else max(h_min, low)
        h_max = h_max if high is None else min(h_max, high)
        if spec.above_ground and spec.expected_count is None and h_max - h_min < 1.0:
            continue  # a family pier too short for a shaft piece: its top template covers it
        if h_max - h_min < 2 * pixel_size:
            raise ParameterError(
                f"design templates: the window of {spec.name} is empty above the ground; "
                "raise the bridge (parameter 'height')"
            )
        window = _window(t_min, t_max, h_min, h_max, pixel_size)
        image = _outline_image(section, names, window, pixel_size, config.outline_step)
        mask = _filled_mask(frame, section, spec.element, window, pixel_size, config)
        if spec.above_ground and any(
            t.class_name == spec.element.class_name and t.image.shape == image.shape
            and np.array_equal(t.image, image) and np.array_equal(t.mask, mask) for t in templates
        ):
            continue  # a family variant that looks the same as one already made
        templates.append(
            Template(
                image=image,
                mask=mask,
                class_name=spec.element.class_name,
                pixel_size=pixel_size,
                view="cross",
                name=spec.name,
                expected_count=spec.expected_count,
                anchor=(window.t0, window.h0),
                section=_design_section(_cut_area(section, spec.element.name), window, pixel_size),
            )
        )
    bearings = bridge.of_class("bearing")
    if config.elevations and len(bearings) > 4:
        # on an abutment the cross-section sees the bearing well; in an elevation its
        # window would hold little more than the girder soffit
        templates.append(_elevation(bridge, frame, bearings[2], "bearing_elevation", pixel_size, config))
    return templates
