"""Small elements (bearings) as their design solid.

A bearing is seen by a few dozen points on its side faces; a hull of them is a sliver.
Its design is known: the cross-section template's design section (or, without one, its
mask) gives its width across the axis and its height, the elevation template's (if there
is one) its length along the axis. The solid is that section carried along the axis over
that length, so the axis orients it. Its size is the design's: the exact section, or the
mask less the pixels it was grown by for matching (``completion_shrink`` each side). Its place is
where its faces meet the points best (:func:`_box_centre`), so a few points of the pier
or girder lent to it by labeling do not pull it. With ``design_seen_share`` below 1, a
direction the points span at least that share of is sized by their range instead
(:func:`_sized`).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from bridgetwin.axis.frame import AxisFrame
from bridgetwin.core.errors import MeshError
from bridgetwin.core.types import ElementMesh, Template
from bridgetwin.mesh.config import MeshConfig
from bridgetwin.mesh.profile import Profile, profiles_from_mask, profiles_from_section, sweep_mesh


class _Outline(NamedTuple):
    """A template's element outline with its top-left corner at (0, 0): ``profiles``,
    the ``grown`` margin each side that is not the element (metres: a mask is drawn grown
    for matching, an exact design section is not) and the ``least`` size it keeps."""

    profiles: list[Profile]
    grown: float
    least: float


def _outline(template: Template, config: MeshConfig) -> _Outline:
    """The exact design section of ``template`` when it has one, else its mask's outline
    less ``completion_shrink`` pixels each side (masks hold the pixels the outline passes
    through and one more, 1.5 px each side on average)."""
    if template.section is not None:
        return _Outline(profiles_from_section(template.section, (0.0, 0.0)), 0.0, 0.0)
    profiles = profiles_from_mask(template.mask, template.pixel_size, (0.0, 0.0), config.sweep.profile_epsilon, 0.0)
    if not profiles:
        raise MeshError(f"design solid: the mask of template {template.name} gives no outline")
    return _Outline(profiles, config.design.completion_shrink * template.pixel_size, template.pixel_size)


def _bounds(profiles: list[Profile]) -> tuple[np.ndarray, np.ndarray]:
    ring = np.concatenate([p.outer for p in profiles])
    return ring.min(axis=0), ring.max(axis=0)


def _centred_anchor(outline: _Outline, u: float, h: float) -> tuple[float, float]:
    """(u, h) of the top-left corner of ``outline`` that puts its bounding box centre at
    (u, h), metres."""
    low, high = _bounds(outline.profiles)
    middle = 0.5 * (low + high)
    return float(u - middle[0]), float(h - middle[1])


def _sized(outline: _Outline, anchor: tuple[float, float], span: np.ndarray,
           config: MeshConfig) -> tuple[list[Profile], np.ndarray]:
    """The profiles of ``outline``, its corner at ``anchor``, scaled about their centre to
    the size the points show.

    span : (2,) metres, the points' range in (u, h). Per direction the size is the
    points' range where they span at least ``design_seen_share`` of the design's less
    the grown margin each side (a face across it was seen; never more than the design),
    else the design's less that margin. Returns the profiles and the (2,) size, metres."""
    shift = np.asarray(anchor, dtype=np.float64)
    profiles = [Profile(p.outer + shift, tuple(h + shift for h in p.holes)) for p in outline.profiles]
    low, high = _bounds(profiles)
    design = high - low
    drawn = np.maximum(design - 2 * outline.grown, outline.least)
    seen = span >= config.design.design_seen_share * drawn
    size = np.where(seen, np.minimum(span, drawn), drawn)
    middle, factor = 0.5 * (low + high), size / design

    def scale(points: np.ndarray) -> np.ndarray:
        return middle + (points - middle) * factor

    return [Profile(scale(p.outer), tuple(scale(h) for h in p.holes)) for p in profiles], size


def _box_scores(sth: np.ndarray, centres: np.ndarray, half: np.ndarray, cap: float, chunk: int = 2000) -> np.ndarray:
    """(K,) root mean square distance, capped at ``cap``, of the points ``sth`` (N, 3) to
    the faces of the boxes of half sizes ``half`` (3,) centred at ``centres`` (K, 3)."""
    out = np.empty(len(centres))
    for start in range(0, len(centres), chunk):
        local = np.abs(sth[None, :, :] - centres[start : start + chunk, None, :]) - half  # (k, N, 3)
        outside = np.linalg.norm(np.maximum(local, 0.0), axis=2)
        inside = np.minimum(np.max(local, axis=2), 0.0)  # minus the distance to the nearest face
        out[start : start + chunk] = np.sqrt(np.mean(np.square(np.minimum(outside - inside, cap)), axis=1))
    return out


def _box_centre(sth: np.ndarray, centre: np.ndarray, half: np.ndarray, config: MeshConfig,
                prefer: np.ndarray | None = None) -> np.ndarray:
    """(3,) centre (s, t, h), metres, of a box of half sizes ``half`` (3,) whose faces lie
    closest to the points ``sth`` (N, 3) (root mean square, distances capped at
    ``completion_cap``), searched about ``centre`` ``completion_search`` metres or the
    box's half size, whichever is more (points on one face only lie at the box's middle
    plane until it moves by that much), coarse then fine. Each metre away from ``prefer``
    (the design's place, (3,); default ``centre``) costs ``completion_resolution /
    completion_search`` of rms: a bearing seen on one side face fits on either side of
    it, and the design says which."""
    design = config.design
    prefer = centre if prefer is None else prefer
    cost = design.completion_resolution / design.completion_search
    best = np.zeros(3)
    coarse = np.maximum(design.completion_search, half)
    for step, reach in ((4 * design.completion_resolution, coarse),
                        (design.completion_resolution, np.full(3, 4 * design.completion_resolution))):
        axes = [np.arange(-r, r + 1e-9, step) for r in reach]
        grid = best + np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
        score = _box_scores(sth, centre + grid, half, design.completion_cap) \
            + cost * np.linalg.norm(centre + grid - prefer, axis=1)
        best = grid[int(np.argmin(score))]
    return centre + best


def _misfit(xyz: np.ndarray, mesh: ElementMesh, sample: int = 2000) -> float:
    """Median distance, metres, of (at most ``sample`` of) the points ``xyz`` (N, 3) to
    ``mesh``: a few points of the pier or girder lent to the bearing by labeling do not
    move it, a solid most points miss does."""
    from bridgetwin.mesh.distance import point_mesh_distance

    pick = xyz if len(xyz) <= sample else xyz[np.random.default_rng(0).choice(len(xyz), sample, replace=False)]
    return float(np.median(point_mesh_distance(pick, mesh.vertices, mesh.faces)))


def _design_place(outline: _Outline, anchor: tuple[float, float] | None, centre: np.ndarray) -> np.ndarray:
    """(3,) where the design puts the solid's centre: the points' station, and the (t, h)
    of the outline's middle with its corner at ``anchor``, mirrored across the axis when
    the points ``centre`` (3,) lie on the other side; ``centre`` without an anchor."""
    if anchor is None:
        return centre
    low, high = _bounds(outline.profiles)
    t, h = np.asarray(anchor, dtype=np.float64) + 0.5 * (low + high)
    return np.array([centre[0], -t if t * centre[1] < 0 else t, h])


def _along_group(stations: np.ndarray, length: float) -> np.ndarray:
    """(N,) bool: the points, by their ``stations`` (N,), that are the element's: the most
    that lie within one stretch of its design ``length`` along the axis, and a quarter
    more (scan noise, the axis frame's curvature), and of two stretches as full the one
    whose points span more of it (a face seen along its length, against a pier face's top
    edge at one station that labeling lent to the bearing two metres away). A stretch, not
    groups split at gaps: a bearing whose middle the scan missed keeps both its ends."""
    order = np.argsort(stations)
    ordered = stations[order]
    stop = np.searchsorted(ordered, ordered + 1.25 * length, side="right")
    count = stop - np.arange(len(ordered))
    spread = ordered[stop - 1] - ordered
    best = int(np.lexsort((spread, count))[-1])
    out = np.zeros(len(stations), dtype=bool)
    out[order[best : stop[best]]] = True
    return out


def placed_points(stations: np.ndarray, params: dict) -> np.ndarray:
    """(N,) bool: the points, by their ``stations`` (N,), that a design solid with these
    ``params`` was placed on: within half its length of it along the axis. The others are
    its ``stray_points``, left out of the placement."""
    s0, s1 = params["stations"]
    margin = 0.5 * (s1 - s0)
    return (stations >= s0 - margin) & (stations <= s1 + margin)


def design_solid(
    xyz: np.ndarray, class_name: str, instance: int, axis: AxisFrame, section: Template,
    elevation: Template | None, config: MeshConfig, matched: tuple[float, float] | None = None,
) -> tuple[ElementMesh, dict]:
    """The design solid of one small element and what it came from.

    xyz : (N, 3) float64 points of the instance, metres, project CRS (N >= 1)
    section : its cross-section template (mask = section in (t, h))
    elevation : its longitudinal template (mask = side view in (s, h)), or None: the
        length along the axis then is the points' station range
    matched : where the section's top-left corner matched, (t, h) metres; None = its
        design anchor, if any. Where the points leave the solid's place open (one side
        face seen), the solid goes where this puts it, mirrored across the axis for an
        element on the other side
    Returns the closed mesh and its parameters (``solid`` = "design"). A solid whose
    points lie farther than ``design_misfit`` from it (median) is refused
    (:class:`MeshError`): they are not, or not only, this element's. With an elevation
    template, points apart from the element's group along the axis (:func:`_along_group`)
    are left out of the placement and counted (``stray_points``).
    """
    if len(xyz) == 0:
        raise MeshError(f"{class_name}_{instance}: no points to place the design solid")
    xyz = np.asarray(xyz, dtype=np.float64)
    sth = axis.to_sth(xyz)
    side = None if elevation is None else _outline(elevation, config)
    stray = 0
    if side is not None:
        side_low, side_high = _bounds(side.profiles)
        mine = _along_group(sth[:, 0], max(float(side_high[0] - side_low[0]), elevation.pixel_size))
        stray = int((~mine).sum())
        xyz, sth = xyz[mine], sth[mine]
    low, high = np.quantile(sth, config.design.design_range_quantiles, axis=0)
    # n points spread evenly over a face span (n - 1) / (n + 1) of it on average
    centre, span = 0.5 * (low + high), (high - low) * (len(sth) + 1) / max(len(sth) - 1, 1)
    outline = _outline(section, config)
    anchor = _centred_anchor(outline, centre[1], centre[2])
    profiles, size = _sized(outline, anchor, span[1:], config)
    along, length = "points' station range", float(span[0])
    if side is not None:
        _, side_size = _sized(side, _centred_anchor(side, centre[0], centre[2]), span[[0, 2]], config)
        length = float(side_size[0])
        along = f"elevation template {elevation.name}, {length:.3f} m"
    if length < section.pixel_size:  # one face seen: its noise is no length
        raise MeshError(f"{class_name}_{instance}: the points span no length along the axis; "
                        "give an elevation template of the class")
    # the solid of design size goes where its faces meet the points best (a few points
    # of the pier or girder lent to it by labeling do not pull its centre)
    centre = _box_centre(sth, centre, 0.5 * np.array([length, size[0], size[1]]), config,
                         _design_place(outline, section.anchor if matched is None else matched, centre))
    profiles, size = _sized(outline, _centred_anchor(outline, centre[1], centre[2]), span[1:], config)
    s0, s1 = float(centre[0] - length / 2), float(centre[0] + length / 2)
    mesh = sweep_mesh(profiles, axis, np.array([s0, s1]), class_name, instance)
    misfit = _misfit(xyz, mesh)
    if misfit > config.design.design_misfit:  # the points are not the design's (or not all of them)
        raise MeshError(f"{class_name}_{instance}: its points lie {misfit:.3f} m from the design solid of "
                        f"template {section.name} (median), more than design_misfit {config.design.design_misfit} m")
    params = {
        "solid": "design",
        "profile": f"template {section.name}, {size[0]:.3f} m across and {size[1]:.3f} m high",
        "along": along,
        "profile_area": float(sum(p.area for p in profiles)),
        "stations": [s0, s1],
        "centre_sth": [round(float(v), 4) for v in centre],
        "design_misfit": round(misfit, 4),
        "stray_points": stray,
    }
    return mesh, params
