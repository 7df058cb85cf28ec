"""Element instances: connected components in 3D of each class's labeled points.

Components are found on a voxel grid in the axis frame (station, offset, height) with
voxels of edge ``instance_gap``, 26-connected; the fragments an occlusion leaves of one
element (the two ends of an abutment with its middle hidden, the pieces of a guardrail)
are joined again (:func:`_merge_fragments`). Instances of a class are numbered by station
(pier 1 nearest the start of the axis); a class whose components each run along most of
the bridge (guardrails, road dividers) is numbered by offset instead, left (negative
offset) first, so guardrail 1 is the left one and guardrail 2 the right one.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import connected_components

from bridgetwin.model.ontology import class_kinds
from bridgetwin.segment.config import SegmentConfig

@dataclass(frozen=True)
class InstanceInfo:
    """One instance: class, number, side ("left"/"right" for along-bridge elements, else
    ""), station range (metres) and point count."""

    class_name: str
    number: int
    side: str
    s_min: float
    s_max: float
    points: int


def _components(sth: np.ndarray, config: SegmentConfig) -> np.ndarray:
    """(M,) int32 component id (from 0) of points ``sth`` (M, 3): 26-connected voxels of
    edge ``instance_gap``, so parts closer than about one voxel join."""
    voxel = config.instance.instance_gap
    ijk = np.floor((sth - sth.min(axis=0)) / voxel).astype(np.int64)
    while np.prod(ijk.max(axis=0) + 1) > 60_000_000:  # a very long element: coarser grid
        ijk //= 2
    shape = tuple(ijk.max(axis=0) + 1)
    grid = np.zeros(shape, dtype=bool)
    grid[ijk[:, 0], ijk[:, 1], ijk[:, 2]] = True
    labels, _ = ndimage.label(grid, structure=np.ones((3, 3, 3), bool))
    return labels[ijk[:, 0], ijk[:, 1], ijk[:, 2]].astype(np.int32) - 1


def _fragment_boxes(
    sth: np.ndarray, component: np.ndarray, ids: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Per component of ``ids``: (K, 3) minimum and maximum of station, offset, height,
    (K, 2) mean offset and height (metres) and (K,) point count, in one pass over the points."""
    n = int(component.max()) + 1
    low = np.full((n, 3), np.inf)
    high = np.full((n, 3), -np.inf)
    for k in range(3):
        np.minimum.at(low[:, k], component, sth[:, k])
        np.maximum.at(high[:, k], component, sth[:, k])
    count = np.bincount(component, minlength=n).astype(np.float64)
    mean = np.column_stack([np.bincount(component, sth[:, k], minlength=n) for k in (1, 2)])
    mean /= np.maximum(count, 1.0)[:, None]
    return low[ids], high[ids], mean[ids], count[ids]


def _join_boxes(
    group: np.ndarray, low: np.ndarray, high: np.ndarray, mean: np.ndarray, count: np.ndarray,
    section: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Boxes, means, counts and sections (as :func:`_fragment_boxes`, plus (K,) sections) of
    the groups ``group`` (K,) int of K fragments: the union box, the point-weighted mean
    and the largest section of each group."""
    g = int(group.max()) + 1
    new_low = np.full((g, 3), np.inf)
    new_high = np.full((g, 3), -np.inf)
    np.minimum.at(new_low, group, low)
    np.maximum.at(new_high, group, high)
    new_count = np.bincount(group, count, minlength=g)
    new_mean = np.column_stack([np.bincount(group, mean[:, k] * count, minlength=g) for k in range(2)])
    new_mean /= new_count[:, None]
    new_section = np.zeros(g)
    np.maximum.at(new_section, group, section)
    return new_low, new_high, new_mean, new_count, new_section


def _range_gap(low: np.ndarray, high: np.ndarray) -> np.ndarray:
    """(K, K) gap in metres between the intervals [low, high] of K fragments (< 0: overlap)."""
    return np.maximum(low[None, :] - high[:, None], low[:, None] - high[None, :])


def _joins(
    low: np.ndarray, high: np.ndarray, mean: np.ndarray, section: np.ndarray, span: float,
    config: SegmentConfig, continuous: bool = False,
) -> np.ndarray:
    """(K, K) bool: fragments (boxes ``low``/``high`` in station, offset, height and mean
    offset/height ``mean``, metres) that are parts of one element, by the rules of
    :func:`_merge_fragments`; ``section`` (K,) is each one's section size, metres;
    ``continuous``: fragments on one line join across any hole."""
    gap = [_range_gap(low[:, k], high[:, k]) for k in range(3)]
    extent = high - low
    length = extent[:, 0]
    # a hole along the axis: the mean offset and height agree and the gap is no longer
    # than the shorter fragment (or than instance_merge_gap)
    shorter = np.minimum(length[:, None], length[None, :])
    hole = np.maximum(config.instance.instance_merge_gap, config.instance.instance_hole_ratio * shorter)
    same_line = (
        (np.abs(mean[:, None, 0] - mean[None, :, 0]) <= config.instance.instance_merge_reach)
        & (np.abs(mean[:, None, 1] - mean[None, :, 1]) <= config.instance.instance_merge_reach)
    )
    along_hole = same_line & ((gap[0] <= hole) | continuous)
    # an element running along the bridge collects the pieces on its line, however far
    # (a section is at least one voxel: a speck of points is no line)
    thick = np.maximum(np.maximum(extent[:, 1], extent[:, 2]), config.instance.instance_gap)
    long = (length > config.instance.instance_along_share * span) | (length >= config.instance.instance_along_ratio * thick)
    inside = (gap[1] <= config.instance.instance_gap) & (gap[2] <= config.instance.instance_gap)
    on_line = inside & (long[:, None] | long[None, :])
    # side by side across the bridge: a gap across no wider than a few times the larger
    # fragment's section
    reach = config.instance.instance_across_ratio * np.maximum(section[:, None], section[None, :])
    across = (
        (gap[0] <= config.instance.instance_gap) & (gap[2] <= config.instance.instance_gap) & (gap[1] <= reach)
        & ~long[:, None] & ~long[None, :]
    )
    return along_hole | on_line | across


def _merge_fragments(
    sth: np.ndarray, component: np.ndarray, big: np.ndarray, span: float, config: SegmentConfig,
    upright: bool = False, continuous: bool = False,
) -> tuple[np.ndarray, np.ndarray]:
    """Join fragments of one element: the parts an occlusion or a gap in the matches left
    of it. Two components (ids ``big``) of one class join when

    * they lie on one line along the axis (mean offsets and heights within
      ``instance_merge_reach``) with a hole between them no longer than
      ``instance_merge_gap`` or than ``instance_hole_ratio`` times the shorter one's length
      (a drain pipe or a girder interrupted where the scan or the matching missed it),
      or with a hole of any length for a ``continuous`` class (one running along the
      bridge and carried by it, not standing on the ground: a pavement or a road divider
      is one element from end to end, however much of it a lorry or the matching hid,
      while the approach slabs at the two ends lie on one line and are two);
    * one runs along the bridge (more than half the labeled stations, or at least
      ``instance_along_ratio`` times longer than its section, width across or height: a
      guardrail, a road divider, never a pier or a bearing) and the other lies within its
      offset and height ranges, grown by ``instance_gap``, however far along (the far end
      of a road divider whose middle the scan or the matching missed);
    * neither runs along the bridge, their station and height ranges overlap within
      ``instance_gap``, and the gap between their offset ranges is at most
      ``instance_across_ratio`` times the larger section (width across or height, of the
      components as found) of the two: the left and right parts of an abutment or a pier
      wall across the bridge, with a hidden middle.

    Piers along the bridge stay apart (their gap is a span, many times their length); the
    two bearings of a pier, the two guardrails and the two drain pipes stay apart (the gap
    across between them is many times their small section). Joining repeats with the
    joined boxes until nothing changes. ``span`` is the station range of all labeled
    points, metres. Returns the relabeled (M,) component ids and the ids of the big
    components left."""
    if len(big) < 2:
        return component, big
    low, high, mean, count = _fragment_boxes(sth, component, big)
    # the section of each component as found: a joined group keeps its largest one, so
    # the reach across does not grow with the group. An upright element (a column) is
    # measured by its width across only: its height says nothing of how far apart two
    # parts of one element can lie, and the columns of a bent stand a few metres apart
    width = high[:, 1] - low[:, 1]
    section = width if upright else np.maximum(width, high[:, 2] - low[:, 2])
    owner = np.arange(len(big))  # the group of each component of ``big``
    while len(low) >= 2:
        close = np.triu(_joins(low, high, mean, section, span, config, continuous), 1)
        if not close.any():
            break
        _, group = connected_components(csr_matrix(close), directed=False)
        owner = group[owner]
        low, high, mean, count, section = _join_boxes(group, low, high, mean, count, section)
    first = np.full(owner.max() + 1, np.iinfo(np.int64).max)
    np.minimum.at(first, owner, big)
    target = np.arange(int(component.max()) + 1)
    target[big] = first[owner]
    return target[component], np.unique(first)


def number_instances(
    sth: np.ndarray, label: np.ndarray, classes: dict[int, str], config: SegmentConfig,
    small: np.ndarray | None = None,
) -> tuple[np.ndarray, list[InstanceInfo]]:
    """(N,) int32 instance number within its class (0 = none) and the instance list.

    sth : (N, 3) float64 station, offset, height, metres; label : (N,) uint8 class ids;
    small : (256,) bool over class ids, the small elements (bearings), or None.
    Classes the ontology marks ``vertical`` (piers, columns) join parts across the bridge
    by their width only; those of shape ``along`` not standing on the ground join the
    parts on one line across any hole (:func:`_merge_fragments`).
    Components of fewer than ``min_instance_points`` points (``min_small_instance_points``
    for a small element: a bearing on a tall pier is seen by a few dozen) get instance 0.
    """
    instance = np.zeros(len(label), dtype=np.int32)
    infos: list[InstanceInfo] = []
    kinds = class_kinds()
    upright, continuous = kinds.vertical, kinds.along - kinds.on_ground
    labeled = label[label > 0]
    if len(labeled) == 0:
        return instance, infos
    span_all = np.ptp(sth[label > 0, 0]) if (label > 0).any() else 0.0
    for class_id in np.unique(labeled):
        members = np.flatnonzero(label == class_id)
        component = _components(sth[members], config)
        counts = np.bincount(component)
        is_small = small is not None and bool(small[class_id])
        big = np.flatnonzero(counts >= (config.instance.min_small_instance_points if is_small else config.instance.min_instance_points))
        if len(big) == 0:
            continue
        name = classes.get(int(class_id), f"class_{int(class_id)}")
        component, big = _merge_fragments(sth[members], component, big, span_all, config, name in upright,
                                          config.instance.instance_continuous and name in continuous)
        counts = np.bincount(component)
        s_min = ndimage.minimum(sth[members, 0], component, big)
        s_max = ndimage.maximum(sth[members, 0], component, big)
        s_mean = ndimage.mean(sth[members, 0], component, big)
        t_mean = ndimage.mean(sth[members, 1], component, big)
        along = np.all((np.asarray(s_max) - np.asarray(s_min)) > config.instance.instance_along_share * span_all)
        order = np.argsort(t_mean if along else s_mean, kind="stable")
        number_of = np.zeros(len(counts), dtype=np.int32)
        for rank, k in enumerate(order, start=1):
            comp = big[k]
            number_of[comp] = rank
            side = ("left" if t_mean[k] < 0 else "right") if along else ""
            infos.append(
                InstanceInfo(name, rank, side, float(s_min[k]), float(s_max[k]), int(counts[comp]))
            )
        instance[members] = number_of[component]
    return instance, infos


@dataclass(frozen=True)
class InstanceSource:
    """Which template made one instance.

    template : name of the template whose matched masks hold most of the instance's points
    view : that template's view ("cross" or "longitudinal")
    anchor : (u, h) of the template's top-left corner in the design section (u = offset t
        in a cross-section, station s in an elevation), metres, or None when not drawn
        from a design
    matched_anchor : (u, h) median top-left corner of its matched windows, metres
    mirrored : whether it matched mirrored across the axis (a one-sided template on the
        other side: the right bearing of a left-bearing template)
    share : fraction of the instance's points that lie in any matched mask that lie in
        this template's masks, in [0, 1]
    score : mean matching score of its matches, weighted by the points they hold, [0, 1]
    matches : number of its kept matches that hold points of the instance
    """

    template: str
    view: str
    anchor: tuple[float, float] | None
    matched_anchor: tuple[float, float]
    mirrored: bool
    share: float
    score: float
    matches: int


def instance_sources(
    label: np.ndarray, instance: np.ndarray, classes: dict[int, str], slicings: dict, matches, kept: np.ndarray,
    templates,
) -> dict[tuple[str, int], InstanceSource]:
    """(class name, instance number) -> :class:`InstanceSource` of every instance.

    label, instance : (N,) class ids and instance numbers of the points; slicings : view ->
    :class:`bridgetwin.segment.sections.Slicing`; matches, kept : the matches and whether
    each labels points; templates : the templates used. A point counts for a match when it
    lies in that match's section and mask and is labeled with the match's class. Only
    counts are taken: the labels are not changed.
    """
    ids = {name: key for key, name in classes.items()}
    by_name = {t.name: t for t in templates}
    # (class, instance) -> template -> [points, score * points, matches, [anchors]]
    tally: dict[tuple[str, int], dict[str, list]] = {}
    numbered = instance > 0
    for view, slicing in slicings.items():
        h_img, w_img = slicing.shape
        usable = numbered & (slicing.section >= 0) & (slicing.row >= 0) & (slicing.col >= 0)
        order = np.flatnonzero(usable)
        order = order[np.argsort(slicing.section[order], kind="stable")]
        bounds = np.searchsorted(slicing.section[order], np.arange(len(slicing.stack) + 1))
        for match, keep in zip(matches, kept):
            if not keep or match.view != view or match.class_name not in ids:
                continue
            pts = order[bounds[match.section]: bounds[match.section + 1]]
            pts = pts[label[pts] == ids[match.class_name]]
            if len(pts) == 0:
                continue
            r = slicing.row[pts] - match.row
            c = slicing.col[pts] - match.col
            h, w = match.mask.shape
            inside = (r >= 0) & (r < h) & (c >= 0) & (c < w)
            pts, r, c = pts[inside], r[inside], c[inside]
            pts = pts[match.mask[r, c]]
            if len(pts) == 0:
                continue
            image = slicing.images[match.section]
            u0, _, _, h1 = match.bbox(image)
            numbers, counts = np.unique(instance[pts], return_counts=True)
            for number, count in zip(numbers, counts):
                entry = tally.setdefault((match.class_name, int(number)), {}).setdefault(
                    match.template, [0, 0.0, 0, [], view])
                entry[0] += int(count)
                entry[1] += float(match.score) * int(count)
                entry[2] += 1
                entry[3].append((u0, h1))
    sources = {}
    for key, per_template in tally.items():
        total = sum(e[0] for e in per_template.values())
        name, (points, weighted, count, anchors, view) = max(per_template.items(), key=lambda kv: kv[1][0])
        matched = tuple(float(round(v, 3)) for v in np.median(np.array(anchors), axis=0))
        template = by_name.get(name)
        anchor = None if template is None or template.anchor is None else tuple(float(v) for v in template.anchor)
        mirrored = False
        if anchor is not None and view == "cross":
            width = template.image.shape[1] * template.pixel_size
            mirror_u = -(anchor[0] + width)
            mirrored = abs(matched[0] - mirror_u) < abs(matched[0] - anchor[0])
        sources[key] = InstanceSource(name, view, anchor, matched, bool(mirrored), points / total,
                                      weighted / points, count)
    return sources
