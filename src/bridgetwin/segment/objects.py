"""The segment stage end to end on objects: axis -> sections -> images -> template
matching -> point labels (with the sub-pixel refinements of :mod:`bridgetwin.segment.refine`)
-> instances. File access lives in the CLI."""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace
from functools import partial

import numpy as np

from bridgetwin.axis.estimate import AxisConfig, check_axis_overlap, estimate_axis
from bridgetwin.axis.frame import AxisFrame, axis_frame
from bridgetwin.core.classes import UNLABELED, class_id
from bridgetwin.core.errors import TemplateError
from bridgetwin.core.types import Alignment, PointCloud, Template
from bridgetwin.segment.config import SegmentConfig
from bridgetwin.segment.deck import (
    at_the_ends, away_from_ends, bearers, behind_the_end_run, beside_the_elevation, deeper_than_the_wall,
    past_the_accepted, uncarried, unsupported,
)
from bridgetwin.segment.instances import InstanceInfo, number_instances
from bridgetwin.segment.label import PointClaims, class_depths, label_view, mapping_image, merge_view
from bridgetwin.segment.match import (
    Match, PreparedSection, fits_somewhere, is_small, match_section, prepare_section, section_pad,
    sided_templates, track_drift, variants,
)
from bridgetwin.segment.refine import drop_ground, ground_points, grow_labels, off_the_ground, span_ends, terrain_of
from bridgetwin.segment.sections import (
    NO_SKEW, SectionSkew, Slicing, auto_thickness, cross_sections, estimate_skew, longitudinal_sections,
)


@dataclass(frozen=True, eq=False)
class SegmentationResult:
    """Everything the segment stage produces.

    cloud : the input points with ``label`` (class id), ``instance`` and the class table
    alignment : the axis used (estimated or given)
    sth : (N, 3) float64 station, offset, height of every point, metres; the station is
        where the point's cross-section meets the axis (``skew``)
    slicings : view -> :class:`Slicing` ("cross", and "longitudinal" when used)
    matches : every match with score >= t2, in section order
    kept : (len(matches),) bool, whether the match labels points (accepted, or uncertain
        and accepted by a decision or the ``uncertain`` policy)
    labels : view -> (K, H, W) uint8 winning class per pixel (for the mapping images)
    score : (N,) float32 score of the match whose claim labeled each point (lent or not;
        -1 = no claim: unlabeled, or labeled by growing)
    source : (N,) int8 where that claim's match was found, index into
        :data:`bridgetwin.segment.label.SOURCES` (-1 = no claim)
    instances : the instances found
    templates : the templates used, in matching order
    operations : number of (section, template) matchings run
    timings : step -> seconds
    skew : the angle of the cross-sections at the bridge's ends
    """

    cloud: PointCloud
    alignment: Alignment
    sth: np.ndarray
    slicings: dict[str, Slicing]
    matches: tuple[Match, ...]
    kept: np.ndarray
    labels: dict[str, np.ndarray]
    score: np.ndarray
    source: np.ndarray
    instances: list[InstanceInfo]
    templates: tuple[Template, ...]
    operations: int
    timings: dict[str, float] = field(default_factory=dict)
    skew: SectionSkew = NO_SKEW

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


def _along_reach(slicings: dict[str, Slicing], labels: dict[str, np.ndarray], class_ids: dict[str, int],
                 config: SegmentConfig):
    """The test growing keeps a class running along the axis (``match.along_classes``)
    to (:func:`~bridgetwin.segment.refine.grow_labels`): (points, class ids) -> bool, true
    where the class is no such class, or where the point's cross-section pixel, or one
    next to it in its section or the neighbouring ones, that class's matches won (and for
    a point in no section image). None without cross-sections or such classes."""
    along = np.zeros(256, dtype=bool)
    along[[class_ids[name] for name in config.match.along_classes if name in class_ids]] = True
    if "cross" not in slicings or not along.any():
        return None
    slicing, won = slicings["cross"], labels["cross"]
    flat = slicing.flat_index()
    last = np.array(won.shape) - 1

    def allowed(points: np.ndarray, classes: np.ndarray) -> np.ndarray:
        out = ~along[classes] | (flat[points] < 0)
        ask = np.flatnonzero(~out)
        k, rest = np.divmod(flat[points[ask]], won.shape[1] * won.shape[2])
        r, c = np.divmod(rest, won.shape[2])
        for dk in (-1, 0, 1):
            for dr in (-1, 0, 1):
                for dc in (-1, 0, 1):
                    out[ask] |= won[np.clip(k + dk, 0, last[0]), np.clip(r + dr, 0, last[1]),
                                    np.clip(c + dc, 0, last[2])] == classes[ask]
        return out

    return allowed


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
    half_t, half_h = config.section.deck_band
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
    if extent is None or config.section.extent_margin is None or slicing.view != "cross":
        return keep
    half = 0.5 * slicing.thickness
    lo, hi = extent[0] - config.section.extent_margin, extent[1] + config.section.extent_margin
    return (slicing.centres + half >= lo) & (slicing.centres - half <= hi)


def longitudinal_offsets(templates: list[Template], config: SegmentConfig) -> tuple[float, ...]:
    """Offsets t (metres) of the longitudinal sections: the configured ones; else the slab
    offset of every longitudinal template and, with ``mirror``, its mirror across the axis
    (the bearings right of the axis); else the axis itself.

    >>> longitudinal_offsets([], SegmentConfig())  # no longitudinal template: the axis itself
    (0.0,)
    >>> from bridgetwin.segment.config import SectionConfig
    >>> longitudinal_offsets([], SegmentConfig(section=SectionConfig(longitudinal_offsets=(-3.0, 3.0))))
    (-3.0, 3.0)
    """
    if config.section.longitudinal_offsets:
        return tuple(config.section.longitudinal_offsets)
    offsets = {round(t.offset, 3) for t in templates if t.offset is not None}
    if config.match.mirror:
        offsets |= {-o for o in offsets}
    return tuple(sorted(offsets)) or (0.0,)


def _mirror_taken(template: Template, templates: list[Template], config: SegmentConfig) -> bool:
    """Whether another cross-section template of ``template``'s class is anchored where
    its mirror across the axis would be looked for (within ``offset_reach``): the two
    columns of a bent, cut at one station, each keep to their own side; else both went
    for the column that scored best and left the other unlabeled."""
    reach = config.match.offset_reach
    if template.anchor is None or reach is None or template.view != "cross":
        return False
    mirror = -(template.anchor[0] + template.image.shape[1] * template.pixel_size)
    return any(other is not template and other.class_name == template.class_name and other.view == "cross"
               and other.anchor is not None and abs(other.anchor[0] - mirror) <= reach for other in templates)


def _match_view(
    slicing: Slicing, templates: list[Template], config: SegmentConfig,
    extent: tuple[float, float] | None = None, deck: tuple[float, float] | None = None,
) -> tuple[list[Match], int]:
    """Every match of ``templates`` in the occupied sections of ``slicing`` within
    ``extent``, those of a deck class (``config.match.deck_classes``) within ``deck`` (the
    structure goes on beyond the deck: wing walls, approach slabs); and the count of
    (section, template variant) pairs tried."""
    groups = [(t, sided_templates(t) if config.match.mirror else [t]) for t in templates]
    sided = [len(sides) > 1 or _mirror_taken(template, templates, config) for template, sides in groups]
    prepared = [
        [replace(v, sided=one_side) for v in variants(side, config.section.pixel_size, config)]
        for (_, sides), one_side in zip(groups, sided) for side in sides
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
    operations = 0
    occupied = slicing.stack.reshape(len(slicing.stack), -1).any(axis=1) & _in_extent(slicing, extent, config)
    on_deck = _in_extent(slicing, deck, config)
    of_deck = [t.class_name in config.match.deck_classes for t in owners]
    reach = config.pixels(config.match.support_reach)

    def prepare(k: int, close: bool) -> PreparedSection:
        return prepare_section(slicing.stack[k], pad, config.blur_pixels, reach, close)

    found: list[dict[int, list[Match]]] = [{} for _ in prepared]
    for k in range(len(slicing.stack)):
        if not occupied[k]:
            continue
        sections = {close: prepare(k, close) for close in {v[0].closed for v in prepared}}
        for group, (template_variants, deck_class) in enumerate(zip(prepared, of_deck)):
            if deck_class and not on_deck[k]:
                continue
            operations += 1
            section = sections[template_variants[0].closed]
            in_section = match_section(section, slicing.images[k], k, template_variants, config)
            if in_section:
                found[group][k] = in_section
    if config.match.track and slicing.view == "cross":
        for group, (template_variants, deck_class) in enumerate(zip(prepared, of_deck)):
            searchable = occupied & on_deck if deck_class else occupied
            operations += track_drift(template_variants, found[group], slicing, searchable,
                                      partial(prepare, close=template_variants[0].closed), config)
    matches = [m for group in found for k in sorted(group) for m in group[k]]
    matches.sort(key=lambda m: m.section)
    return matches, operations


def _decide(matches: list[Match], decisions: dict[str, bool], config: SegmentConfig) -> np.ndarray:
    default = config.match.uncertain != "reject"
    return np.array(
        [m.status == "accepted" or decisions.get(m.key, default) for m in matches], dtype=bool
    )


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
    ``config.section.max_template_pixels``, before it is rescaled.

    >>> import numpy as np
    >>> box = np.ones((40, 40), bool)
    >>> pier = Template(box.astype(np.uint8) * 255, box, "pier", 0.1, name="pier")
    >>> check_template_size(pier, SegmentConfig())
    >>> from bridgetwin.segment.config import SectionConfig
    >>> check_template_size(pier, SegmentConfig(section=SectionConfig(max_template_pixels=1000)))
    Traceback (most recent call last):
    ...
    bridgetwin.core.errors.TemplateError: template pier: 40 x 40 px is more than max_template_pixels (1,000); ...
    """
    h, w = template.image.shape
    scale = template.pixel_size / config.section.pixel_size
    scaled = float(h) * float(w) * scale * scale
    if scaled > config.section.max_template_pixels:
        at = "" if scale == 1 else f", {scaled:,.0f} px at the section pixel size {config.section.pixel_size:g} m,"
        raise TemplateError(
            f"template {template.name}: {h} x {w} px{at} is more than max_template_pixels "
            f"({config.section.max_template_pixels:,}); cut a smaller window around the element, or raise pixel_size"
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
        others follow ``config.match.uncertain`` ("ask" keeps them, pending review)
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
    span = (float(frame.stations[0]), float(frame.stations[-1]))
    skew = estimate_skew(sth, span, config)
    sth = skew.shear(sth)
    templates = [anchored_in(template, frame) for template in templates]
    lap("axis")

    slicings: dict[str, Slicing] = {}
    cross = [t for t in templates if t.view == "cross"]
    longitudinal = [t for t in templates if t.view == "longitudinal"]
    if cross:
        slicings["cross"] = cross_sections(sth, auto_thickness(frame, config), config)
    if longitudinal:
        slicings["longitudinal"] = longitudinal_sections(
            sth, longitudinal_offsets(longitudinal, config), config, span
        )
    lap("sections")

    matches: list[Match] = []
    operations = 0
    extent = deck_extent(sth, config, span)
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
    decided = _decide(matches, decisions, config)
    kept = decided.copy()
    # a deck layer without the deck under it is dropped, unless a person accepted it
    reviewed = np.array([m.key in decisions for m in matches], dtype=bool)
    kept &= ~(unsupported(matches, kept, bearers(templates, config)) & ~reviewed)
    kept &= ~(uncarried(matches, kept, {t.name: t.class_name for t in templates}, config) & ~reviewed)
    terrain = terrain_of(sth, config) if config.ground.ground_clearance is not None else None
    walls = {template.name: (template.class_name, template.depth, template.top_depth) for template in templates}
    placed = kept.copy()
    if "cross" in slicings and terrain is not None:  # rules on where along the bridge a class stands
        sections = slicings["cross"]
        kept &= ~(off_the_ground(matches, kept, sections.images, terrain, config) & ~reviewed)
        ends = span_ends(terrain, config.match.end_clearance)
        kept &= ~(away_from_ends(matches, kept, sections.centres, ends, config) & ~reviewed)
        kept &= ~(at_the_ends(matches, kept, sections.centres, ends, config) & ~reviewed)
        kept &= ~(behind_the_end_run(matches, kept, sections.centres, ends, config) & ~reviewed)
        kept &= ~(deeper_than_the_wall(matches, kept, sections.centres, ends, class_depths(walls), sections.thickness,
                                       config) & ~reviewed)
        kept &= ~(past_the_accepted(matches, kept, sections.centres, ends, config) & ~reviewed)
    kept &= ~(beside_the_elevation(matches, kept, slicings) & ~reviewed)
    # a match refused by a person, or by a rule on where along the bridge its class
    # stands, says its section holds no such element: no neighbour lends its template
    # there (a deck layer refused for want of its bearer in a slice the deck end cuts
    # still gets its neighbour's mask)
    refused = (placed & ~kept) | (reviewed & ~decided)
    small = small_classes(templates, class_ids)
    points = PointClaims.empty(len(cloud))
    labels = {}
    for view, slicing in slicings.items():
        by_section: dict[int, list[Match]] = {}
        blocked: dict[int, set[str]] = {}
        for match, keep, refuse in zip(matches, kept, refused):
            if keep and match.view == view:
                by_section.setdefault(match.section, []).append(match)
            elif refuse and match.view == view:
                blocked.setdefault(match.section, set()).add(match.template)
        cross = view == "cross"
        labels[view], view_points = label_view(
            slicing, by_section, class_ids, config, sth[:, 1:] if cross else sth[:, [0, 2]],
            sth[:, 0] if cross else sth[:, 1], sth, blocked, walls,
        )
        points = merge_view(points, view_points, small)
    lap("labeling")

    point_label, point_source, point_score = points.label, points.source, points.score
    ground = drop_ground(sth, point_label, classes, config, terrain)
    point_label[ground] = 0
    still = np.zeros(256, dtype=bool)
    still[[key for name, key in class_ids.items() if name in config.claim.still_classes]] = True
    grown = grow_labels(sth, point_label, config, terrain, still, _along_reach(slicings, labels, class_ids, config))
    unclaimed = ground | (grown != point_label)  # dropped, or labeled by growing: no claim of a match
    point_source[unclaimed] = -1
    point_score[unclaimed] = -1.0
    point_label = grown
    lap("refinement")

    instance, infos = number_instances(sth, point_label, classes, config, small)
    if config.ground.terrain_label is not None and terrain is not None:
        terrain_id, classes = class_id(classes, config.ground.terrain_label)
        point_label[ground_points(sth, point_label == UNLABELED, config, terrain)] = terrain_id
    lap("instances")
    labeled = cloud.with_labels(point_label, instance, classes)
    return SegmentationResult(
        labeled, alignment, sth, slicings, tuple(matches), kept, labels, point_score, point_source, infos,
        tuple(templates), operations, timings, skew,
    )
