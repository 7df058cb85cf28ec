"""Completion from design: the parts of an element no scanner saw, from its template.

A scan never sees a box girder's inner cell, a pavement's underside, a bearing's top and
bottom or a pier's buried foot. The template that matched the instance carries the
element's design section (its mask, placed by its anchor in the axis frame), so the
hidden faces are taken from there, the seen ones from the points:

1. :func:`register_anchor` moves the design section onto the points (a translation in
   (t, h) found on a distance field of its outline), so a template placed by an estimated
   axis, which lies centimetres off the design axis, still sits on the scanned faces.
2. The sweep (:mod:`bridgetwin.mesh.objects`) fits the seen edges to the points and keeps
   the design's position for the rest; a small element is placed as its design solid
   (:mod:`bridgetwin.mesh.design`).
3. :func:`check_reach` refuses a completion whose design section reaches farther than
   ``completion_reach`` beyond the points' extent: the template is then not this
   element's (or is placed wrongly) and the element is meshed from its points alone.
4. :func:`surface_shares` says which share of the finished mesh's surface lies on the
   points and which comes from the design (or, without a design, from closing the hull).
"""

from __future__ import annotations

from typing import NamedTuple

import cv2
import numpy as np
from scipy.spatial import cKDTree

from bridgetwin.core.errors import MeshError
from bridgetwin.core.types import ElementMesh, Template
from bridgetwin.mesh.config import MeshConfig
from bridgetwin.mesh.profile import Profile, cut_profiles, profiles_from_template


def _outline_field(profiles: list[Profile], resolution: float, margin: float):
    """Distance, metres, from each cell of a (t, h) grid to the profiles' outlines.

    Returns (field (H, W) float32, t0, h0): cell (row, col) is centred at
    t0 + (col + 0.5) r, h0 - (row + 0.5) r."""
    rings = [p.outer for p in profiles] + [h for p in profiles for h in p.holes]
    every = np.concatenate(rings)
    low, high = every.min(axis=0) - margin, every.max(axis=0) + margin
    t0, h0 = float(low[0]), float(high[1])
    shape = (int(np.ceil((high[1] - low[1]) / resolution)) + 1, int(np.ceil((high[0] - low[0]) / resolution)) + 1)
    edges = np.full(shape, 255, np.uint8)
    for ring in rings:
        pixels = np.column_stack([(ring[:, 0] - t0) / resolution, (h0 - ring[:, 1]) / resolution])
        cv2.polylines(edges, [np.round(pixels).astype(np.int32)], True, 0, 1)
    field = cv2.distanceTransform(edges, cv2.DIST_L2, cv2.DIST_MASK_PRECISE) * resolution
    return field, t0, h0


def _scores(field, t0, h0, resolution, th: np.ndarray, shifts: np.ndarray, cap: float) -> np.ndarray:
    """(K,) root mean square capped distance of the points th (N, 2) moved by -shift
    (K, 2) to the outline (moving the outline by +shift is the same). Squared, so an
    outline drawn a little grown sits evenly between opposite faces instead of on one."""
    cols = np.floor((th[None, :, 0] - shifts[:, None, 0] - t0) / resolution).astype(np.int64)
    rows = np.floor((h0 - (th[None, :, 1] - shifts[:, None, 1])) / resolution).astype(np.int64)
    inside = (rows >= 0) & (rows < field.shape[0]) & (cols >= 0) & (cols < field.shape[1])
    d = np.full(rows.shape, cap, np.float32)
    d[inside] = np.minimum(field[rows[inside], cols[inside]], cap)
    return np.sqrt(np.mean(np.square(d), axis=1))


def _thickest_shrink(mask: np.ndarray) -> float:
    """The largest inward shift, pixels, that leaves the mask's thickest part a pixel
    thick: a layer drawn three pixels deep (a pavement thinner than a pixel, grown for
    matching) keeps one pixel's thickness instead of collapsing."""
    inside = cv2.distanceTransform(np.pad(mask, 1).astype(np.uint8), cv2.DIST_L2, cv2.DIST_MASK_PRECISE)
    return max(float(inside.max()) - 1.0, 0.0)


def _refined_shift(profiles: list[Profile], th: np.ndarray, start: np.ndarray, resolution: float, cap: float,
                   cost: float, sample: int = 500) -> np.ndarray:
    """(2,) the shift within a cell of ``start`` (metres) whose outline lies closest to
    the points ``th`` (N, 2) by exact distances (root mean square, capped at ``cap``, plus
    ``cost`` per metre of shift), to an eighth of ``resolution``: the distance field's
    cells are a centimetre, and a hidden face keeps its design distance to the seen one
    only as well as the seen one is placed (a pavement 8 cm thick is 12 % off by a
    centimetre)."""
    import shapely

    boundary = shapely.union_all([shapely.Polygon(p.outer, list(p.holes)).boundary for p in profiles])
    shapely.prepare(boundary)
    pick = th if len(th) <= sample else th[np.random.default_rng(1).choice(len(th), sample, replace=False)]
    best = np.asarray(start, dtype=np.float64)
    for step in (resolution / 2, resolution / 4, resolution / 8):
        offsets = np.arange(-1, 2) * step
        grid = best + np.stack(np.meshgrid(offsets, offsets, indexing="ij"), axis=-1).reshape(-1, 2)
        scores = [float(np.sqrt(np.mean(np.minimum(shapely.distance(
            shapely.points(pick[:, 0] - shift[0], pick[:, 1] - shift[1]), boundary), cap) ** 2)))
            + cost * float(np.hypot(*shift)) for shift in grid]
        best = grid[int(np.argmin(scores))]
    return best


class Registration(NamedTuple):
    """Where the design section fits the points: ``anchor`` (t, h) metres, the
    ``shift`` from the start (metres), the capped rms distance ``score`` there and
    ``unmoved`` at the start (metres), and the ``shrink`` used (pixels)."""

    anchor: tuple[float, float]
    shift: float
    score: float
    shrink: float
    unmoved: float


def design_shrink(template: Template, config: MeshConfig) -> float:
    """Pixels the template's outline is moved inward to lie on the design faces:
    ``completion_shrink``, or less for a part so thin that it would vanish
    (:func:`_thickest_shrink`); none for an exact design section."""
    if template.section is not None:
        return 0.0
    return min(config.design.completion_shrink, _thickest_shrink(template.mask))


def register_anchor(
    template: Template, th: np.ndarray, anchor: tuple[float, float] | None, config: MeshConfig,
    sample: int | None = None,
) -> Registration:
    """The anchor that puts the template's design outline on the points.

    th : (N, 2) float64 (t, h) of the instance's points, metres, axis frame
    anchor : where to start (the matched or design top-left (t, h)); None = design anchor
    sample : points scored per shift (default ``completion_sample``)
    The outline, moved inward by :func:`design_shrink` pixels (masks are drawn grown), is
    shifted over a grid ``completion_search`` metres either way in t and h, coarse then
    fine; the shift whose outline lies closest to the points (root mean square, distances capped
    at ``completion_cap``: points of another element must not pull it) wins, each metre of
    shift costing ``completion_resolution / completion_search`` of rms (a slab seen only
    from above fits its top or, moved by its thickness, its bottom: the smaller shift wins). Only the translation is fitted, so the hidden faces (a box girder's
    inner cell) keep their design place relative to the seen ones. Returns a
    :class:`Registration`.
    Raises :class:`MeshError` when the template has no anchor or its mask no outline.
    """
    start = template.anchor if anchor is None else anchor
    if start is None:
        raise MeshError(f"template {template.name} has no anchor (t, h); add it to its JSON sidecar")
    shrink = design_shrink(template, config)
    profiles = profiles_from_template(template, config.sweep.profile_epsilon, start, shrink)
    if not profiles:
        raise MeshError(f"template {template.name}: its mask gives no outline")
    if len(th) == 0:
        return Registration((float(start[0]), float(start[1])), 0.0, float("nan"), shrink, float("nan"))
    sample = config.design.completion_sample if sample is None else sample
    pick = th if len(th) <= sample else th[np.random.default_rng(0).choice(len(th), sample, replace=False)]
    resolution, reach = config.design.completion_resolution, config.design.completion_search
    field, t0, h0 = _outline_field(profiles, resolution, reach + config.design.completion_cap)
    best = np.zeros(2)
    for step, span in ((4 * resolution, reach), (resolution, 4 * resolution)):
        offsets = np.arange(-span, span + 1e-9, step)
        grid = best + np.stack(np.meshgrid(offsets, offsets, indexing="ij"), axis=-1).reshape(-1, 2)
        grid = grid[np.abs(grid).max(axis=1) <= reach + 1e-9]
        # a flat face fixes only the shift across it, and a slab seen from one side fits
        # its top or its parallel bottom: a shift must gain more than the field's cell
        # quantizes (a cell of rms over the whole search), else the smaller shift wins
        score = _scores(field, t0, h0, resolution, pick, grid, config.design.completion_cap) \
            + resolution / reach * np.linalg.norm(grid, axis=1)
        best = grid[int(np.argmin(score))]
    best = _refined_shift(profiles, pick, best, resolution, config.design.completion_cap, resolution / reach)
    final, unmoved = (float(v) for v in _scores(field, t0, h0, resolution, pick, np.array([best, [0.0, 0.0]]),
                                                 config.design.completion_cap))
    return Registration((float(start[0] + best[0]), float(start[1] + best[1])), float(np.linalg.norm(best)),
                        final, shrink, unmoved)


def _seen_share(profiles: list[Profile], th: np.ndarray, k: int, config: MeshConfig) -> float:
    """The largest share of the section's extent in coordinate ``k`` (0 = t, 1 = h) that
    the points ``th`` (N, 2) span within one strip ``completion_strip`` wide across it.

    Spanning the section's height overall is not seeing it: the points of a crowned slab
    seen only from above span its crown, in every strip only its top. A face across the
    direction shows the extent within its strip (a road divider's side, down to the
    pavement it stands on). Where the section is thinner than a strip in ``k`` no
    points show its extent: the spread of a pavement's top, with kerb points labeled
    pavement, spans half of its 8 cm."""
    from shapely.geometry import Polygon, box
    from shapely.ops import unary_union

    section = unary_union([Polygon(p.outer, list(p.holes)).buffer(0) for p in profiles])
    other = 1 - k
    edges = np.arange(th[:, other].min(), th[:, other].max() + config.design.completion_strip, config.design.completion_strip)
    strip = np.clip(np.searchsorted(edges, th[:, other]) - 1, 0, max(len(edges) - 2, 0))
    best = 0.0
    for j in np.unique(strip):
        own = th[strip == j, k]
        if len(own) < config.fit.fit_min_points:
            continue
        a, b = edges[j], edges[j] + config.design.completion_strip
        window = box(-1e9, a, 1e9, b) if k == 0 else box(a, -1e9, b, 1e9)
        part = section.intersection(window)
        if part.is_empty:
            continue
        lo, hi = part.bounds[k], part.bounds[k + 2]
        if hi - lo >= config.design.completion_strip:
            span = np.subtract(*np.quantile(own, [0.995, 0.005]))
            best = max(best, float(span / (hi - lo)))
    return best


def clip_to_points(profiles: list[Profile], th: np.ndarray, config: MeshConfig) -> tuple[list[Profile], list[str]]:
    """The design section cut to the points' extent where the points show it.

    th : (N, 2) float64 points, metres. In t and in h, where the points span at least
    ``completion_seen_share`` of the section's extent within one strip across it
    (:func:`_seen_share`: faces across that direction were seen down to their end: a
    road divider's sides down to the pavement it stands on),
    the section is cut to the points' 0.5-99.5 % range grown by ``completion_margin``;
    elsewhere (a pavement seen only from above) the design's extent stays. The top is
    never cut: a hidden top carries another element (the pavement on the box girder),
    and the points' highest are then the edges beside it, not the top. This is the
    intersection of what the points show and the design. Returns the profiles and the
    directions cut ("t", "h")."""
    every = np.concatenate([p.outer for p in profiles])
    d_low, d_high = every.min(axis=0), every.max(axis=0)
    low, high = np.quantile(th, [0.005, 0.995], axis=0)
    seen = np.array([_seen_share(profiles, th, k, config) >= config.design.completion_seen_share for k in (0, 1)])
    cut_low = np.where(seen, np.maximum(d_low, low - config.design.completion_margin), d_low)
    cut_high = np.where(seen, np.minimum(d_high, high + config.design.completion_margin), d_high)
    cut_high[1] = d_high[1]
    if np.allclose(cut_low, d_low) and np.allclose(cut_high, d_high):
        return profiles, []
    out = cut_profiles(profiles, (cut_low[0], cut_low[1], cut_high[0], cut_high[1]))
    cut = [axis for axis, k in (("t", 0), ("h", 1)) if cut_low[k] > d_low[k] + 1e-9 or cut_high[k] < d_high[k] - 1e-9]
    return (out or profiles), cut


def check_reach(profiles: list[Profile], th: np.ndarray, config: MeshConfig, name: str) -> float:
    """How far, metres, the design section reaches beyond the points' extent in (t, h).

    th : (N, 2) float64 points, metres. The extent is their 0.5-99.5 % range; a design
    part no scanner sees (a pavement's thickness under its seen top, a pier's foot) may
    lie outside it by up to ``completion_reach``. Raises :class:`MeshError` naming the
    element when the section reaches farther: that completion is refused.
    """
    every = np.concatenate([p.outer for p in profiles])
    low, high = np.quantile(th, [0.005, 0.995], axis=0)
    beyond = float(max(np.max(low - every.min(axis=0)), np.max(every.max(axis=0) - high), 0.0))
    if beyond > config.design.completion_reach:
        raise MeshError(f"{name}: its design section reaches {beyond:.2f} m beyond its points, more than "
                        f"completion_reach {config.design.completion_reach} m")
    return beyond


def surface_shares(mesh: ElementMesh, xyz: np.ndarray, completed: bool, config: MeshConfig) -> dict:
    """Which share of the mesh's surface comes from the points and which from elsewhere.

    xyz : (N, 3) float64 the instance's points, metres. A surface sample (area-weighted,
    seeded) within ``surface_reach`` of a point is on the points; the rest comes from the
    design when ``completed`` (the mesh was completed from its template), else from
    closing the points' hull. Returns {"points": share, "design": share, "closed": share}
    (they sum to 1).
    """
    import trimesh

    surface, _ = trimesh.sample.sample_surface(mesh.to_trimesh(), config.design.surface_sample, seed=0)
    pick = xyz if len(xyz) <= 200_000 else xyz[np.random.default_rng(0).choice(len(xyz), 200_000, replace=False)]
    centre = pick.mean(axis=0)
    distance, _ = cKDTree(pick - centre).query(np.asarray(surface) - centre, workers=-1)
    seen = float(np.mean(distance <= config.design.surface_reach))
    rest = round(1.0 - seen, 4)
    return {"points": round(seen, 4), "design": rest if completed else 0.0, "closed": 0.0 if completed else rest}
