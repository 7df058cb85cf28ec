"""Deck layers rest on the deck: a deck-wide element drawn on top of another one (a
pavement on the girder) is kept in a section only where that other one is matched too,
and what the deck carries (its railings) only where a deck is matched.

A flat abutment wall top at deck height looks like a pavement, guardrails and all; what
it lacks is the girder under it. The relation comes from the templates' design anchors:
no class names are assumed.
"""

from __future__ import annotations

import numpy as np

from bridgetwin.core.types import SectionImage, Template
from bridgetwin.segment.config import SegmentConfig
from bridgetwin.segment.match import Match, is_small
from bridgetwin.segment.sections import Slicing


def mask_span(template: Template) -> tuple[float, float] | None:
    """(width, bottom height) in metres of a cross-section template's mask, the bottom
    in the design section's frame by its anchor; None without anchor or mask."""
    if template.anchor is None or template.view != "cross" or not template.mask.any():
        return None
    rows, cols = np.flatnonzero(template.mask.any(axis=1)), np.flatnonzero(template.mask.any(axis=0))
    px = template.pixel_size
    return float((cols[-1] - cols[0] + 1) * px), float(template.anchor[1] - (rows[-1] + 1) * px)


def context_below(template: Template) -> np.ndarray:
    """(n, 2) float64 design (offset, height) in metres of the centres of the template's
    occupied context pixels below the lowest row of its mask (what the element is drawn
    resting on); empty without anchor or such pixels."""
    rows = np.flatnonzero(template.mask.any(axis=1))
    if template.anchor is None or len(rows) == 0:
        return np.zeros((0, 2))
    below = (template.image >= 128) & ~template.mask
    below[: rows[-1] + 1] = False
    r, c = np.nonzero(below)
    px = template.pixel_size
    return np.column_stack([template.anchor[0] + (c + 0.5) * px, template.anchor[1] - (r + 0.5) * px])


def covered(points: np.ndarray, template: Template) -> float:
    """Share of design (offset, height) ``points`` (n, 2), metres, that fall on the
    template's mask placed by its anchor."""
    if len(points) == 0 or template.anchor is None:
        return 0.0
    px = template.pixel_size
    c = np.floor((points[:, 0] - template.anchor[0]) / px).astype(np.int64)
    r = np.floor((template.anchor[1] - points[:, 1]) / px).astype(np.int64)
    h, w = template.mask.shape
    inside = (r >= 0) & (r < h) & (c >= 0) & (c < w)
    hits = np.zeros(len(points), dtype=bool)
    hits[inside] = template.mask[r[inside], c[inside]]
    return float(hits.mean())


def bearers(templates: list[Template], config: SegmentConfig) -> dict[str, set[str]]:
    """Template name -> names of the templates it rests on: both deck-wide (mask at least
    ``deck_width`` metres wide), of different classes, neither of a ground class (an
    abutment wall is no deck; an approach slab lies on the fill, though its template, cut
    at the abutment, has the girder's end below it in the section), and the bearer's mask
    covering most of the resting template's context below its mask, both placed by their
    design anchors (the girder under a pavement). Templates resting on nothing are left
    out."""
    if config.match.deck_width is None:
        return {}
    spans = {t.name: mask_span(t) for t in templates}
    wide = [t for t in templates if spans[t.name] is not None and spans[t.name][0] >= config.match.deck_width]
    out: dict[str, set[str]] = {}
    for top in wide:
        if top.class_name in config.ground.ground_classes:
            continue
        below = context_below(top)
        under = {
            t.name for t in wide
            if t.class_name != top.class_name and t.class_name not in config.ground.ground_classes
            and covered(below, t) >= config.match.bearer_cover
        }
        if under:
            out[top.name] = under
    return out


def unsupported(matches: list[Match], kept: np.ndarray, rests_on: dict[str, set[str]]) -> np.ndarray:
    """(len(matches),) bool: kept matches of a resting template (:func:`bearers`) whose
    section (same view) holds no kept match of a template it rests on."""
    present: set[tuple[str, int, str]] = {
        (m.view, m.section, m.template) for m, k in zip(matches, kept) if k
    }
    out = np.zeros(len(matches), dtype=bool)
    for i, (match, keep) in enumerate(zip(matches, kept)):
        under = rests_on.get(match.template)
        if keep and under and not any((match.view, match.section, name) in present for name in under):
            out[i] = True
    return out


def uncarried(matches: list[Match], kept: np.ndarray, class_of: dict[str, str], config: SegmentConfig) -> np.ndarray:
    """(len(matches),) bool: kept cross-section matches of a class the deck carries
    (``config.match.carried_classes``) in a section with no kept match of a deck class
    (``config.match.deck_classes``). All False when no template is of a deck class: the deck
    was not asked for, so nothing can be required of it.

    class_of : template name -> class name
    """
    decks = set(config.match.deck_classes)
    out = np.zeros(len(matches), dtype=bool)
    if not decks & set(class_of.values()):
        return out
    with_deck = {m.section for m, k in zip(matches, kept) if k and m.view == "cross" and class_of[m.template] in decks}
    carried = set(config.match.carried_classes)
    for i, (match, keep) in enumerate(zip(matches, kept)):
        if keep and match.view == "cross" and class_of[match.template] in carried and match.section not in with_deck:
            out[i] = True
    return out


def away_from_ends(matches: list[Match], kept: np.ndarray, stations: np.ndarray,
                   ends: tuple[float, float] | None, config: SegmentConfig) -> np.ndarray:
    """(len(matches),) bool: kept cross-section matches of a class standing only at the
    bridge's ends (``match.end_classes``) in a section more than ``match.end_reach``
    metres from both ``ends`` (the first and last station of the span,
    :func:`~bridgetwin.segment.refine.span_ends`). stations : (K,) the cross-sections'
    stations. All False without ends or with the rule off."""
    if ends is None or config.match.end_reach is None:
        return np.zeros(len(matches), dtype=bool)
    return _refused_at(matches, kept, stations, set(config.match.end_classes),
                       lambda station: min(abs(station - ends[0]), abs(station - ends[1])) > config.match.end_reach)


def _refused_at(matches: list[Match], kept: np.ndarray, stations: np.ndarray, classes: set[str],
                refused) -> np.ndarray:
    """(len(matches),) bool: kept cross-section matches of ``classes`` whose section's
    station is ``refused`` (a callable on the station, metres)."""
    out = np.zeros(len(matches), dtype=bool)
    for i, (match, keep) in enumerate(zip(matches, kept)):
        if keep and match.view == "cross" and match.class_name in classes:
            out[i] = refused(float(stations[match.section]))
    return out


def at_the_ends(matches: list[Match], kept: np.ndarray, stations: np.ndarray,
                ends: tuple[float, float] | None, config: SegmentConfig) -> np.ndarray:
    """(len(matches),) bool: kept cross-section matches of a class standing between the
    bridge's ends (``match.inner_classes``: a pier, a pier cap) in a section less than
    ``match.inner_margin`` metres inside the span (:func:`~bridgetwin.segment.refine.span_ends`),
    or outside it. All False without ends or with the rule off."""
    if ends is None or config.match.inner_margin is None:
        return np.zeros(len(matches), dtype=bool)
    return _refused_at(matches, kept, stations, set(config.match.inner_classes),
                       lambda station: min(station - ends[0], ends[1] - station) < config.match.inner_margin)


def _at_each_end(matches: list[Match], kept: np.ndarray, stations: np.ndarray, ends: tuple[float, float],
                 name: str):
    """For the first and the last end of the span: (its station, the sign of outwards
    along the stations, the indices of the kept cross-section matches of class ``name``
    in the sections on that side of the span's middle)."""
    middle = 0.5 * (ends[0] + ends[1])
    chosen = [i for i, (m, k) in enumerate(zip(matches, kept)) if k and m.view == "cross" and m.class_name == name]
    for end, side in ((ends[0], -1.0), (ends[1], 1.0)):
        yield end, side, [i for i in chosen if side * (float(stations[matches[i].section]) - middle) >= 0]


def behind_the_end_run(matches: list[Match], kept: np.ndarray, stations: np.ndarray,
                       ends: tuple[float, float] | None, config: SegmentConfig) -> np.ndarray:
    """(len(matches),) bool: kept cross-section matches of a class standing across the
    axis at the bridge's ends (``match.end_run_classes``: an abutment, its back wall and
    wing walls) outside the run of its sections nearest each end of the span. A run is a
    row of sections with the class's matches, none more than ``match.end_run_gap``
    metres from the next; each end keeps the run that comes nearest to it (the sections
    on its side of the span's middle). Such an element stands at the support: the same
    template matched farther out, on the road over the embankment, is the road's top line
    and the embankment's edges. stations : (K,) the cross-sections' stations; ends : the
    first and last station of the span (:func:`~bridgetwin.segment.refine.span_ends`).
    All False without ends or with the rule off."""
    out = np.zeros(len(matches), dtype=bool)
    if ends is None or config.match.end_run_gap is None:
        return out
    for name in set(config.match.end_run_classes):
        for end, _, mine in _at_each_end(matches, kept, stations, ends, name):
            if mine:
                at = np.array([float(stations[matches[i].section]) for i in mine])
                out[_off_the_nearest_run(at, end, config.match.end_run_gap, np.array(mine))] = True
    return out


def deeper_than_the_wall(matches: list[Match], kept: np.ndarray, stations: np.ndarray,
                         ends: tuple[float, float] | None, depths: dict[str, float], thickness: float,
                         config: SegmentConfig) -> np.ndarray:
    """(len(matches),) bool: kept cross-section matches of a wall at the bridge's ends
    (``match.end_run_classes``) whose class's templates say how far it reaches along the
    axis (``depths``: class -> metres, ``Template.depth``) farther from its best-scoring
    match at that end than that depth and a slice ``thickness``: a wall 0.6 m deep stands
    in two sections of 1 m at most, and its template, little more than the road's top line
    over the wall, also matches the road before and after it. All False without ends."""
    out = np.zeros(len(matches), dtype=bool)
    if ends is None:
        return out
    for name in set(config.match.end_run_classes) & set(depths):
        for _, _, mine in _at_each_end(matches, kept, stations, ends, name):
            if mine:
                at = np.array([float(stations[matches[i].section]) for i in mine])
                best = at[int(np.argmax([matches[i].score for i in mine]))]
                out[np.array(mine)[np.abs(at - best) > depths[name] + thickness + 1e-9]] = True
    return out


def _off_the_nearest_run(at: np.ndarray, end: float, gap: float, index: np.ndarray) -> np.ndarray:
    """The entries of ``index`` whose station ``at`` lies outside the run (stations at
    most ``gap`` apart in turn) that comes nearest to ``end``."""
    order = np.argsort(at)
    ordered = at[order]
    run = np.concatenate([[0], np.cumsum(np.diff(ordered) > gap + 1e-9)])
    nearest = run[int(np.argmin(np.abs(ordered - end)))]
    return index[order[run != nearest]]


def past_the_accepted(matches: list[Match], kept: np.ndarray, stations: np.ndarray,
                      ends: tuple[float, float] | None, config: SegmentConfig) -> np.ndarray:
    """(len(matches),) bool: kept uncertain cross-section matches of a class lying along
    the axis at the bridge's ends (``match.end_tail_classes``) farther out from the span,
    at one end, than every accepted match of the class there. Its section is the same all
    along it; where it ends, its template half fits the slice that holds its last piece,
    and beyond it the road over the embankment without the walls beside it: an approach
    slab's template scored 0.65-0.77 for three metres past the slab, 0.86-0.95 on it. An
    end with fewer than two accepted matches keeps its matches: one accepted slice is no
    sign of the element (a design template of the slab, outlines only, was accepted once,
    on the deck's end, and uncertain all along the slab itself). All False without ends
    or with the rule off."""
    out = np.zeros(len(matches), dtype=bool)
    if ends is None:
        return out
    for name in set(config.match.end_tail_classes):
        for _, side, mine in _at_each_end(matches, kept, stations, ends, name):
            outward = {i: side * float(stations[matches[i].section]) for i in mine}
            accepted = [outward[i] for i in mine if matches[i].status == "accepted"]
            for i in mine if len(accepted) >= 2 else []:
                out[i] = matches[i].status != "accepted" and outward[i] > max(accepted) + 1e-9
    return out


def _matched_columns(match: Match, image: SectionImage) -> tuple[float, float]:
    """(u_min, u_max), metres: the columns ``match``'s mask fills, in its image's frame."""
    cols = np.flatnonzero(match.mask.any(axis=0))
    u0 = image.t0 + match.col * image.pixel_size
    return u0 + cols[0] * image.pixel_size, u0 + (cols[-1] + 1) * image.pixel_size


def beside_the_elevation(matches: list[Match], kept: np.ndarray, slicings: dict[str, Slicing]) -> np.ndarray:
    """(len(matches),) bool: kept cross-section matches of a class in a section that a
    kept elevation match of the class, small in its window (:func:`is_small`: a bearing's
    side face), spans with its window but not with its mask. The elevation puts the
    element along the axis; a cross-section template of it, whose context is what lies
    under and over it, also fits the slice through the end face of the pier it stands on,
    a metre or two from it, and there labels the top of that face. The elevation must lie
    across where the cross-section match's mask does. All False without both views."""
    out = np.zeros(len(matches), dtype=bool)
    if "cross" not in slicings or "longitudinal" not in slicings:
        return out
    cross, side = slicings["cross"], slicings["longitudinal"]
    placed: dict[str, list[tuple[tuple[float, float], tuple[float, float], float]]] = {}  # window, mask, offset
    for match, keep in zip(matches, kept):
        if keep and match.view == "longitudinal" and is_small(match.mask):
            image = side.images[match.section]
            u_min, _, u_max, _ = match.bbox(image)
            placed.setdefault(match.class_name, []).append(
                ((u_min, u_max), _matched_columns(match, image), float(side.centres[match.section])))
    half, reach = 0.5 * cross.thickness, 0.5 * side.thickness
    for i, (match, keep) in enumerate(zip(matches, kept)):
        if not keep or match.view != "cross" or match.class_name not in placed:
            continue
        s = float(cross.centres[match.section])
        t0, t1 = _matched_columns(match, cross.images[match.section])
        across = [(window, mask) for window, mask, offset in placed[match.class_name]
                  if t0 - reach <= offset <= t1 + reach]
        near = [mask for window, mask in across if window[0] < s + half and window[1] > s - half]
        out[i] = bool(near) and not any(mask[0] < s + half and mask[1] > s - half for mask in near)
    return out
