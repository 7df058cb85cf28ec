"""The segment stage end to end on objects: axis -> sections -> images -> template
matching -> point labels (with the sub-pixel refinements of :mod:`bridgetwin.segment.refine`)
-> instances. File access lives in the CLI."""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace

import numpy as np

from bridgetwin.axis.estimate import AxisConfig, check_axis_overlap, estimate_axis
from bridgetwin.axis.frame import AxisFrame, axis_frame
from bridgetwin.core.classes import class_id
from bridgetwin.core.errors import TemplateError
from bridgetwin.core.types import Alignment, PointCloud, Template
from bridgetwin.segment.config import SegmentConfig
from bridgetwin.segment.deck import bearers, uncarried, unsupported
from bridgetwin.segment.instances import InstanceInfo, number_instances
from bridgetwin.segment.label import claim_image, mapping_image
from bridgetwin.segment.match import (
    Match, fits_somewhere, is_small, match_section, prepare_section, section_pad, sided_templates, variants,
)
from bridgetwin.segment.refine import (
    PixelPoints, drop_ground, grow_labels, nearest_core, split_depth, split_feet, split_lines,
)
from bridgetwin.segment.sections import Slicing, auto_thickness, cross_sections, longitudinal_sections


@dataclass(frozen=True, eq=False)
class SegmentationResult:
    """Everything the segment stage produces.

    cloud : the input points with ``label`` (class id), ``instance`` and the class table
    alignment : the axis used (estimated or given)
    sth : (N, 3) float64 station, offset, height of every point, metres
    slicings : view -> :class:`Slicing` ("cross", and "longitudinal" when used)
    matches : every match with score >= t2, in section order
    kept : (len(matches),) bool, whether the match labels points (accepted, or uncertain
        and accepted by a decision or the ``uncertain`` policy)
    labels : view -> (K, H, W) uint8 winning class per pixel (for the mapping images)
    score : (N,) float32 winning score of each point's label (-1 = unlabeled)
    instances : the instances found
    templates : the templates used, in matching order
    operations : number of (section, template) matchings run
    timings : step -> seconds
    """

    cloud: PointCloud
    alignment: Alignment
    sth: np.ndarray
    slicings: dict[str, Slicing]
    matches: tuple[Match, ...]
    kept: np.ndarray
    labels: dict[str, np.ndarray]
    score: np.ndarray
    instances: list[InstanceInfo]
    templates: tuple[Template, ...]
    operations: int
    timings: dict[str, float] = field(default_factory=dict)

    def mapping_image(self, view: str, section: int) -> np.ndarray:
        """(H, W, 3) uint8 BGR mapping image of one section (matched pixels in red)."""
        return mapping_image(self.slicings[view].stack[section], self.labels[view][section])

    def uncertain(self) -> list[Match]:
        """The matches with t2 <= score <= t1."""
        return [m for m in self.matches if m.status == "uncertain"]


def _class_table(cloud: PointCloud, templates: list[Template]) -> dict[int, str]:
    classes = dict(cloud.classes)
    for template in templates:
        _, classes = class_id(classes, template.class_name)
    return classes


def deck_extent(sth: np.ndarray, config: SegmentConfig,
                axis_range: tuple[float, float] | None = None) -> tuple[float, float] | None:
    """(s_min, s_max) stations, metres, where the deck exists: the 0.1-99.9 % station
    quantiles of the points within ``deck_band`` of the axis (the axis runs on the deck
    top), widened to ``axis_range`` (the stations the axis itself spans: an estimated axis
    follows the deck top, so a deck scanned only in pieces still counts whole). None when
    neither is known (matching is then not restricted).

    >>> import numpy as np
    >>> sth = np.column_stack([np.linspace(0.0, 50.0, 1001), np.zeros(1001), np.zeros(1001)])
    >>> [round(s, 2) for s in deck_extent(sth, SegmentConfig())]
    [0.05, 49.95]
    """
    half_t, half_h = config.deck_band
    band = (np.abs(sth[:, 1]) <= half_t) & (np.abs(sth[:, 2]) <= half_h)
    if band.sum() < 10:
        return axis_range
    lo, hi = (float(v) for v in np.quantile(sth[band, 0], [0.001, 0.999]))
    if axis_range is not None:
        lo, hi = min(lo, axis_range[0]), max(hi, axis_range[1])
    return lo, hi


def _in_extent(slicing: Slicing, extent: tuple[float, float] | None, config: SegmentConfig) -> np.ndarray:
    """(K,) bool: cross-sections reaching within ``extent_margin`` of the deck extent."""
    keep = np.ones(len(slicing.stack), dtype=bool)
    if extent is None or config.extent_margin is None or slicing.view != "cross":
        return keep
    half = 0.5 * slicing.thickness
    lo, hi = extent[0] - config.extent_margin, extent[1] + config.extent_margin
    return (slicing.centres + half >= lo) & (slicing.centres - half <= hi)


def longitudinal_offsets(templates: list[Template], config: SegmentConfig) -> tuple[float, ...]:
    """Offsets t (metres) of the longitudinal sections: the configured ones; else the slab
    offset of every longitudinal template and, with ``mirror``, its mirror across the axis
    (the bearings right of the axis); else the axis itself.

    >>> longitudinal_offsets([], SegmentConfig())  # no longitudinal template: the axis itself
    (0.0,)
    >>> longitudinal_offsets([], SegmentConfig(longitudinal_offsets=(-3.0, 3.0)))
    (-3.0, 3.0)
    """
    if config.longitudinal_offsets:
        return tuple(config.longitudinal_offsets)
    offsets = {round(t.offset, 3) for t in templates if t.offset is not None}
    if config.mirror:
        offsets |= {-o for o in offsets}
    return tuple(sorted(offsets)) or (0.0,)


def _match_view(
    slicing: Slicing, templates: list[Template], config: SegmentConfig,
    extent: tuple[float, float] | None = None, deck: tuple[float, float] | None = None,
) -> tuple[list[Match], int]:
    """Every match of ``templates`` in the occupied sections of ``slicing`` within
    ``extent``, those of a deck class (``config.deck_classes``) within ``deck`` (the
    structure goes on beyond the deck: wing walls, approach slabs); and the count of
    (section, template variant) pairs tried."""
    groups = [(t, sided_templates(t) if config.mirror else [t]) for t in templates]
    prepared = [
        [replace(v, sided=len(sides) > 1) for v in variants(side, config.pixel_size, config)]
        for _, sides in groups for side in sides
    ]
    owners = [t for t, sides in groups for _ in sides]
    shape = slicing.shape
    for template, template_variants in zip(owners, prepared):
        if not fits_somewhere(template_variants, shape):
            h, w = template_variants[0].image.shape
            raise TemplateError(
                f"template {template.name}: {h}x{w} px is larger than every {slicing.view} section "
                f"({shape[0]}x{shape[1]} px); crop it or check its pixel_size"
            )
    pad = section_pad(prepared)
    matches: list[Match] = []
    operations = 0
    occupied = slicing.stack.reshape(len(slicing.stack), -1).any(axis=1) & _in_extent(slicing, extent, config)
    on_deck = _in_extent(slicing, deck, config)
    of_deck = [t.class_name in config.deck_classes for t in owners]
    for k in range(len(slicing.stack)):
        if not occupied[k]:
            continue
        section = prepare_section(slicing.stack[k], pad, config.blur_pixels, config.pixels(config.support_reach))
        for template_variants, deck_class in zip(prepared, of_deck):
            if deck_class and not on_deck[k]:
                continue
            operations += 1
            matches.extend(match_section(section, slicing.images[k], k, template_variants, config))
    return matches, operations


def _decide(matches: list[Match], decisions: dict[str, bool], config: SegmentConfig) -> np.ndarray:
    default = config.uncertain != "reject"
    return np.array(
        [m.status == "accepted" or decisions.get(m.key, default) for m in matches], dtype=bool
    )


#: a lent small element scores this share of its own score, minus 1: in [-1, -0.75], below
#: every lent larger element ([t2 - 1, 0]) even with the tie margin added
_SMALL_LENT = 0.25


def _matched_near(match: Match, matches: list[Match]) -> bool:
    """Whether ``matches`` hold one of ``match``'s template within half its window of it."""
    h, w = match.shape
    return any(
        m.template == match.template and abs(m.row - match.row) <= h // 2 and abs(m.col - match.col) <= w // 2
        for m in matches
    )


def _spread(by_section: dict[int, list[Match]], count: int, reach: int,
            small: bool = False) -> dict[int, list[Match]]:
    """Lend each section's matches to the ``reach`` sections on either side that hold no
    match of that template (an element seen only in some slices: a round pier is a pair of
    lines only in its middle slice; an abutment wall cut by two slices), one below every
    match of their own (score - 1); with ``small``, small elements too, to sections without
    a match of their template near them, below every lent larger element (:data:`_SMALL_LENT`)."""
    if reach <= 0:
        return by_section
    out = {k: list(v) for k, v in by_section.items()}
    for k, section_matches in by_section.items():
        for step in range(1, reach + 1):
            for near in (k - step, k + step):
                if not 0 <= near < count:
                    continue
                theirs = by_section.get(near, [])
                own = {m.template for m in theirs}
                lent = [
                    replace(m, score=m.score - 1.0) for m in section_matches
                    if m.template not in own and not is_small(m.mask)
                ] + [  # below every lent larger element too: a drain pipe lent over an abutment end
                    replace(m, score=_SMALL_LENT * m.score - 1.0) for m in section_matches
                    if small and is_small(m.mask) and not _matched_near(m, theirs)
                ]
                out.setdefault(near, []).extend(lent)
    return out


def _split_lines(slicing: Slicing, by_section: dict[int, list[Match]], class_ids: dict[str, int],
                 config: SegmentConfig, flat: np.ndarray, uh: np.ndarray, label: np.ndarray,
                 depth: np.ndarray | None = None) -> None:
    """Sub-pixel split of the pixels a small element shares with a line of its section
    (:func:`bridgetwin.segment.refine.split_lines`) and of those between it and the surface
    it stands on (:func:`bridgetwin.segment.refine.split_feet`), for every small element's
    own match."""
    points = None
    for k, section_matches in by_section.items():
        for match in section_matches:
            if match.score < 0 or not is_small(match.mask):
                continue  # lent matches (score - 1) and large elements keep their pixels
            if points is None:
                points = PixelPoints(flat)
            element = class_ids[match.class_name]
            split_lines(label, uh, slicing.stack[k] > 0, match.mask, (match.row, match.col), k,
                        slicing.shape, points, element, config, depth)
            split_feet(label, uh, slicing.stack[k] > 0, match.mask, (match.row, match.col), k,
                       slicing.shape, points, element, config, depth)


def _label_view(
    slicing: Slicing, matches: list[Match], kept: np.ndarray, class_ids: dict[str, int],
    config: SegmentConfig, point_label: np.ndarray, point_score: np.ndarray, uh: np.ndarray,
    depth: np.ndarray | None = None, sth: np.ndarray | None = None,
) -> np.ndarray:
    """Label the points of one view in place (higher score wins); returns the label stack.
    uh : (N, 2) float64 image coordinates of the points (offset or station, height), metres;
    depth : (N,) float64 coordinate across the slabs (station or offset), metres;
    sth : (N, 3) float64 station, offset, height of the points (for 3D neighbours)."""
    stack = np.zeros(slicing.stack.shape, dtype=np.uint8)
    scores = np.full(slicing.stack.shape, -1.0, dtype=np.float32)
    by_section: dict[int, list[Match]] = {}
    for match, keep in zip(matches, kept):
        if keep and match.view == slicing.view:
            by_section.setdefault(match.section, []).append(match)
    by_section = _spread(by_section, len(slicing.stack), int(round(config.spread / slicing.thickness)),
                         config.spread_small)
    rings = np.zeros(slicing.stack.shape, dtype=bool)
    large = np.zeros(slicing.stack.shape, dtype=bool)  # pixels won by a larger element (own match or lent)
    for k, section_matches in by_section.items():
        stack[k], scores[k], owner = claim_image(
            slicing.shape, section_matches, class_ids, config.pixels(config.mask_dilation), slicing.stack[k],
            config.tie_margin, rings[k],
        )
        wide = np.array([not is_small(m.mask) for m in section_matches] + [False])
        large[k] = wide[owner]  # (owner -1 = none: the appended False)
    flat = slicing.flat_index()
    inside = flat >= 0
    label = np.zeros(len(flat), dtype=np.uint8)
    score = np.full(len(flat), -1.0, dtype=np.float32)
    label[inside] = stack.ravel()[flat[inside]]
    score[inside] = scores.ravel()[flat[inside]]
    if config.ring_reach is not None and sth is not None:
        ring = np.zeros(len(flat), dtype=bool)
        ring[inside] = rings.ravel()[flat[inside]]
        nearest_core(sth, label, ring, config.ring_reach)
    if config.depth_tolerance is not None and depth is not None and slicing.view == "cross":  # contiguous slabs
        own = np.zeros(len(flat), dtype=bool)  # won by a larger element's own match
        own[inside] = large.ravel()[flat[inside]] & (score[inside] >= 0)
        for side in (1, -1):  # the larger element the next or the previous slice holds in the same pixel
            beyond = np.zeros(len(flat), dtype=np.uint8)
            there = inside & (slicing.section + side >= 0) & (slicing.section + side < len(stack))
            there[there] = large.ravel()[flat[there] + side * stack[0].size]
            beyond[there] = stack.ravel()[flat[there] + side * stack[0].size]
            split_depth(label, uh, depth, slicing.section, own, beyond, side, config)
    if config.line_tolerance is not None:
        _split_lines(slicing, by_section, class_ids, config, flat, uh, label, depth)
    better = (label > 0) & (score > point_score)
    point_label[better] = label[better]
    point_score[better] = score[better]
    return stack


def small_classes(templates: list[Template], class_ids: dict[str, int]) -> np.ndarray:
    """(256,) bool over class ids: the classes all of whose templates are small elements
    in context (:func:`bridgetwin.segment.match.is_small`), such as bearings.

    >>> small = small_classes([], {"pier": 3})
    >>> small.shape, bool(small.any())
    ((256,), False)
    """
    small = np.zeros(256, dtype=bool)
    for name, key in class_ids.items():
        own = [t for t in templates if t.class_name == name]
        small[key] = bool(own) and all(is_small(t.mask) for t in own)
    return small


def merge_view(label: np.ndarray, score: np.ndarray, view_label: np.ndarray, view_score: np.ndarray,
               small: np.ndarray) -> None:
    """Merge one view's point labels into ``label``/``score`` in place. A small element's
    own match (score >= 0, not lent) wins over a larger element's label from another view:
    a bearing seen side-on in an elevation is a more specific match than the girder mask
    around it in the cross-section; otherwise the higher score wins.

    >>> import numpy as np
    >>> label, score = np.array([1, 1, 0], np.uint8), np.array([0.8, 0.6, -1.0])
    >>> merge_view(label, score, np.array([2, 2, 2], np.uint8), np.array([0.7, 0.7, 0.5]), np.zeros(256, bool))
    >>> label.tolist(), score.tolist()
    ([1, 2, 2], [0.8, 0.7, 0.5])
    """
    new = view_label > 0
    rank_new = small[view_label] & (view_score >= 0)
    rank_old = small[label] & (score >= 0)
    wins = new & ((rank_new & ~rank_old) | ((rank_new == rank_old) & (view_score > score)))
    label[wins] = view_label[wins]
    score[wins] = view_score[wins]


def anchored_in(template: Template, frame: AxisFrame) -> Template:
    """``template`` with its anchor in the frame of the axis used: a cross-section template
    derived from a scan knows where its anchor lies in the project CRS, so the axis it was
    derived with (an estimate) and the one segmenting (a design axis, at another height or
    a little aside) may differ.

    >>> import numpy as np
    >>> from bridgetwin.axis.frame import axis_frame
    >>> frame = axis_frame(Alignment(np.array([[0.0, 0.0, 10.0], [50.0, 0.0, 10.0]])))
    >>> box = np.ones((4, 4), bool)
    >>> derived = Template(box.astype(np.uint8) * 255, box, "pier", 0.1, anchor_xyz=(20.0, -1.0, 8.0))
    >>> [round(v, 3) for v in anchored_in(derived, frame).anchor]  # (t, h): right of the axis, under it
    [1.0, -2.0]
    """
    if template.anchor_xyz is None or template.view != "cross":
        return template
    _, t, h = frame.to_sth(np.array([template.anchor_xyz]))[0]
    return replace(template, anchor=(float(t), float(h)))


def check_template_size(template: Template, config: SegmentConfig) -> None:
    """Refuse a template that, at the section pixel size, would be larger than
    ``config.max_template_pixels``, before it is rescaled.

    >>> import numpy as np
    >>> box = np.ones((40, 40), bool)
    >>> pier = Template(box.astype(np.uint8) * 255, box, "pier", 0.1, name="pier")
    >>> check_template_size(pier, SegmentConfig())
    >>> check_template_size(pier, SegmentConfig(max_template_pixels=1000))
    Traceback (most recent call last):
    ...
    bridgetwin.core.errors.TemplateError: template pier: 40 x 40 px is more than max_template_pixels (1,000); ...
    """
    h, w = template.image.shape
    scale = template.pixel_size / config.pixel_size
    scaled = float(h) * float(w) * scale * scale
    if scaled > config.max_template_pixels:
        at = "" if scale == 1 else f", {scaled:,.0f} px at the section pixel size {config.pixel_size:g} m,"
        raise TemplateError(
            f"template {template.name}: {h} x {w} px{at} is more than max_template_pixels "
            f"({config.max_template_pixels:,}); cut a smaller window around the element, or raise pixel_size"
        )


def segment_cloud(
    cloud: PointCloud,
    templates: list[Template],
    alignment: Alignment | None = None,
    config: SegmentConfig = SegmentConfig(),
    decisions: dict[str, bool] | None = None,
    axis_config: AxisConfig = AxisConfig(),
) -> SegmentationResult:
    """Segment ``cloud`` with ``templates``.

    alignment : the bridge axis; None = estimate it from the cloud
    decisions : match key -> accepted?, for uncertain matches a person has reviewed; the
        others follow ``config.uncertain`` ("ask" keeps them, pending review)
    Points not matched stay unlabeled (class 0); the cloud's own labels are replaced.

    >>> from bridgetwin.synth.run import synthesize  # doctest: +SKIP
    >>> made = synthesize("demo")  # doctest: +SKIP
    >>> result = segment_cloud(made.cloud, made.templates, made.bridge.alignment)  # doctest: +SKIP
    >>> sorted(set(result.cloud.classes.values()))[:3]  # doctest: +SKIP
    ['abutment', 'bearing', 'box_girder']
    """
    cloud.require_points("segmentation")
    if not templates:
        raise TemplateError("segment: no templates given; cut some with `bridgetwin template cut`")
    for template in templates:
        check_template_size(template, config)
    timings: dict[str, float] = {}
    clock = time.perf_counter()

    def lap(name: str) -> None:
        nonlocal clock
        now = time.perf_counter()
        timings[name] = now - clock
        clock = now

    if alignment is None:  # rounded as in axis.csv, so a re-run from that file is identical
        alignment = Alignment(np.round(estimate_axis(cloud, axis_config).points, 4))
    else:
        check_axis_overlap(alignment, cloud.xyz, cloud.source)
    frame = axis_frame(alignment)
    sth = frame.to_sth(cloud.xyz)
    templates = [anchored_in(template, frame) for template in templates]
    lap("axis")

    slicings: dict[str, Slicing] = {}
    cross = [t for t in templates if t.view == "cross"]
    longitudinal = [t for t in templates if t.view == "longitudinal"]
    if cross:
        slicings["cross"] = cross_sections(sth, auto_thickness(frame, config), config)
    if longitudinal:
        span = (float(frame.stations[0]), float(frame.stations[-1]))
        slicings["longitudinal"] = longitudinal_sections(
            sth, longitudinal_offsets(longitudinal, config), config, span
        )
    lap("sections")

    matches: list[Match] = []
    operations = 0
    extent = deck_extent(sth, config, (float(frame.stations[0]), float(frame.stations[-1])))
    deck = deck_extent(sth, config)
    for view, view_templates in (("cross", cross), ("longitudinal", longitudinal)):
        if view_templates:
            found, count = _match_view(slicings[view], view_templates, config, extent, deck)
            matches.extend(found)
            operations += count
    lap("matching")

    classes = _class_table(cloud, templates)
    class_ids = {name: key for key, name in classes.items()}
    decisions = decisions or {}
    kept = _decide(matches, decisions, config)
    # a deck layer without the deck under it is dropped, unless a person accepted it
    reviewed = np.array([m.key in decisions for m in matches], dtype=bool)
    kept &= ~(unsupported(matches, kept, bearers(templates, config)) & ~reviewed)
    kept &= ~(uncarried(matches, kept, {t.name: t.class_name for t in templates}, config) & ~reviewed)
    point_label = np.zeros(len(cloud), dtype=np.uint8)
    point_score = np.full(len(cloud), -1.0, dtype=np.float32)
    small = small_classes(templates, class_ids)
    labels = {}
    for view, slicing in slicings.items():
        view_label = np.zeros(len(cloud), dtype=np.uint8)
        view_score = np.full(len(cloud), -1.0, dtype=np.float32)
        # an elevation mask is an element's side face: grown, it would only reach into the
        # faces around it (a pier head, a girder web) that the cross-sections label
        view_config = config if view == "cross" else replace(config, mask_dilation=0.0)
        labels[view] = _label_view(
            slicing, matches, kept, class_ids, view_config, view_label, view_score,
            sth[:, 1:] if view == "cross" else sth[:, [0, 2]], sth[:, 0] if view == "cross" else sth[:, 1], sth,
        )
        merge_view(point_label, point_score, view_label, view_score, small)
    lap("labeling")

    ground = drop_ground(sth, point_label, classes, config)
    point_label[ground] = 0
    point_score[ground] = -1.0
    grown = grow_labels(sth, point_label, config)
    point_score[grown != point_label] = -1.0
    point_label = grown
    lap("refinement")

    instance, infos = number_instances(sth, point_label, classes, config, small)
    lap("instances")
    labeled = cloud.with_labels(point_label, instance, classes)
    return SegmentationResult(
        labeled, alignment, sth, slicings, tuple(matches), kept, labels, point_score, infos,
        tuple(templates), operations, timings,
    )
