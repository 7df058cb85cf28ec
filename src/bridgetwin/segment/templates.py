"""Make templates: cut one from a section image, or derive them from a labeled cloud at
one station (what a user does after labelling a single cross-section by hand)."""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import cv2
import numpy as np
from scipy import ndimage
from scipy.spatial import cKDTree

from bridgetwin.axis.frame import AxisFrame, axis_frame
from bridgetwin.core.config import bounded, check_fields
from bridgetwin.core.errors import ParameterError, TemplateError
from bridgetwin.core.names import check_name
from bridgetwin.core.types import Alignment, PointCloud, Template
from bridgetwin.model.ontology import class_kinds
from bridgetwin.segment.config import SectionConfig, SegmentConfig
from bridgetwin.segment.match import blur, is_small, window_side
from bridgetwin.segment.raster import occupancy_image, point_counts
from bridgetwin.segment.refine import terrain_cells
from bridgetwin.segment.sections import SectionSkew, estimate_skew


@dataclass(frozen=True)
class DeriveConfig:
    """pixel_size : metres; thickness : slice thickness around the station, metres;
    context : metres of surroundings added around each element's extent; min_points :
    section pixels a class must own in the slice for a template to be made (a guardrail
    seen from below the deck owns four or five); close : pixels of
    morphological closing that turn the element's scanned outline into a filled mask;
    reach : metres either side of the station where a labeled element the slice misses is
    still taken, from the slice nearest the station that holds it (a section labeled at a
    back wall shows the wing walls behind it; a slice of 1 m holds only the wall);
    below : pixels of window kept below the slice's lowest point for a class of
        ``variant_classes``, so a pier standing on the ground (the lowest points) does not
        run out of the bottom of its window, which matching reads as an element going on
        below (a pier head into its shaft); a wall's template keeps none (the empty rows
        would have to be empty where the terrain under it is higher);
    variant_similarity : within ``reach`` an element also gives a template from every
    other slice (a thickness apart) where it looks different: its normalized
    correlation with each template kept of its class is below this (the default is
    matching's t1: a look the kept templates would not be accepted on). A slice through a
    pier's face shows a filled area, one through its middle only two side lines;
    variant_share : such a slice counts only where the element owns at least this share of
    the labeled pixels in its own extent (one that grazes a wing wall shows the back wall
    across it); variant_classes : the classes that get such variants (default: the
    ontology's vertical and small ones, which stand in a few slices, faces and all; a wall
    across the axis cut behind its face shows it in pieces between the girders resting on
    it, a template that took the wing walls' tops for the wall);
    along_classes : classes that run along the axis (the ontology's shape "along"): such
    an element is cut, within ``reach``, from the slice where the other classes own the
    fewest pixels (:func:`_class_slices`), with its own points over the whole stretch of
    ``reach`` either side of the station (one slice misses what stands on it or shadows
    it);
    mirror : a class whose templates all lie on one side of the axis stands on both sides
    (:func:`_both_sides`);
    skew_deg : the angle of the sections at the two ends of the axis, degrees, as
    segment's ``section.skew_deg``; None = estimated from the cloud as segment estimates
    it (:func:`~bridgetwin.segment.sections.estimate_skew`), so that a template is cut as
    the sections it is matched in."""

    pixel_size: float = bounded(0.10, above=0.0, high=10.0)
    thickness: float = bounded(1.0, above=0.0, high=100.0)
    context: float = bounded(1.0, low=0.0, high=100.0)
    min_points: int = bounded(4, low=1)
    close: int = bounded(2, low=0, high=50)
    reach: float = bounded(2.0, low=0.0, high=100.0)
    below: int = bounded(2, low=0, high=100)
    variant_similarity: float = bounded(0.75, low=0.0, high=1.0)
    variant_share: float = bounded(0.5, low=0.0, high=1.0)
    mirror: bool = True
    skew_deg: tuple[float, float] | None = bounded(None, low=-60.0, high=60.0)
    variant_classes: tuple[str, ...] = field(
        default_factory=lambda: tuple(sorted(class_kinds().vertical | class_kinds().small)))
    along_classes: tuple[str, ...] = field(default_factory=lambda: tuple(sorted(class_kinds().along)))
    across_classes: tuple[str, ...] = field(default_factory=lambda: tuple(sorted(class_kinds().across)))

    def __post_init__(self) -> None:
        check_fields(self, "template derive")


def cut_template(
    image: np.ndarray,
    rect: tuple[int, int, int, int],
    class_name: str,
    pixel_size: float,
    name: str,
    mask_image: np.ndarray | None = None,
    colour: tuple[int, int, int] | None = None,
    origin: tuple[float, float] | None = None,
    expected_count: int | None = None,
    view: str = "cross",
    offset: float | None = None,
) -> Template:
    """A template cut from a section image.

    image : (H, W) uint8 grey or (H, W, 3) uint8 BGR section image
    rect : (col, row, width, height) pixels of the window
    mask_image : (H, W) image whose non-zero pixels in the window are the element, or
    colour : (R, G, B) of the pixels of ``image`` painted as the element
    origin : (t0, h0) of the image's top-left corner, metres, to record the anchor
        (station and height in a longitudinal section)
    view : "cross" or "longitudinal"; offset : a longitudinal section's slab offset, metres
    """
    col, row, width, height = rect
    if width <= 0 or height <= 0 or col < 0 or row < 0 or row + height > image.shape[0] or col + width > image.shape[1]:
        raise ParameterError(
            f"template cut: --rect {col},{row},{width},{height} does not lie inside the "
            f"{image.shape[1]}x{image.shape[0]} px image"
        )
    window = (slice(row, row + height), slice(col, col + width))
    if (mask_image is None) == (colour is None):
        raise ParameterError("template cut: give exactly one of --mask (image) or --colour R,G,B")
    if mask_image is not None:
        if mask_image.shape[:2] != image.shape[:2]:
            raise TemplateError(
                f"template cut: mask image {mask_image.shape[:2]} and section image {image.shape[:2]} differ in size"
            )
        grey_mask = mask_image if mask_image.ndim == 2 else mask_image.max(axis=2)
        mask = grey_mask[window] > 0
    else:
        if image.ndim != 3:
            raise ParameterError("template cut: --colour needs a colour image with the element painted in")
        bgr = np.array(colour[::-1], dtype=np.int16)
        mask = np.all(np.abs(image[window].astype(np.int16) - bgr) <= 10, axis=2)
    if not mask.any():
        raise TemplateError(f"template {name}: the element mask is empty in the chosen rectangle; mark the element")
    grey = image if image.ndim == 2 else image.max(axis=2)
    occupied = np.where(grey[window] > 0, 255, 0).astype(np.uint8)
    anchor = None
    if origin is not None:
        anchor = (origin[0] + col * pixel_size, origin[1] - row * pixel_size)
    return Template(occupied, mask, class_name, pixel_size, view=view, name=name, expected_count=expected_count,
                    anchor=anchor, offset=offset if view == "longitudinal" else None)


def derive_templates(
    cloud: PointCloud,
    alignment: Alignment,
    station: float,
    config: DeriveConfig = DeriveConfig(),
    skip: frozenset[str] = frozenset(),
    skew: SectionSkew | None = None,
) -> list[Template]:
    """One template per labeled element (connected part of a class) in the slice at
    ``station``: the occupancy of every point in a window around it (its context), the
    mask its own filled pixels, the anchor its design place. Several parts of one class
    (left and right guardrail) give one template each, named ``<class>_<part>``.

    skip : classes that get no template (ground, vegetation: what the ontology marks as no
        part of the bridge); their points still are context
    skew : the angle of the slices (:func:`derive_skew` of the cloud when None)
    Raises :class:`ParameterError` naming the station when it holds no labeled point, or
    labeled points of skipped classes only.
    """
    if cloud.label is None or not (cloud.label > 0).any():
        raise ParameterError(f"{cloud.source}: the cloud has no labels; derive templates from a labeled cloud")
    frame = axis_frame(alignment)
    sth = frame.to_sth(cloud.xyz)
    sth = (derive_skew(sth, frame, config) if skew is None else skew).shear(sth)
    inside = np.abs(sth[:, 0] - station) <= config.thickness / 2
    if inside.sum() < config.min_points:
        raise ParameterError(
            f"template derive: station {station} m holds {int(inside.sum())} points; choose a station "
            f"within 0-{frame.length:.1f} m where the bridge was scanned"
        )
    t, h, label = sth[inside, 1], sth[inside, 2], cloud.label[inside]
    present = {cloud.classes.get(int(k), f"class_{k}") for k in np.unique(label).tolist() if k != 0}
    if not present:
        raise ParameterError(f"template derive: {cloud.source} has no labeled point at station {station} m")
    if present <= skip:
        raise ParameterError(
            f"template derive: at station {station} m {cloud.source} labels only {', '.join(sorted(present))}, "
            "which are no part of the bridge; label the bridge's elements in that section"
        )
    templates: list[Template] = []
    along = {key for key, name in cloud.classes.items() if name in config.along_classes}
    window = np.abs(sth[:, 0] - station) <= config.thickness / 2 + config.reach
    road = _road(sth, cloud.label, window, along, config)
    across = {key for key, name in cloud.classes.items() if name in config.across_classes}
    for class_id, centre in _class_slices(sth, cloud.label, station, config, along, across):
        name = cloud.classes.get(int(class_id), f"class_{class_id}")
        if name in skip:
            continue
        check_name(name, f"{cloud.source}: class", TemplateError)
        kept: list[Template] = []
        near = window & (cloud.label == class_id)
        is_across = name in config.across_classes
        depth = _depth_across(sth[near], station, config) if is_across else None
        top_depth = _depth_across(sth[near & road], station, config) if is_across else None
        looks = _variant_slices(sth, cloud.label, station, centre, class_id, config) if name in config.variant_classes else []
        for number, at in enumerate([centre, *looks]):
            in_slice = np.abs(sth[:, 0] - at) <= config.thickness / 2
            if name in config.along_classes:
                # its section is the same all along: the stretch fills what covers it
                # in one slice (a parked car on an approach slab, a scanner's shadow)
                in_slice |= near
            for template in _element_templates(sth[in_slice], cloud.label[in_slice], class_id, name, config,
                                               sth[near, 1:]):
                if number and max((similarity(template, other) for other in kept), default=0.0) >= config.variant_similarity:
                    continue
                place = frame.from_sth(np.array([[at, *template.anchor]]))[0]
                kept.append(replace(template, name=template.name + (f"_v{number}" if number else ""),
                                    anchor_xyz=tuple(float(v) for v in place), depth=depth,
                                    top_depth=top_depth))
        templates.extend(_both_sides(kept, config))
    if not templates:
        raise ParameterError(f"template derive: no labeled class owns {config.min_points} section pixels at station {station} m")
    return templates


def _road(sth: np.ndarray, label: np.ndarray, window: np.ndarray, along: set[int], config: DeriveConfig) -> np.ndarray:
    """(N,) bool: the points in ``window`` (N,) on the road's level, seen from above: the
    highest of their plan cell (two pixels; within a pixel of it) and within two pixels
    in height of the nearest such point of a class ``along`` the axis (the deck, the
    approach slab) less than a metre away in plan. A back wall's top is level with the
    road; a seat's ends beside the deck lie a storey lower."""
    out = np.zeros(len(sth), dtype=bool)
    index = np.flatnonzero(window)
    if len(index) == 0:
        return out
    cells, lowest = terrain_cells(sth[index] * np.array([1.0, 1.0, -1.0]), 2 * config.pixel_size)
    top = index[sth[index, 2] >= -lowest.ravel()[cells] - config.pixel_size]
    on_road = np.isin(label[top], list(along))
    if not on_road.any():
        return out
    road = top[on_road]
    distance, nearest = cKDTree(sth[road, :2]).query(sth[top, :2], distance_upper_bound=1.0)
    found = np.isfinite(distance)
    level = np.zeros(len(top), dtype=bool)
    level[found] = np.abs(sth[top[found], 2] - sth[road[nearest[found]], 2]) <= 2 * config.pixel_size
    out[top[level]] = True
    return out


def _depth_across(sth: np.ndarray, station: float, config: DeriveConfig) -> float | None:
    """How far along the axis an element across it reaches, metres: the spread (2 to 98 %)
    of its labeled points ``sth`` (n, 3) near ``station`` (all, or those on the road's
    level: :func:`_road`), of the largest part they form in plan, about the line
    s = a + b t fitted to them (a wall skewed more than the sections are is as deep),
    when they lie whole within ``reach`` of the station and spread less along the axis
    than across it (a back wall; not a wing wall running back from it); None otherwise:
    for fewer than ``_DEPTH_POINTS`` points (a seat under the deck shows no top at the
    road's level), or a spread under a pixel (a face seen only from the front shows no
    depth)."""
    sth = _largest_part(sth, 2 * config.pixel_size)
    if len(sth) < _DEPTH_POINTS:
        return None
    s, t = sth[:, 0], sth[:, 1]
    edge = config.thickness / 2 + config.reach - config.pixel_size
    (s0, t0), (s1, t1) = np.quantile(sth[:, :2], [0.02, 0.98], axis=0)
    if s0 < station - edge or s1 > station + edge or t1 - t0 < config.pixel_size:
        return None
    slope, intercept = np.polyfit(t, s, 1)
    r0, r1 = np.quantile(s - (intercept + slope * t), [0.02, 0.98])
    return float(r1 - r0) if config.pixel_size <= r1 - r0 < t1 - t0 else None


def _largest_part(sth: np.ndarray, cell: float) -> np.ndarray:
    """The points of ``sth`` (n, 3) in the largest 8-connected part of the plan cells
    (``cell`` metres) they occupy: one wing wall of the two a class labels."""
    if len(sth) == 0:
        return sth
    ij = np.floor((sth[:, :2] - sth[:, :2].min(axis=0)) / cell).astype(np.int64)
    occupied = np.zeros(tuple(ij.max(axis=0) + 1), dtype=bool)
    occupied[ij[:, 0], ij[:, 1]] = True
    parts, _ = ndimage.label(occupied, structure=np.ones((3, 3), dtype=bool))
    part = parts[ij[:, 0], ij[:, 1]]
    return sth[part == np.bincount(part).argmax()]


def derive_skew(sth: np.ndarray, frame: AxisFrame, config: DeriveConfig) -> SectionSkew:
    """The skew of the sections of a cloud's (N, 3) ``sth``, as segment finds it."""
    section = SectionConfig(pixel_size=config.pixel_size, skew_deg=config.skew_deg)
    return estimate_skew(sth, (float(frame.stations[0]), float(frame.stations[-1])), SegmentConfig(section=section))


def _both_sides(templates: list[Template], config: DeriveConfig) -> list[Template]:
    """A class's templates, each expecting one element on either side of the axis
    (:func:`~bridgetwin.segment.match.sided_templates` then mirrors it for the other side)
    when all lie wholly on one side (:func:`~bridgetwin.segment.match.window_side`) and
    ``mirror`` is on: the wing wall hidden behind its abutment on the labeled section
    stands on the other side all the same. Matching still wants the element's own points
    on that side."""
    if not config.mirror or {window_side(template) for template in templates} not in ({-1}, {1}):
        return templates
    return [replace(template, expected_count=2) for template in templates]


def _class_slices(sth: np.ndarray, label: np.ndarray, station: float, config: DeriveConfig,
                  along: set[int] = frozenset(), across: set[int] = frozenset()) -> list[tuple[int, float]]:
    """(class id, slice centre station) for every labeled class near ``station``: the
    slice nearest to the station, with its centre within ``reach`` metres (searched in
    steps of a tenth of the thickness), where the class owns ``min_points`` section pixels
    and at least half as many as in any slice there (a pixel is the class's where its
    points are the most). The half keeps an element out of a slice that only grazes it:
    the first slice to touch a wing wall holds the back wall across it.

    A class of ``along`` (ids of classes that run along the axis) is cut instead from the
    slice, among those, where the other classes own the fewest pixels: what it runs along
    with, not what stands across it at one station. The approach slab under the road at
    the back wall's station has the wall's face below it; a metre behind, only the wing
    walls and the ground are around it, as all along it."""
    half = config.thickness / 2
    near = (np.abs(sth[:, 0] - station) <= half + config.reach) & (label > 0)
    offsets = np.arange(0.0, config.reach + 1e-9, config.thickness / 10)
    centres = station + np.concatenate([[0.0], *[[-o, o] for o in offsets[1:]]])
    s, label = sth[near, 0], label[near]
    pixel = np.floor(sth[near, 1:] / config.pixel_size).astype(np.int64)
    pixel = (pixel[:, 0] << 32) + pixel[:, 1]
    owned = np.zeros((len(centres), 256), dtype=np.int64)
    for i, centre in enumerate(centres):
        inside = np.abs(s - centre) <= half
        if inside.any():
            owned[i] = _owned_pixels(pixel[inside], label[inside])
    found = []
    for class_id in sorted(set(np.unique(label).tolist())):
        counts = owned[:, class_id]
        enough = counts >= max(config.min_points, 0.5 * counts.max())
        if not enough.any():
            continue
        if class_id in across:
            chosen = int(np.argmax(counts >= _WHOLE * counts.max()))
        elif class_id in along:
            others = owned.sum(axis=1) - counts
            chosen = int(np.argmin(np.where(enough, others, np.iinfo(np.int64).max)))
        else:
            chosen = int(np.argmax(enough))
        found.append((int(class_id), float(centres[chosen])))
    return found


def _variant_slices(sth: np.ndarray, label: np.ndarray, station: float, centre: float, class_id: int,
                    config: DeriveConfig) -> list[float]:
    """Centres of the slices a whole thickness apart from ``centre``, within ``reach`` of
    the station, where class ``class_id`` owns ``min_points`` pixels and at least
    ``variant_share`` of the labeled pixels within its own extent (offset and height)."""
    step, half = config.thickness, config.thickness / 2
    found = []
    for k in range(1, int(np.floor(2 * config.reach / step)) + 1):
        for at in (centre - k * step, centre + k * step):
            if abs(at - station) > config.reach + 1e-9:
                continue
            inside = (np.abs(sth[:, 0] - at) <= half) & (label > 0)
            pixel = np.floor(sth[inside, 1:] / config.pixel_size).astype(np.int64)
            mine = label[inside] == class_id
            if not mine.any():
                continue
            lo, hi = pixel[mine].min(axis=0), pixel[mine].max(axis=0)
            within = np.all((pixel >= lo) & (pixel <= hi), axis=1)
            keys = (pixel[within, 0] << 32) + pixel[within, 1]
            owned = _owned_pixels(keys, label[inside][within])
            if owned[class_id] >= config.min_points and owned[class_id] >= config.variant_share * owned.sum():
                found.append(float(at))
    return sorted(found, key=lambda at: abs(at - centre))


def similarity(a: Template, b: Template, sigma: float = 1.0, shift: int = 2) -> float:
    """Normalized correlation of two templates' blurred outlines (as matching sees them),
    each placed at its anchor in one frame, at the best of the shifts up to ``shift``
    pixels: two looks of one element from slices side by side."""
    px = a.pixel_size
    (at, ah), (bt, bh) = a.anchor, b.anchor
    t0, h0 = min(at, bt), max(ah, bh)
    place = [(int(round((ah - h0) / -px)), int(round((at - t0) / px))) for ah, at in ((ah, at), (bh, bt))]
    shape = (max(r + im.shape[0] for (r, _), im in zip(place, (a.image, b.image))) + 2 * shift,
             max(c + im.shape[1] for (_, c), im in zip(place, (a.image, b.image))) + 2 * shift)
    canvases = []
    for (r, c), image in zip(place, (a.image, b.image)):
        canvas = np.zeros(shape, np.float32)
        canvas[shift + r : shift + r + image.shape[0], shift + c : shift + c + image.shape[1]] = blur(image, sigma)
        canvases.append(canvas)
    moving = canvases[1][shift : shape[0] - shift, shift : shape[1] - shift]
    scores = cv2.matchTemplate(canvases[0], moving, cv2.TM_CCOEFF_NORMED)
    return float(np.nan_to_num(scores).max())
#: a class that stands across the axis is cut from the slice nearest the station where it
#: owns at least this share of its most pixels in any slice within reach
_WHOLE = 0.95
#: an element's depth along the axis is measured from at least this many of its points;
#: fewer (a wall seen by a few stray points) give none
_DEPTH_POINTS = 20


def _owned_pixels(pixel: np.ndarray, label: np.ndarray) -> np.ndarray:
    """(256,) count of section pixels per class id where that class has the most points.

    pixel : (N,) int64 pixel keys of the points; label : (N,) uint8 class ids
    """
    # one int64 key per (pixel, class): np.unique on a 1-D array, not on rows, which is
    # many times slower
    keys, counts = np.unique(np.asarray(pixel, dtype=np.int64) * 256 + label, return_counts=True)
    pixels, classes = keys // 256, keys % 256
    order = np.lexsort((-counts, pixels))  # per pixel, the most points first
    pixels, classes = pixels[order], classes[order]
    first = np.ones(len(pixels), dtype=bool)
    first[1:] = pixels[1:] != pixels[:-1]
    return np.bincount(classes[first], minlength=256)[:256]


def _element_templates(sth: np.ndarray, label: np.ndarray, class_id: int, name: str,
                       config: DeriveConfig, extent: np.ndarray | None = None) -> list[Template]:
    """The templates of class ``class_id`` in one slice: one per element, named
    ``<name>[_<part>]``, anchored at their window's (offset, height), metres.

    sth : (N, 3) station, offset, height of the slice's points; label : (N,) class ids
    extent : (M, 2) offset, height of the class's points over a longer stretch, or None:
        parts of the slice joined there are one element (the two side faces of a pier
        that a slice through its middle shows apart, joined by its front face)
    """
    px = config.pixel_size
    t, h = sth[:, 1], sth[:, 2]
    standing = name in config.variant_classes
    members = label == class_id
    t0 = np.floor(t[members].min() / px) * px
    h0 = np.ceil(h[members].max() / px) * px
    shape = (int(np.ceil((h0 - h[members].min()) / px)) + 1, int(np.ceil((t[members].max() - t0) / px)) + 1)
    mine = point_counts(t[members], h[members], px, t0, h0, shape)
    others = point_counts(t[(label > 0) & ~members], h[(label > 0) & ~members], px, t0, h0, shape)
    # a pixel is the element's where its points are the most: the row a pier head
    # shares with the girder soffit above it is the girder's
    own = (mine > 0) & (mine >= others)
    closed = ndimage.binary_closing(np.pad(own, config.close), np.ones((3, 3)), iterations=config.close)
    filled = ndimage.binary_fill_holes(closed)[config.close : -config.close or None, config.close : -config.close or None]
    filled &= mine >= others
    parts, count = ndimage.label(ndimage.binary_dilation(filled, iterations=2))
    joined = None
    if extent is not None:
        wide = point_counts(extent[:, 0], extent[:, 1], px, t0, h0, shape) > 0
        wide = ndimage.binary_closing(np.pad(wide | filled, config.close), np.ones((3, 3)), iterations=config.close)
        joined = ndimage.label(ndimage.binary_fill_holes(wide)[config.close : -config.close or None,
                                                              config.close : -config.close or None])[0]
    groups = element_groups(parts, count, filled, t0, px, joined)
    templates = []
    for number, group in enumerate(groups, start=1):
        rows, cols = np.nonzero(group)
        # the context reaches ``context`` metres around the element, but not beyond
        # the slice's points (a template wider than every section matches nowhere)
        margin = int(round(config.context / px))
        c_lo = max(cols.min() - margin, int(np.floor((t.min() - t0) / px)))
        c_hi = min(cols.max() + margin, int(np.floor((t.max() - t0) / px)))
        r_lo = max(rows.min() - margin, int(np.floor((h0 - h.max()) / px)))
        # one blank row below the element even where it is the slice's lowest point: an
        # element running out of its window's bottom is matched only where points go on
        # below it (a pier head into its shaft), which a wall standing in the ground,
        # scanned down to the ground line, never has (a wing wall's outer face)
        r_hi = max(min(rows.max() + margin, int(np.floor((h0 - h.min()) / px)) + (config.below if standing else 0)),
                   rows.max() + 1)
        large = not is_small(_in_window(group, r_lo, c_lo, r_hi, c_hi))
        if large:
            # its context below is dropped (:func:`_context_above`): blank rows there would
            # tell matching that nothing lies below the element (the abutment under a back
            # wall, the pier under a deck); the one blank row stays
            r_hi = rows.max() + 1 + (config.below if standing else 0)
        wt0 = t0 + c_lo * px
        wh0 = h0 - r_lo * px
        wshape = (r_hi - r_lo + 1, c_hi - c_lo + 1)
        mask = _in_window(group, r_lo, c_lo, r_hi, c_hi)
        image = occupancy_image(t, h, px, wt0, wh0, wshape)
        if large:
            image = _context_above(image, occupancy_image(t[members], h[members], px, wt0, wh0, wshape), mask)
        suffix = f"_{number}" if len(groups) > 1 else ""
        templates.append(Template(image, mask, name, px, name=f"{name}{suffix}", expected_count=1,
                                  anchor=(float(wt0), float(wh0))))
    return templates


def _in_window(group: np.ndarray, r_lo: int, c_lo: int, r_hi: int, c_hi: int) -> np.ndarray:
    """(r_hi - r_lo + 1, c_hi - c_lo + 1) bool: ``group``'s pixels in that window."""
    out = np.zeros((r_hi - r_lo + 1, c_hi - c_lo + 1), dtype=bool)
    rows, cols = np.nonzero(group)
    out[rows - r_lo, cols - c_lo] = True
    return out


def _context_above(image: np.ndarray, own: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """The template image of a large element: its own points, and of its context only what
    lies above it. Context only where it discriminates: what an element carries, or what
    stands on it (the deck over a pier, the railing on a deck), is there wherever the
    element is; what lies below or beside it (the pier under the deck at a pier station,
    the ground at a pier's foot) differs from one section to the next, and a template that
    keeps it matches only where it was derived.

    image, own : (H, W) uint8 occupancy of all points / of the element's points
    mask : (H, W) bool element pixels
    """
    top = int(np.flatnonzero(mask.any(axis=1))[0])
    kept = own.copy()
    kept[:top] = np.maximum(kept[:top], image[:top])
    return kept


def element_groups(parts: np.ndarray, count: int, filled: np.ndarray, t0: float, px: float,
                   joined: np.ndarray | None = None) -> list[np.ndarray]:
    """The elements of one class in a slice, as (H, W) bool masks over ``filled``.

    parts : (H, W) int labels of the class's connected parts (``count`` of them). When a
    part straddles the axis (offset 0), the class is one element across the bridge (a
    deck whose soffit and girders the scan shows apart, a pier with its cap): all parts
    make one element. Otherwise each part is an element of its own (the railing on each
    side, the bearings of a row). ``joined`` (H, W) int labels the class's connected
    parts over a longer stretch (0 = none): parts of one such label are one element.
    """
    masks = [(parts == k) & filled for k in range(1, count + 1)]
    masks = [m for m in masks if m.any()]
    if joined is not None and len(masks) > 1:
        keys = [int(np.bincount(joined[m]).argmax()) if joined[m].any() else -1 - i for i, m in enumerate(masks)]
        masks = [np.logical_or.reduce([m for m, k in zip(masks, keys) if k == key]) for key in dict.fromkeys(keys)]

    def straddles(mask: np.ndarray) -> bool:
        cols = np.flatnonzero(mask.any(axis=0))
        return t0 + cols[0] * px < 0.0 < t0 + (cols[-1] + 1) * px

    if len(masks) > 1 and any(straddles(m) for m in masks):
        return [np.logical_or.reduce(masks)]
    return masks


def derive_at_stations(
    clouds: list[PointCloud],
    alignment: Alignment,
    stations: list[float],
    config: DeriveConfig = DeriveConfig(),
    skip: frozenset[str] = frozenset(),
) -> list[Template]:
    """Templates of every labeled element at every station of every labeled cloud, each
    named uniquely ``<class>_s<station, 0.1 m>[_<part>]`` (a suffix ``_2``, ``_3`` when two
    clouds label the same station).

    A cloud is used at a station where it holds labeled points of the bridge there. A
    station no cloud labels, and a cloud whose labeled points lie nowhere along the axis,
    raise :class:`ParameterError` naming it.
    """
    frame = axis_frame(alignment)
    for cloud in clouds:
        _check_overlap(cloud, frame)
    skews = [derive_skew(frame.to_sth(cloud.xyz), frame, config) for cloud in clouds]
    templates: list[Template] = []
    taken: set[str] = set()
    for station in stations:
        found, reasons = [], []
        for cloud, skew in zip(clouds, skews):
            try:
                found.extend(derive_templates(cloud, alignment, station, config, skip, skew))
            except ParameterError as error:
                reasons.append(str(error))
        if not found:
            raise ParameterError(reasons[0] if len(clouds) == 1 else
                                 f"template derive: no labeled cloud labels the bridge at station {station} m ({reasons[0]})")
        for template in found:
            base = f"{template.class_name}_s{station:.1f}"
            part = template.name[len(template.class_name):]
            name = f"{base}{part}"
            unique, k = name, 2
            while unique in taken:
                unique, k = f"{name}_{k}", k + 1
            taken.add(unique)
            templates.append(replace(template, name=unique))
    return templates


def _check_overlap(cloud: PointCloud, frame) -> None:
    """A labeled cloud whose labeled points lie beyond both ends of the axis, or far from
    it, was labeled on another bridge or in another frame."""
    if cloud.label is None or not (cloud.label > 0).any():
        raise ParameterError(f"{cloud.source}: the cloud has no labels; derive templates from a labeled cloud")
    labeled = cloud.xyz[cloud.label > 0]
    sth = frame.to_sth(labeled[:: max(len(labeled) // 20000, 1)])
    along = (sth[:, 0] >= -frame.length * 0.05) & (sth[:, 0] <= frame.length * 1.05)
    near = np.abs(sth[:, 1]) <= max(50.0, 0.5 * frame.length)
    if not (along & near).any():
        raise ParameterError(
            f"template derive: the labeled points of {cloud.source} do not overlap the bridge axis "
            f"(0-{frame.length:.1f} m); label the scan the axis was found on, in the same frame"
        )
