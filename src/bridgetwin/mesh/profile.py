"""Profile sweep for prismatic elements that follow the axis (box girder, guardrail, road
divider, pavement).

The cross-section comes from the matched template's mask (inner voids included, such as
the hollow cell of the box girder), its edges then fitted to the instance's points
(:mod:`bridgetwin.mesh.fit`), or, without a template, from the (t, h) occupancy of the
instance's points. It is swept along the axis through the stations where the element
was found, which gives a closed solid with the faces no scanner saw.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from bridgetwin.axis.frame import AxisFrame
from bridgetwin.core.errors import MeshError, ParameterError
from bridgetwin.core.types import ElementMesh, Template
from bridgetwin.mesh.config import MeshConfig
from bridgetwin.mesh.geometry import manifold_to_arrays
from bridgetwin.mesh.sweep import sweep_profile


@dataclass(frozen=True, eq=False)
class Profile:
    """A cross-section polygon in the axis frame.

    outer : (P, 2) float64, (t, h) metres, counter-clockwise
    holes : tuple of (Q, 2) float64 (t, h) rings, the voids inside ``outer``
    """

    outer: np.ndarray
    holes: tuple[np.ndarray, ...] = ()

    @property
    def area(self) -> float:
        """Area of the section without its voids, square metres."""
        return _area(self.outer) - sum(_area(h) for h in self.holes)


def _area(ring: np.ndarray) -> float:
    x, y = ring[:, 0], ring[:, 1]
    return 0.5 * abs(float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y)))


def profiles_from_mask(
    mask: np.ndarray, pixel_size: float, anchor: tuple[float, float], epsilon: float, shrink: float = 0.0
) -> list[Profile]:
    """The polygons of a (H, W) bool mask, rows = h (row 0 highest), columns = t.

    anchor : (t, h) metres of the mask's top-left corner; pixel (row, col) covers
        t in [t0 + col px, t0 + (col+1) px], h in [h0 - (row+1) px, h0 - row px].
    epsilon : outline simplification tolerance (cv2.approxPolyDP), metres.
    shrink : pixels by which the outline is then moved inward (masks drawn grown).
    Outlines traced through the boundary pixels' centres are grown by half a pixel
    (mitred corners), so they follow the pixel edges and enclose the mask's pixel area.
    """
    if pixel_size <= 0:
        raise ParameterError(f"profile: pixel_size must be > 0 metres, got {pixel_size}")
    mask = np.asarray(mask, dtype=bool)
    # a mask reaching the image's border is an element going on beyond it (a slab cut by
    # the section image's bottom): the mask is carried on past the border, so moving the
    # outline inward does not eat into it there, and the outline is cut back at the border
    border = bool(mask[0].any() or mask[-1].any() or mask[:, 0].any() or mask[:, -1].any())
    carry = int(np.ceil(max(shrink, 0.0))) + 2 if border else 0
    # pad, so outlines that touch the border close
    image = np.pad(np.pad(mask, carry, mode="edge") if carry else mask, 1).astype(np.uint8) * 255
    contours, hierarchy = cv2.findContours(image, cv2.RETR_CCOMP, cv2.CHAIN_APPROX_SIMPLE)
    if hierarchy is None:
        return []
    t0, h0 = anchor
    eps_px = max(epsilon / pixel_size, 0.0)

    def ring(contour) -> np.ndarray:
        points = cv2.approxPolyDP(contour, eps_px, True)[:, 0, :] if eps_px > 0 else contour[:, 0, :]
        col = points[:, 0].astype(np.float64) - 1 - carry  # undo the pads
        row = points[:, 1].astype(np.float64) - 1 - carry
        return np.column_stack([t0 + (col + 0.5) * pixel_size, h0 - (row + 0.5) * pixel_size])

    profiles = []
    for index, (_, _, child, parent) in enumerate(hierarchy[0]):
        if parent != -1:
            continue
        holes = []
        while child != -1:
            if len(contours[child]) >= 3:
                holes.append(ring(contours[child]))
            child = hierarchy[0][child][0]
        if len(contours[index]) >= 3:
            profiles.append(_to_pixel_edges(ring(contours[index]), holes, pixel_size, shrink))
    profiles = [p for p in profiles if p is not None]
    if carry:
        height, width = mask.shape
        profiles = cut_profiles(profiles, (t0, h0 - height * pixel_size, t0 + width * pixel_size, h0))
    return profiles


def profile_of(polygon) -> Profile:
    """The :class:`Profile` of a shapely polygon, its outer ring counter-clockwise."""
    from shapely.geometry.polygon import orient

    polygon = orient(polygon, sign=1.0)
    return Profile(np.asarray(polygon.exterior.coords)[:-1], tuple(np.asarray(h.coords)[:-1] for h in polygon.interiors))


def cut_profiles(profiles: list[Profile], window: tuple[float, float, float, float]) -> list[Profile]:
    """``profiles`` cut to the rectangle ``window`` (t0, h0, t1, h1), metres; the pieces
    with an area."""
    from shapely.geometry import Polygon, box

    out = []
    for profile in profiles:
        part = Polygon(profile.outer, list(profile.holes)).intersection(box(*window))
        out += [profile_of(piece) for piece in getattr(part, "geoms", [part])
                if piece.geom_type == "Polygon" and not piece.is_empty and piece.area > 0]
    return out


def _to_pixel_edges(outer: np.ndarray, holes: list[np.ndarray], pixel_size: float, shrink: float = 0.0) -> Profile | None:
    """Grow the pixel-centre outline by half a pixel less ``shrink`` pixels (mitred)."""
    from shapely.geometry import Polygon

    polygon = Polygon(outer, [h for h in holes if len(h) >= 3]).buffer(0)
    polygon = polygon.buffer((0.5 - shrink) * pixel_size, join_style="mitre", mitre_limit=2.0)
    if polygon.is_empty:
        return None
    if polygon.geom_type == "MultiPolygon":
        polygon = max(polygon.geoms, key=lambda g: g.area)
    return profile_of(polygon)


def profiles_from_section(section, anchor: tuple[float, float]) -> list[Profile]:
    """The exact design section of a template (:attr:`Template.section`: polygons of rings
    in metres from its top-left corner, right and up) placed with that corner at
    ``anchor`` (t, h), outer rings counter-clockwise.

    >>> ring = np.array([[0.0, -0.2], [4.0, -0.2], [4.0, -0.28], [0.0, -0.28]])
    >>> [round(p.area, 3) for p in profiles_from_section(((ring,),), (-2.0, 0.1))]
    [0.32]
    """
    from shapely.geometry import Polygon

    shift = np.asarray(anchor, dtype=np.float64)
    return [profile_of(Polygon(outer + shift, [h + shift for h in holes])) for outer, *holes in section]


def profiles_from_template(template: Template, epsilon: float, anchor=None, shrink: float = 0.0) -> list[Profile]:
    """Profiles of a cross-section template's element, in the axis frame: its exact design
    section when it has one (:func:`profiles_from_section`), else the outline of its mask.

    shrink : pixels by which a mask's outline is moved inward (masks drawn grown for
        matching); done on the polygon, so thin (one or two pixel) parts survive. An
        exact section is not moved.

    anchor : (t, h) of the template's top-left corner where it matched; defaults to the
        template's design anchor. Raises :class:`ParameterError` if neither is known.
    """
    anchor = template.anchor if anchor is None else anchor
    if anchor is None:
        raise ParameterError(
            f"sweep: template {template.name} has no anchor (t, h); add it to its JSON sidecar"
        )
    if template.view != "cross":
        raise ParameterError(f"sweep: template {template.name} is a {template.view} view; a cross view is needed")
    if template.section is not None:
        return profiles_from_section(template.section, anchor)
    return profiles_from_mask(template.mask, template.pixel_size, anchor, epsilon, shrink)


def stepped_profiles_from_points(sth: np.ndarray, config: MeshConfig, back: int) -> list[Profile]:
    """The section under a staircase that never rises towards the front: every pixel
    behind and below a point's (t, h) pixel is filled.

    sth : (N, 3) float64 station/offset/height, metres (the station is not used).
    back : +1 when the back of the section lies at larger t, -1 at smaller t.
    For a section such as an abutment's (a seat in front, a taller back wall behind,
    both standing in the ground) seen only by its front faces, its top and its back
    face, with no side face showing the section itself, this gives the whole section
    from its outline alone. The filling stops at the points' largest t behind and at
    their lowest h.
    """
    if back not in (1, -1):
        raise ParameterError(f"profile: back must be +1 or -1, got {back}")
    px = config.sweep.sweep_pixel
    margin = 2
    t = sth[:, 1] * back  # the back at larger values
    h = sth[:, 2]
    t0 = np.floor(t.min() / px) * px - margin * px
    h0 = np.ceil(h.max() / px) * px + margin * px
    cols = np.floor((t - t0) / px).astype(int)
    rows = np.floor((h0 - h) / px).astype(int)
    mask = np.zeros((rows.max() + margin + 1, cols.max() + margin + 1), dtype=bool)
    mask[rows, cols] = True
    mask = np.logical_or.accumulate(np.logical_or.accumulate(mask, axis=1), axis=0)
    mask[rows.max() + 1 :, :] = False
    mask[:, cols.max() + 1 :] = False
    profiles = profiles_from_mask(mask, px, (t0, h0), config.sweep.profile_epsilon)
    profiles = [_shrink(p, 0.5 * px) for p in profiles if p.area > 4 * px * px]
    if back == 1:
        return profiles
    # mirrored back to the true t; the mirror turns the ring, so it is reversed (counter-clockwise)
    return [Profile(p.outer[::-1] * np.array([-1.0, 1.0])) for p in profiles]


def profiles_from_points(
    sth: np.ndarray, config: MeshConfig, fill_down: float | None = None, overhangs: bool = True,
    back: int | None = None,
) -> list[Profile]:
    """Filled outline of the points' (t, h) occupancy: the section as seen by the scanner.

    sth : (N, 3) float64 station/offset/height, metres. Only the connected part of the
    occupancy holding most points is kept (points of another element are dropped).
    Voids cannot be seen from outside, so the outline is filled (a hollow element comes
    out solid), and each row of the image is filled between its outermost points, which
    closes outlines left open by faces in contact with another element.
    fill_down : a height h, metres: also fill each column from its lowest point down to
        it (at least to the lowest of ``sth``). An element standing in the ground (an
        abutment) goes on below the ground line the scanner saw; None = no such filling.
    overhangs : False keeps, in each column, only its longest run of pixels (before the
        filling down): a section solid from its bottom up (an abutment) loses what lies
        above empty space (the girder end over the seat, lent to it by labeling) and a
        stray speck below it.
    back : +1 or -1 for a section that never rises towards the front (a stepped one,
        whose back lies at larger t for +1): each column is cut down to the top of the
        columns behind it (``STEP_TOLERANCE`` above it), before the filling down (the
        girder end's top lent to an abutment, reaching beyond its seat, is no column of
        it); None = no such cut.
    """
    px = config.sweep.sweep_pixel
    t, h = sth[:, 1], sth[:, 2]
    margin = config.sweep.sweep_close_pixels + 3  # the closing must not reach the border
    t0 = np.floor(t.min() / px) * px - margin * px
    h0 = np.ceil(h.max() / px) * px + margin * px
    cols = np.floor((t - t0) / px).astype(int)
    rows = np.floor((h0 - h) / px).astype(int)
    bottom = rows.max() if fill_down is None else max(rows.max(), int(np.floor((h0 - fill_down) / px)))
    image = np.zeros((bottom + margin + 1, cols.max() + margin + 1), dtype=np.uint8)
    image[rows, cols] = 255
    size = 2 * config.sweep.sweep_close_pixels + 1
    image = cv2.morphologyEx(image, cv2.MORPH_CLOSE, cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (size, size)))
    # points of other elements in the instance (a labeling error) form separate blobs:
    # the section is the connected part of the image that holds most points
    count, parts = cv2.connectedComponents(image, connectivity=8)
    if count > 2:
        votes = np.bincount(parts[rows, cols], minlength=count)
        votes[0] = 0
        image = np.where(parts == int(np.argmax(votes)), 255, 0).astype(np.uint8)
    contours, _ = cv2.findContours(image, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
    filled = np.zeros_like(image)
    cv2.drawContours(filled, contours, -1, 255, thickness=cv2.FILLED)
    # faces in contact with another element (the girder top under the pavement) are never
    # scanned, so the outline may be open: fill each row between its outermost points too
    occupied = image > 0
    any_row = occupied.any(axis=1)
    first = np.argmax(occupied, axis=1)
    last = occupied.shape[1] - 1 - np.argmax(occupied[:, ::-1], axis=1)
    cols = np.arange(occupied.shape[1])
    rows_fill = any_row[:, None] & (cols[None, :] >= first[:, None]) & (cols[None, :] <= last[:, None])
    mask = (filled > 0) | rows_fill
    if not overhangs:
        # short gaps up a column (a pixel left empty on the outline) do not split its run
        column = np.ones((2 * config.sweep.sweep_close_pixels + 1, 1), dtype=np.uint8)
        closed = cv2.morphologyEx(mask.astype(np.uint8), cv2.MORPH_CLOSE, column) > 0
        mask = _longest_runs(closed)
    if back is not None:
        mask = _never_rising_to_the_front(mask, back, int(round(STEP_TOLERANCE / px)))
    if fill_down is not None:
        lowest = mask.shape[0] - 1 - np.argmax(mask[::-1, :], axis=0)
        bottom = max(bottom, int(np.flatnonzero(mask.any(axis=1)).max()))
        row_index = np.arange(mask.shape[0])[:, None]
        mask |= mask.any(axis=0)[None, :] & (row_index >= lowest[None, :]) & (row_index <= bottom)
    # the occupied pixels straddle the surface: trace their centres, not their outer edges
    profiles = profiles_from_mask(mask, px, (t0, h0), config.sweep.profile_epsilon)
    return [_shrink(p, 0.5 * px) for p in profiles if p.area > 4 * px * px]


#: a stepped section's column may rise this far, metres, above the columns behind it (the
#: ragged top of a face, pixels of a closing) before its top is another element's
STEP_TOLERANCE = 0.25


def _never_rising_to_the_front(mask: np.ndarray, back: int, tolerance: int) -> np.ndarray:
    """(H, W) bool ``mask`` (rows downwards) without the pixels of each column that lie
    more than ``tolerance`` rows above the top of every occupied column behind it
    (``back`` +1: at larger columns)."""
    from scipy.ndimage import median_filter

    height = mask.shape[0]
    top = np.where(mask.any(axis=0), np.argmax(mask, axis=0), -1)  # -1: an empty column
    top = median_filter(top, size=5, mode="nearest")  # a ragged edge column sets no top
    order = slice(None, None, -1) if back == 1 else slice(None)
    lowest_top = np.maximum.accumulate(top[order])[order]  # the lowest top from the back
    lowest_top = np.clip(lowest_top - tolerance, 0, height)
    return mask & (np.arange(height)[:, None] >= lowest_top[None, :])


def _longest_runs(mask: np.ndarray) -> np.ndarray:
    """(H, W) bool ``mask`` with, in each column, only its longest run of set pixels."""
    height, width = mask.shape
    starts = mask & ~np.vstack([np.zeros((1, width), dtype=bool), mask[:-1]])
    run = np.cumsum(starts, axis=0)  # 1, 2, ... for the runs of each column
    rows, cols = np.nonzero(mask)
    counts = np.bincount(cols * (height + 1) + run[rows, cols], minlength=width * (height + 1))
    best = counts.reshape(width, height + 1).argmax(axis=1)
    return mask & (run == best[None, :])


def _shrink(profile: Profile, distance: float) -> Profile:
    from shapely.geometry import Polygon

    polygon = Polygon(profile.outer, list(profile.holes)).buffer(-distance, join_style="mitre")
    if polygon.is_empty:
        return profile
    if polygon.geom_type == "MultiPolygon":
        polygon = max(polygon.geoms, key=lambda g: g.area)
    return profile_of(polygon)


def sweep_stations(station_range: tuple[float, float], step: float, matched: np.ndarray | None = None) -> np.ndarray:
    """(S,) increasing stations from the first to the last matched station (or the
    points' range), at most ``step`` metres apart, so a curved axis stays curved."""
    if matched is not None and len(matched) > 0:
        lo, hi = float(np.min(matched)), float(np.max(matched))
    else:
        lo, hi = station_range
    if not hi > lo:
        raise MeshError(f"sweep: the element spans no length along the axis (stations {lo:.3f}..{hi:.3f})")
    count = max(int(np.ceil((hi - lo) / step)), 1) + 1
    return np.linspace(lo, hi, count)


def sweep_mesh(
    profiles: list[Profile], axis: AxisFrame, stations: np.ndarray, class_name: str, instance: int,
    shifts: np.ndarray | None = None,
) -> ElementMesh:
    """The union of every profile swept along ``axis`` through ``stations``, moved by
    ``shifts`` (S, 2) (t, h) metres at each station (None = not moved); closed."""
    import manifold3d

    if not profiles:
        raise MeshError(f"{class_name}_{instance}: no cross-section profile to sweep")
    parts = []
    centre = None
    for profile in profiles:
        vertices, faces = sweep_profile(axis, profile.outer, list(profile.holes), stations, shifts=shifts)
        centre = vertices.mean(axis=0) if centre is None else centre
        data = manifold3d.Mesh64(
            vert_properties=np.ascontiguousarray(vertices - centre),
            tri_verts=np.ascontiguousarray(faces, dtype=np.uint64),
        )
        data.merge()
        solid = manifold3d.Manifold(data)
        if solid.status() != manifold3d.Error.NoError:
            raise MeshError(f"{class_name}_{instance}: the swept profile is not a closed solid ({solid.status()})")
        parts.append(solid)
    union = manifold3d.Manifold.batch_boolean(parts, manifold3d.OpType.Add)
    vertices, faces = manifold_to_arrays(union)
    return ElementMesh(vertices + centre, faces, class_name, instance)


def fit_template_profiles(
    template: Template, sth: np.ndarray, epsilon: float, shrinks: tuple[float, ...], anchor=None, sample: int = 5000
) -> tuple[list[Profile], float, float]:
    """The template's profiles with the inward shift that best fits the points.

    Template masks are drawn generously (grown to catch noisy points when matching); the
    true outline passes through the scanned points. Of the candidate ``shrinks`` (pixels),
    the one whose outline lies closest to the points' (t, h) on average is taken; faces
    the scanner never saw keep the template's shape. Returns the profiles, the shrink and
    the mean distance of the points to the chosen outline (metres).
    sth : (N, 3) float64 station/offset/height of the instance's points, metres.
    """
    import shapely

    if template.section is not None:
        shrinks = (0.0,)  # an exact design section is not moved
    rng = np.random.default_rng(0)
    pick = sth if len(sth) <= sample else sth[rng.choice(len(sth), sample, replace=False)]
    points = shapely.points(pick[:, 1], pick[:, 2])
    best = None
    for shrink in shrinks:
        profiles = profiles_from_template(template, epsilon, anchor, shrink)
        if not profiles:
            continue
        boundary = shapely.union_all(
            [shapely.Polygon(p.outer, list(p.holes)).boundary for p in profiles]
        )
        score = float(np.mean(shapely.distance(points, boundary)))
        if best is None or score < best[0]:
            best = (score, profiles, shrink)
    if best is None:
        raise MeshError(f"sweep: template {template.name} gives no profile at any shrink {shrinks}")
    return best[1], best[2], best[0]
