"""Matched pixels -> voxels -> points, and the mapping images (matched pixels in red).

Labeling one view is a sequence of passes, each a function of its own (:func:`label_view`
runs them in this order):

1. :func:`lend` -- every kept match claims pixels of its own section; a match is also lent
   to the ``spread`` neighbouring sections that hold no match of its template (a small
   element only where no match of its template lies near it).
2. :func:`claim_view` -- in every section each pixel goes to the strongest claim
   (:func:`claim_image`, order :data:`PIXEL_PRECEDENCE`).
3. :func:`point_claims` -- every point takes its pixel's claim.
4. :func:`rings_to_cores` -- a point won by a grown ring takes the class of its nearest
   point won by an own mask.
5. :func:`slab_faces` -- a larger element's mask filling a slice face-on gives the points
   beyond its face to what the neighbouring slice holds there.
6. :func:`wall_ends` -- an element of the deck that ends at a wall across the axis gives
   the wall the points behind its face at the wall's top (a back wall's top is the road).
7. :func:`within_walls` -- a wall at a bridge end reaches as deep behind its face as its
   templates say: there, what a wall running back from it won in its mask (a wing wall)
   and the road over its top are the wall's.
8. :func:`small_splits` -- a small element's own claim shares its pixels point by point
   with the lines and sloped faces it touches and the surface it stands on.

Passes 4-8 return label changes (:class:`~bridgetwin.segment.refine.Change`) that
:func:`label_view` applies. :func:`merge_view` then merges the views (order
:data:`VIEW_PRECEDENCE`).

A claim has a kind, its :class:`Source` (matched in this section, lent, lent small) and
the :class:`Part` of the match it claims with (its own mask, the mask grown by
``mask_dilation`` for scan noise, its continuation down to the ground), and a score, its
match's. Precedence is declared, not computed: the kinds' tiers in
:data:`PIXEL_PRECEDENCE`, the score only within a tier. Points in unclaimed pixels stay
unlabeled.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum

import cv2
import numpy as np

from bridgetwin.segment.config import SegmentConfig
from bridgetwin.segment.match import Match, is_small, through_lines
from bridgetwin.segment.refine import (
    Change, SplitContext, face_plane, nearest_core, split_behind, split_context, split_depth, split_feet, split_lines,
    split_slopes,
)
from bridgetwin.segment.sections import Slicing


class Source(Enum):
    """Where a claim's match was found."""

    OWN = "own"  #: in the section it claims pixels of
    LENT = "lent"  #: in a neighbouring section within ``spread``; this one holds no match of its template
    LENT_SMALL = "lent small"  #: a small element's, lent where no match of its template lies near (``spread_small``)


class Part(Enum):
    """Which pixels of its match a claim is on."""

    MASK = "mask"  #: the element's own mask (a small element's less the lines running through it)
    RING = "ring"  #: the mask grown by ``mask_dilation`` (scan noise around the outline)
    #: a wall's lines taken off its mask (:attr:`~bridgetwin.segment.match.Match.outline`):
    #: claimed like its ring, but its own, not noise around it
    OUTLINE = "outline"
    #: occupied pixels straight below the window, down to the ground (:func:`continuation`)
    CONTINUATION = "continuation"


#: the sources, strongest first (also the codes of ``PointClaims.source``)
SOURCES: tuple[Source, ...] = (Source.OWN, Source.LENT, Source.LENT_SMALL)
PARTS: tuple[Part, ...] = (Part.MASK, Part.RING, Part.CONTINUATION, Part.OUTLINE)

#: Which claim wins a pixel of a section: tiers of (source, part), strongest first. A
#: claim of a stronger tier wins whatever the scores; within a tier the higher score wins,
#: and where two masks meet the smaller one (the more specific element: a pavement layer
#: on a girder) gets ``tie_margin`` added. Every own mask comes first: the rings and
#: continuations only take what no mask claims; a lent mask is below every own one (a
#: section's own match knows its section better), a lent small element below every lent
#: larger one (a drain pipe lent over an abutment end).
PIXEL_PRECEDENCE: tuple[tuple[tuple[Source, Part], ...], ...] = (
    ((Source.OWN, Part.MASK),),
    ((Source.LENT, Part.MASK),),
    ((Source.LENT_SMALL, Part.MASK),),
    ((Source.OWN, Part.RING), (Source.OWN, Part.OUTLINE), (Source.OWN, Part.CONTINUATION)),
    ((Source.LENT, Part.RING), (Source.LENT, Part.OUTLINE), (Source.LENT, Part.CONTINUATION)),
    ((Source.LENT_SMALL, Part.RING), (Source.LENT_SMALL, Part.OUTLINE), (Source.LENT_SMALL, Part.CONTINUATION)),
)

#: Which view's label a point keeps when several views label it: tiers of (source, only
#: a small element's), strongest first; within a tier the higher score wins. A small
#: element's own claim comes first (a bearing seen side-on in an elevation is a more
#: specific match than the girder mask around it in the cross-section); the part a claim
#: was on does not count here.
VIEW_PRECEDENCE: tuple[tuple[Source, bool], ...] = (
    (Source.OWN, True),
    (Source.OWN, False),
    (Source.LENT, False),
    (Source.LENT_SMALL, False),
)

_TIER = {kind: rank for rank, tier in enumerate(PIXEL_PRECEDENCE) for kind in tier}


@dataclass(frozen=True, eq=False)
class Claim:
    """A match claiming pixels of a section, and where it was found. Its score is the
    match's, lent or not."""

    match: Match
    source: Source

    @property
    def score(self) -> float:
        return self.match.score


def _matched_near(match: Match, matches: list[Match]) -> bool:
    """Whether ``matches`` hold one of ``match``'s template within half its window of it."""
    h, w = match.shape
    return any(
        m.template == match.template and abs(m.row - match.row) <= h // 2 and abs(m.col - match.col) <= w // 2
        for m in matches
    )


def lend(by_section: dict[int, list[Match]], count: int, reach: int, small: bool = False,
         blocked: dict[int, set[str]] | None = None) -> dict[int, list[Claim]]:
    """Pass 1: the claims of every section of a view (``count`` sections), section ->
    claims. Each section's matches claim it (:attr:`Source.OWN`) and are lent to the
    ``reach`` sections on either side that hold no match of that template (an element seen
    only in some slices: a round pier is a pair of lines only in its middle slice; an
    abutment wall cut by two slices), as :attr:`Source.LENT`; with ``small``, small
    elements too, to sections without a match of their template near them, as
    :attr:`Source.LENT_SMALL`. blocked : section -> templates whose match there was
    refused (by a rule or a person): none of them is lent there."""
    out = {k: [Claim(m, Source.OWN) for m in v] for k, v in by_section.items()}
    if reach <= 0:
        return out
    blocked = blocked or {}
    for k, section_matches in by_section.items():
        for step in range(1, reach + 1):
            for near in (k - step, k + step):
                if not 0 <= near < count:
                    continue
                theirs, refused = by_section.get(near, []), blocked.get(near, set())
                own = {m.template for m in theirs} | refused
                lent = [
                    Claim(m, Source.LENT) for m in section_matches if m.template not in own and not is_small(m.mask)
                ] + [
                    Claim(m, Source.LENT_SMALL) for m in section_matches
                    if small and is_small(m.mask) and not _matched_near(m, theirs) and m.template not in refused
                ]
                out.setdefault(near, []).extend(lent)
    return out


def continuation(image: np.ndarray, match: Match, gap: int = 2, from_foot: bool = False) -> np.ndarray:
    """(H, W) bool: occupied pixels straight below a match's window that continue its
    element down to the ground (a pier shaft below a pier-head template).

    In every column where the element's mask reaches the window's bottom edge and
    the section is occupied there, the run of occupied pixels (gaps up to ``gap`` pixels
    bridged) leading away from the window is taken; growth is vertical only, so it never
    spreads along the ground. image : (H, W) uint8 section image.

    from_foot : the run starts at the mask's lowest pixel in every column, wherever that
    lies in the window: an element that stands on the ground (a pier) goes on down where
    its template ended at a shorter one's foot.
    """
    out = np.zeros(image.shape, dtype=bool)
    h, w = match.mask.shape
    occupied = image > 0
    height, width = image.shape
    if from_foot:
        inside = match.mask.any(axis=0)
        foot = h - 1 - np.argmax(match.mask[::-1], axis=0)
    else:
        inside = match.mask[h - 1]
        foot = np.full(w, h - 1)
    cols = np.flatnonzero(inside)
    rows = foot[cols] + match.row
    cols = cols + match.col
    keep = (cols >= 0) & (cols < width) & (rows >= 0) & (rows < height - 1)
    cols, rows = cols[keep], rows[keep]
    keep = occupied[rows, cols]
    cols, rows = cols[keep], rows[keep]
    for start in np.unique(rows):  # the columns whose foot lies in one row, together
        at = cols[rows == start]
        band = occupied[start + 1 :, at]
        bridged = cv2.morphologyEx(band.astype(np.uint8), cv2.MORPH_CLOSE, np.ones((gap + 1, 1), np.uint8)) > 0
        bridged[0] |= band[0]
        out[start + 1 :, at] = np.cumprod(bridged, axis=0).astype(bool) & band
    return out


def _off_lines(match: Match, image: np.ndarray | None) -> np.ndarray:
    """(h, w) bool: a small element's mask (:func:`is_small`) less the pixels of straight
    lines of the section that run through it and on beyond it (a girder soffit over a
    bearing, a pier top under it: they belong to the girder and the pier); other masks
    unchanged. image : (H, W) uint8 section image, None = unchanged."""
    if image is None or not is_small(match.mask):
        return match.mask
    h, w = match.mask.shape
    r0, c0 = max(match.row, 0), max(match.col, 0)
    r1, c1 = min(match.row + h, image.shape[0]), min(match.col + w, image.shape[1])
    if r1 <= r0 or c1 <= c0:
        return match.mask
    occupied = np.zeros((h, w), dtype=bool)
    occupied[r0 - match.row : r1 - match.row, c0 - match.col : c1 - match.col] = image[r0:r1, c0:c1] > 0
    kept = match.mask & ~through_lines(occupied, match.mask)
    return kept if kept.any() else match.mask


def class_depths(templates: dict[str, tuple[str, float | None, float | None]]) -> dict[str, float]:
    """Class -> the largest depth along the axis of its ``templates`` (name -> class,
    depth, top depth: ``Template.depth``); classes none of whose templates has one are
    left out."""
    out: dict[str, float] = {}
    for class_name, depth, _ in templates.values():
        if depth is not None:
            out[class_name] = max(out.get(class_name, 0.0), depth)
    return out


@dataclass(frozen=True, eq=False)
class WallDepths:
    """How deep along the axis the walls at the bridge ends reach, and which way they
    face, for the passes that split a wall's slice across the slab (walls of other
    classes, a pier cap in a span, are left out: no side of theirs is behind).

    by_template : template name -> the depth of its element's top at the road's level,
        metres (``Template.top_depth``; templates without one are left out)
    by_class : (256,) float64 the deepest of each class id's templates (``Template.depth``;
        0 = unknown)
    running : (256,) bool the wall classes none of whose templates has a depth: walls
        running back from the bridge's end (wing walls), not across it
    middle : the slice in the middle of those holding an own match of the deck (the
        ``ending`` classes): a wall before it faces the next slices, one after it the
        previous ones; None = no deck matched
    """

    by_template: dict[str, float]
    by_class: np.ndarray
    running: np.ndarray
    middle: float | None

    @classmethod
    def of(cls, templates: dict[str, tuple[str, float | None, float | None]], class_ids: dict[str, int],
           claims: dict[int, list[Claim]], walls: frozenset[str], ending: frozenset[str]) -> WallDepths:
        """From ``templates`` (name -> class, depth, top depth) of the classes ``walls``
        and the view's claims."""
        templates = {name: v for name, v in templates.items() if v[0] in walls and v[0] in class_ids}
        by_class = np.zeros(256)
        for class_name, depth in class_depths(templates).items():
            by_class[class_ids[class_name]] = depth
        running = np.zeros(256, dtype=bool)
        running[[class_ids[class_name] for class_name, _, _ in templates.values()]] = True
        running &= by_class == 0
        tops = {name: top for name, (_, _, top) in templates.items() if top is not None}
        decked = [k for k, section_claims in claims.items()
                  if any(c.source is Source.OWN and c.match.class_name in ending for c in section_claims)]
        return cls(tops, by_class, running, None if not decked else (min(decked) + max(decked)) / 2)

    def front(self, section: int) -> int:
        """+1 when a wall in ``section`` faces the next slices (higher depth), else -1."""
        return 1 if self.middle is not None and section < self.middle else -1

    def behind(self, count: int, side: int) -> np.ndarray:
        """(count, 256) float64: each class's depth in the slices whose neighbour on
        ``side`` lies behind a wall there; 0 elsewhere."""
        out = np.zeros((count, 256))
        if self.middle is not None:
            out[np.where(np.arange(count) < self.middle, 1, -1) == -side] = self.by_class
        return out


@dataclass(frozen=True, eq=False)
class PixelClaims:
    """The winning claim of every pixel of one section (:func:`claim_image`).

    label : (H, W) uint8 class id (0 = none); score : (H, W) float32 the winning match's
    score (-1 = none); owner : (H, W) int32 index into the claims (-1 = none); source :
    (H, W) int8 index into :data:`SOURCES` (-1 = none); part : (H, W) int8 index into
    :data:`PARTS` (-1 = none); large : (H, W) bool won by a match of an element that is
    not small (:func:`bridgetwin.segment.match.is_small`)
    """

    label: np.ndarray
    score: np.ndarray
    owner: np.ndarray
    source: np.ndarray
    part: np.ndarray
    large: np.ndarray


def _wins(tier: int, score: float, area: float, held_tier: np.ndarray, held_score: np.ndarray,
          held_area: np.ndarray, tie_margin: float) -> np.ndarray:
    """(h, w) bool: where a claim of ``tier`` and ``score`` beats the claims held
    (:data:`PIXEL_PRECEDENCE`). area : its mask's pixel count, 0 = not a mask; held_area
    likewise, so the tie margin goes to the smaller of two masks."""
    same = held_tier == tier
    if area > 0 and tie_margin > 0:
        both = held_area > 0
        mine = score + np.where(both & (area < held_area), tie_margin, 0.0)
        theirs = held_score + np.where(both & (held_area < area), tie_margin, 0.0)
        better = mine > theirs
    else:
        better = score > held_score
    return (tier < held_tier) | (same & better)


def claim_image(
    shape: tuple[int, int], claims: list[Claim], class_ids: dict[str, int], dilation: int,
    image: np.ndarray | None = None, tie_margin: float = 0.0, standing: frozenset[str] = frozenset(),
    walls: frozenset[str] = frozenset(),
) -> PixelClaims:
    """Per-pixel winner of one section's claims, by :data:`PIXEL_PRECEDENCE`: each claim
    claims its match's mask (:attr:`Part.MASK`), that mask grown by ``dilation`` pixels
    (:attr:`Part.RING`) and, when ``image`` (H, W) uint8 is given and the mask reaches the
    bottom edge of its window, its :func:`continuation` (:attr:`Part.CONTINUATION`).
    Claims are taken in turn; a later one takes a pixel only when it beats the one holding
    it (an equal claim does not).

    tie_margin : where two masks of one tier claim a pixel, the smaller mask gets this much
    added to its score against the larger one, whatever else the section holds; 0 = the
    higher score wins.
    standing : classes whose continuation starts at their mask's foot
    (``continuation(from_foot=True)``), wherever it lies in the window.
    walls : classes that also claim the lines taken off their mask (:attr:`Part.OUTLINE`,
    :attr:`Match.outline`, :func:`_off_lines`) in the ring's tier, and whose ring grows
    their whole mask: where no mask claims such a line (a wing wall's top, level with the
    road beside it), it is still the wall's, and no noise around it (pass 4 leaves it).
    Another small element's line is what it touches, wherever (the soffit over a bearing
    is the girder's).
    """
    none = len(PIXEL_PRECEDENCE)
    tier = np.full(shape, none, dtype=np.int8)
    held = np.full(shape, -1.0, dtype=np.float64)
    owner = np.full(shape, -1, dtype=np.int32)
    part = np.full(shape, -1, dtype=np.int8)
    # mask area of the owner of each pixel claimed by a mask (0 = a ring, a continuation
    # or nothing): the tie rule compares masks only
    area = np.zeros(shape, dtype=np.float32)
    pad = max(int(dilation), 0)
    kernel = np.ones((2 * pad + 1, 2 * pad + 1), np.uint8)

    def take(where: np.ndarray, window: tuple[slice, slice], index: int, claim: Claim, kind: Part, size: float):
        rank = _TIER[(claim.source, kind)]
        won = where & _wins(rank, claim.score, size, tier[window], held[window], area[window], tie_margin)
        tier[window][won] = rank
        held[window][won] = claim.score
        area[window][won] = size
        owner[window][won] = index
        part[window][won] = PARTS.index(kind)

    for index, claim in enumerate(claims):
        match = claim.match
        core = np.pad(_off_lines(match, image), pad)
        layers = [(core, Part.MASK, float(match.mask.sum()))]
        grown = core
        if match.class_name in walls:
            grown = np.pad(match.mask if match.outline is None else match.outline, pad)
            lines = grown & ~core
            if lines.any():  # taken before the ring, which then leaves these pixels
                layers.append((lines, Part.OUTLINE, 0.0))
        ring = cv2.dilate(grown.astype(np.uint8), kernel) > 0
        if (ring & ~grown).any():
            layers.append((ring, Part.RING, 0.0))
        r0, c0 = match.row - pad, match.col - pad
        lr0, lc0 = max(r0, 0), max(c0, 0)
        lr1, lc1 = min(r0 + core.shape[0], shape[0]), min(c0 + core.shape[1], shape[1])
        if lr1 <= lr0 or lc1 <= lc0:
            continue
        for layer, kind, size in layers:
            take(layer[lr0 - r0 : lr1 - r0, lc0 - c0 : lc1 - c0], (slice(lr0, lr1), slice(lc0, lc1)),
                 index, claim, kind, size)
        if image is not None:
            below = continuation(image, match, from_foot=match.class_name in standing)
            take(below, (slice(None), slice(None)), index, claim, Part.CONTINUATION, 0.0)
    label = np.zeros(shape, dtype=np.uint8)
    score = np.full(shape, -1.0, dtype=np.float32)
    claimed = owner >= 0
    if claimed.any():
        ids = np.array([class_ids[c.match.class_name] for c in claims], dtype=np.uint8)
        label[claimed] = ids[owner[claimed]]
        score[claimed] = held[claimed]
    sources = np.array([SOURCES.index(c.source) for c in claims] + [-1], dtype=np.int8)
    large = np.array([not is_small(c.match.mask) for c in claims] + [False])
    return PixelClaims(label, score, owner, sources[owner], part, large[owner])  # (owner -1: the appended entry)


@dataclass(frozen=True, eq=False)
class ViewClaims:
    """The winning claims of every pixel of one view's sections (:func:`claim_view`):
    the fields of :class:`PixelClaims` stacked, (K, H, W) each, less ``owner``; ``ring``
    (K, H, W) bool: won by a grown ring."""

    label: np.ndarray
    score: np.ndarray
    source: np.ndarray
    ring: np.ndarray
    large: np.ndarray


@dataclass(frozen=True, eq=False)
class PointClaims:
    """The claim that labels each point of the cloud.

    label : (N,) uint8 class id (0 = none); source : (N,) int8 index into :data:`SOURCES`
    of the claim (-1 = none); score : (N,) float32 its match's score (-1 = none)
    """

    label: np.ndarray
    source: np.ndarray
    score: np.ndarray

    @classmethod
    def empty(cls, count: int) -> PointClaims:
        return cls(np.zeros(count, dtype=np.uint8), np.full(count, -1, dtype=np.int8),
                   np.full(count, -1.0, dtype=np.float32))


def claim_view(slicing: Slicing, claims: dict[int, list[Claim]], class_ids: dict[str, int], dilation: int,
               tie_margin: float, standing: frozenset[str] = frozenset(),
               walls: frozenset[str] = frozenset()) -> ViewClaims:
    """Pass 2: :func:`claim_image` in every section of ``slicing`` that ``claims`` (section
    -> claims, :func:`lend`) reach."""
    size = slicing.stack.shape
    out = ViewClaims(np.zeros(size, dtype=np.uint8), np.full(size, -1.0, dtype=np.float32),
                     np.full(size, -1, dtype=np.int8), np.zeros(size, dtype=bool), np.zeros(size, dtype=bool))
    for k, section_claims in claims.items():
        won = claim_image(slicing.shape, section_claims, class_ids, dilation, slicing.stack[k], tie_margin, standing,
                          walls)
        out.label[k], out.score[k], out.source[k], out.large[k] = won.label, won.score, won.source, won.large
        out.ring[k] = won.part == PARTS.index(Part.RING)
    return out


def point_claims(view: ViewClaims, flat: np.ndarray) -> PointClaims:
    """Pass 3: every point takes its pixel's claim. flat : (N,) int64 pixel of every point
    in ``view``'s stacks raveled (``Slicing.flat_index``, -1 = none)."""
    out = PointClaims.empty(len(flat))
    inside = flat >= 0
    out.label[inside] = view.label.ravel()[flat[inside]]
    out.source[inside] = view.source.ravel()[flat[inside]]
    out.score[inside] = view.score.ravel()[flat[inside]]
    return out


def _at_points(pixels: np.ndarray, flat: np.ndarray, shift: int = 0, inside: np.ndarray | None = None) -> np.ndarray:
    """(N,) values of the (K, H, W) ``pixels`` at every point's pixel ``flat`` (plus
    ``shift`` in the raveled stack), where ``inside`` (default: every point with a pixel);
    zero elsewhere."""
    inside = flat >= 0 if inside is None else inside
    out = np.zeros(len(flat), dtype=pixels.dtype)
    out[inside] = pixels.ravel()[flat[inside] + shift]
    return out


def rings_to_cores(view: ViewClaims, flat: np.ndarray, xyz: np.ndarray, label: np.ndarray, reach: float) -> Change:
    """Pass 4: the points won by a grown ring take the class of their nearest point won by
    a mask within ``reach`` metres (:func:`bridgetwin.segment.refine.nearest_core`).
    xyz : (N, 3) float64 point coordinates, metres; label : (N,) uint8 current labels."""
    return nearest_core(xyz, label, _at_points(view.ring, flat), reach)


def slab_faces(view: ViewClaims, slicing: Slicing, context: SplitContext, label: np.ndarray,
               walls: WallDepths | None = None) -> Change:
    """Pass 5 (cross-sections): the points a larger element's own claim won that lie
    beyond its face across the slab take what the next, then the previous slice holds
    in their pixel (:func:`bridgetwin.segment.refine.split_depth`), those behind a wall
    of known depth (``walls``) only beyond that depth. label : (N,) uint8 current labels,
    only read."""
    flat = slicing.flat_index()
    inside = flat >= 0
    own = _at_points(view.large, flat) & (_at_points(view.source, flat) == SOURCES.index(Source.OWN)) & inside
    work = label.copy()
    step = view.label[0].size
    count = len(view.label)
    for side in (1, -1):  # the larger element the next or the previous slice holds in the same pixel
        there = inside & (slicing.section + side >= 0) & (slicing.section + side < count)
        there[there] = _at_points(view.large, flat, side * step, there)[there]
        beyond = _at_points(view.label, flat, side * step, there)
        deep = None if walls is None else walls.behind(count, side)
        split_depth(context, work, own, beyond, side, deep).apply(work)
    return Change.between(label, work)


def _mask_pixels(match: Match, shape: tuple[int, int]) -> tuple[np.ndarray, np.ndarray]:
    """(rows, cols) of ``match``'s mask pixels that lie inside an image of ``shape``."""
    height, width = shape
    rows, cols = np.nonzero(match.mask)
    rows, cols = rows + match.row, cols + match.col
    inside = (rows >= 0) & (rows < height) & (cols >= 0) & (cols < width)
    return rows[inside], cols[inside]


def _wall_top(match: Match, image: np.ndarray, reach: int) -> tuple[np.ndarray, np.ndarray]:
    """(mask, top) flat pixel indices in the (H, W) section label ``image`` of ``match``'s
    mask, and of its top: the rows within ``reach`` of its mask's highest one, over its
    mask's columns (a mask derived where the road ran over a wall's top is ragged
    there), less the columns where the class that holds the top pixel also holds one more
    than ``reach`` above that band (a deck slab on an abutment's seat goes on up to the
    road; the road's cross-fall over a back wall stays within it)."""
    height, width = image.shape
    rows, cols = _mask_pixels(match, image.shape)
    if len(rows) == 0:
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
    r0, c0, c1 = max(rows.min() - reach, 0), cols.min(), cols.max() + 1
    band_rows, band_cols = np.mgrid[r0 : rows.min() + reach + 1, c0:c1]
    band_rows, band_cols = band_rows.ravel(), band_cols.ravel()
    above = image[: max(r0 - reach, 0), c0:c1].T  # (columns, rows above the band)
    held = image[band_rows, band_cols]
    higher = (above[band_cols - c0] == held[:, None]).any(axis=1)
    keep = ~higher
    return rows.astype(np.int64) * width + cols, band_rows[keep].astype(np.int64) * width + band_cols[keep]


def wall_ends(view: ViewClaims, claims: dict[int, list[Claim]], class_ids: dict[str, int], context: SplitContext,
              label: np.ndarray, walls: frozenset[str], ending: frozenset[str], reach: int) -> Change:
    """Pass 6 (cross-sections): in a slice where an element of ``ending`` ends (it holds
    the pixel in the next slice and the previous one holds no match of its class of its
    own, or the other way round), its points at the top of a wall of ``walls`` matched
    there (:func:`_wall_top`, ``reach`` pixels) that lie behind the wall's face are the
    wall's (:func:`bridgetwin.segment.refine.split_behind`): a back wall's top is level with
    the road, and the deck's mask wins that row. label : (N,) uint8 current labels, only
    read; walls, ending : class names."""
    count, (height, width) = len(view.label), context.shape
    ends_there = np.zeros(256, dtype=bool)
    ends_there[[class_ids[name] for name in ending if name in class_ids]] = True
    matched = {k: {class_ids[c.match.class_name] for c in v if c.source is Source.OWN} for k, v in claims.items()}
    own = SOURCES.index(Source.OWN)
    work = label.copy()
    for k, section_claims in claims.items():
        first = k * height * width
        for claim in section_claims:
            if claim.source is not Source.OWN or claim.match.class_name not in walls or is_small(claim.match.mask):
                continue
            mask, top = _wall_top(claim.match, view.label[k], reach)
            wall = class_ids[claim.match.class_name]
            face = context.points.of(first + mask)
            plane = face_plane(context, face[work[face] == wall])
            held = view.label[k].ravel()[top]
            candidates = top[ends_there[held] & (view.source[k].ravel()[top] == own)]
            for side in (1, -1):
                if not (0 <= k + side < count and 0 <= k - side < count):
                    continue
                gone = np.ones(256, dtype=bool)
                gone[list(matched.get(k - side, ()))] = False
                there = view.label[k].ravel()[candidates]
                pixels = candidates[(view.label[k + side].ravel()[candidates] == there) & gone[there]]
                points = context.points.of(first + pixels)
                points = points[work[points] == view.label.ravel()[context.points.flat[points]]]
                split_behind(context, work, plane, points, wall, side).apply(work)
    return Change.between(label, work)


def _road_over(occupied: np.ndarray, match: Match, reach: int) -> np.ndarray:
    """Flat pixel indices, in an (H, W) section of occupancy ``occupied``, of the road over
    ``match``'s wall: over its mask's columns, each column's highest occupied pixel and
    the ``reach`` pixels under it, in the columns where that top runs on, a pixel up or
    down from one column to the next, from one whose top lies within ``reach`` of the
    mask's highest row. A crowned road rises above a wall mask's top towards the axis;
    a railing post breaks the run."""
    height, width = occupied.shape
    rows, cols = _mask_pixels(match, occupied.shape)
    if len(rows) == 0:
        return np.zeros(0, dtype=np.int64)
    c0 = cols.min()
    window = occupied[:, c0 : cols.max() + 1]
    seen = window.any(axis=0)
    top = np.where(seen, window.argmax(axis=0), -height)
    runs_on = seen[1:] & seen[:-1] & (np.abs(np.diff(top)) <= 1)
    run = np.concatenate([[0], np.cumsum(~runs_on)])
    near_mask = seen & (np.abs(top - rows.min()) <= reach)
    columns = np.flatnonzero(seen & np.isin(run, run[near_mask]))
    band_rows = (top[columns, None] + np.arange(reach + 1)).ravel()
    band_cols = np.repeat(columns + c0, reach + 1)
    inside = band_rows < height
    return band_rows[inside].astype(np.int64) * width + band_cols[inside]


def within_walls(view: ViewClaims, claims: dict[int, list[Claim]], class_ids: dict[str, int],
                 context: SplitContext, label: np.ndarray, walls: WallDepths, over: frozenset[str],
                 reach: int) -> Change:
    """Pass 7 (cross-sections): a wall at a bridge end reaches as far behind its face as
    its templates say (``walls``), and what lies there is the wall's. A back wall 1.5 m
    deep stands in two slices of 1 m, matched in one; in the other its end faces go on
    into the wing walls' faces, and their masks win them. Its top is level with the road
    between the deck's end and the approach slab, in a slice that holds them too, and
    either one's mask wins the road's pixels there.

    For every own match of such a wall, in its slice and in the one behind it, of the
    points more than ``depth_tolerance`` behind its face
    (:func:`bridgetwin.segment.refine.split_behind`) these go to the wall:
    - those within the element's depth in its mask's pixels, held by a wall running back
      from it (:attr:`WallDepths.running`);
    - those within the depth of its top on the road over it (:func:`_road_over`,
      ``reach`` pixels), held by a class of ``over`` (the elements along the axis).
    The face is the plane fitted to the wall's own points under its top in its slice; it
    looks towards the middle of the deck (:meth:`WallDepths.front`). label : (N,) uint8
    current labels, only read."""
    if walls.middle is None:
        return Change.none()
    count, (height, width) = len(view.label), context.shape
    along = np.zeros(256, dtype=bool)
    along[[class_ids[name] for name in over if name in class_ids]] = True
    work = label.copy()

    def held(pixels: np.ndarray, by: np.ndarray) -> np.ndarray:
        """The points in ``pixels`` (flat in the view) that still carry the class, one of
        ``by`` (256,) bool, that holds their pixel."""
        points = context.points.of(pixels[by[view.label.ravel()[pixels]]])
        return points[work[points] == view.label.ravel()[context.points.flat[points]]]

    for k, section_claims in claims.items():
        for claim in section_claims:
            wall = class_ids[claim.match.class_name]
            top, body = walls.by_template.get(claim.match.template), walls.by_class[wall]
            if claim.source is not Source.OWN or (top is None and body == 0) or is_small(claim.match.mask):
                continue
            rows, cols = _mask_pixels(claim.match, (height, width))
            mask = rows.astype(np.int64) * width + cols
            road_here = _road_over(context.occupied(k), claim.match, reach)
            face = context.points.of(k * height * width + np.setdiff1d(mask, road_here))
            # the face under its top, which runs back across the slab
            plane = face_plane(context, face[work[face] == wall])
            if plane is None:
                continue
            side = walls.front(k)
            for behind in (k, k - side):
                if not 0 <= behind < count:
                    continue
                first = behind * height * width
                if body > 0:
                    split_behind(context, work, plane, held(first + mask, walls.running), wall, side, body).apply(work)
                if top is not None:
                    road = road_here if behind == k else _road_over(context.occupied(behind), claim.match, reach)
                    split_behind(context, work, plane, held(first + road, along), wall, side, top).apply(work)
    return Change.between(label, work)


def small_splits(claims: dict[int, list[Claim]], class_ids: dict[str, int], context: SplitContext,
                 label: np.ndarray) -> Change:
    """Pass 8: every small element's own claim splits the pixels it shares with a line of
    its section (:func:`bridgetwin.segment.refine.split_lines`), with a sloped face running
    out of its mask (:func:`~bridgetwin.segment.refine.split_slopes`) and with the surface it
    stands on (:func:`bridgetwin.segment.refine.split_feet`), in turn; lent claims and
    larger elements keep their pixels. label : (N,) uint8 current labels, only read."""
    work = label.copy()
    for section_claims in claims.values():
        for claim in section_claims:
            if claim.source is not Source.OWN or not is_small(claim.match.mask):
                continue
            element = class_ids[claim.match.class_name]
            split_lines(context, work, claim.match, element).apply(work)
            split_slopes(context, work, claim.match, element).apply(work)
            split_feet(context, work, claim.match, element).apply(work)
    return Change.between(label, work)


def label_view(
    slicing: Slicing, matches: dict[int, list[Match]], class_ids: dict[str, int], config: SegmentConfig,
    uh: np.ndarray, depth: np.ndarray, xyz: np.ndarray, blocked: dict[int, set[str]] | None = None,
    walls: dict[str, tuple[str, float | None, float | None]] | None = None,
) -> tuple[np.ndarray, PointClaims]:
    """The passes of one view (see the module docstring): ``matches`` (section -> the kept
    matches found there) -> the label of every pixel, (K, H, W) uint8 (for the mapping
    images), and the claim of every point. A split that moves a point to an element keeps
    the claim the point had (its source and score); a point that no claim won stays
    unlabeled, whatever a split gave it.

    uh : (N, 2) float64 image coordinates of the points (offset or station, height),
    metres; depth : (N,) float64 coordinate across the slabs (station or offset), metres;
    xyz : (N, 3) float64 the points in 3D (station, offset, height), metres; blocked :
    section -> templates not lent there (:func:`lend`); walls : template name -> its
    class, and how far its element and its top reach along the axis (metres or None:
    :class:`WallDepths`).
    """
    claims = lend(matches, len(slicing.stack), int(round(config.claim.spread / slicing.thickness)), config.claim.spread_small,
                  blocked)
    # an elevation mask is an element's side face: grown, it would only reach into the
    # faces around it (a pier head, a girder web) that the cross-sections label
    dilation = config.pixels(config.claim.mask_dilation) if slicing.view == "cross" else 0
    standing = frozenset(config.claim.standing_classes) if slicing.view == "cross" else frozenset()
    view = claim_view(slicing, claims, class_ids, dilation, config.claim.tie_margin, standing,
                      frozenset(config.split.wall_classes))
    flat = slicing.flat_index()
    points = point_claims(view, flat)
    label = points.label.copy()
    if config.claim.ring_reach is not None:
        rings_to_cores(view, flat, xyz, label, config.claim.ring_reach).apply(label)
    context = split_context(slicing, uh, depth, config)
    if config.split.depth_tolerance is not None and slicing.view == "cross":  # contiguous slabs
        ending = frozenset(config.split.ending_classes)
        depths = WallDepths.of(walls or {}, class_ids, claims, frozenset(config.split.end_wall_classes), ending)
        slab_faces(view, slicing, context, label, depths).apply(label)
        wall_ends(view, claims, class_ids, context, label, frozenset(config.split.wall_classes), ending,
                  config.pixels(config.split.wall_reach)).apply(label)
        within_walls(view, claims, class_ids, context, label, depths, frozenset(config.split.over_wall_classes),
                     config.pixels(config.split.wall_reach)).apply(label)
    if config.split.line_tolerance is not None:
        small_splits(claims, class_ids, context, label).apply(label)
    kept = (label > 0) & (points.source >= 0)
    return view.label, PointClaims(
        np.where(kept, label, 0).astype(np.uint8), np.where(kept, points.source, -1).astype(np.int8),
        np.where(kept, points.score, -1.0).astype(np.float32),
    )


def merge_view(held: PointClaims, new: PointClaims, small: np.ndarray) -> PointClaims:
    """One view's point claims merged into those ``held`` from the views before, by
    :data:`VIEW_PRECEDENCE`: a labeled point of ``new`` wins where its tier is stronger,
    or the same and its score higher. small : (256,) bool over class ids, the small
    elements' classes (:func:`bridgetwin.segment.objects.small_classes`)."""
    mine, theirs = _view_tier(new, small), _view_tier(held, small)
    wins = (new.label > 0) & ((mine < theirs) | ((mine == theirs) & (new.score > held.score)))
    return PointClaims(np.where(wins, new.label, held.label), np.where(wins, new.source, held.source),
                       np.where(wins, new.score, held.score))


def _view_tier(points: PointClaims, small: np.ndarray) -> np.ndarray:
    """(N,) int8 rank in :data:`VIEW_PRECEDENCE` of every point's claim (its length = none)."""
    tier = np.full(len(points.label), len(VIEW_PRECEDENCE), dtype=np.int8)
    for rank in range(len(VIEW_PRECEDENCE) - 1, -1, -1):  # the strongest tier a point is in counts
        source, only_small = VIEW_PRECEDENCE[rank]
        hit = (points.label > 0) & (points.source == SOURCES.index(source))
        tier[hit & small[points.label] if only_small else hit] = rank
    return tier


def mapping_image(image: np.ndarray, label: np.ndarray) -> np.ndarray:
    """(H, W, 3) uint8 BGR: the section in grey, occupied matched pixels in red."""
    grey = np.where(image > 0, 160, 0).astype(np.uint8)
    out = np.dstack([grey, grey, grey])
    red = (label > 0) & (image > 0)
    out[red] = (0, 0, 255)
    return out
