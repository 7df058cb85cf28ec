"""Matched pixels -> voxels -> points, and the mapping images (matched pixels in red).

Within one section a pixel claimed by several matches goes to the highest score; the
element mask grown by ``mask_dilation`` (scan noise around the outline) only takes
pixels that no match claims with its own mask. A small element's mask gives up the
straight lines of the section that run through it and beyond (the girder soffit over a
bearing). Points in unclaimed pixels stay unlabeled.
"""

from __future__ import annotations

import cv2
import numpy as np

from bridgetwin.segment.match import Match, is_small, through_lines

#: pixels claimed by a match's own mask outrank the dilated rings of every match
_CORE_BONUS = 2.0


def continuation(image: np.ndarray, match: Match, gap: int = 2) -> np.ndarray:
    """(H, W) bool: occupied pixels straight below a match's window that continue its
    element down to the ground (a pier shaft below a pier-head template).

    In every column where the element's mask reaches the window's bottom edge and
    the section is occupied there, the run of occupied pixels (gaps up to ``gap`` pixels
    bridged) leading away from the window is taken; growth is vertical only, so it never
    spreads along the ground. image : (H, W) uint8 section image.
    """
    out = np.zeros(image.shape, dtype=bool)
    h, _ = match.mask.shape
    occupied = image > 0
    height, width = image.shape
    for edge in (h - 1,):  # downwards only: piers and walls stand on the ground
        seed_row = match.row + edge
        if not 0 <= seed_row < height:
            continue
        cols = np.flatnonzero(match.mask[edge]) + match.col
        cols = cols[(cols >= 0) & (cols < width)]
        cols = cols[occupied[seed_row, cols]]
        if len(cols) == 0:
            continue
        band = occupied[seed_row + 1 :, cols] if edge == h - 1 else occupied[:seed_row, cols][::-1]
        if band.shape[0] == 0:
            continue
        bridged = cv2.morphologyEx(band.astype(np.uint8), cv2.MORPH_CLOSE, np.ones((gap + 1, 1), np.uint8)) > 0
        bridged[0] |= band[0]
        run = np.cumprod(bridged, axis=0).astype(bool) & band
        if edge == h - 1:
            out[seed_row + 1 :, cols] = run
        else:
            out[:seed_row, cols] = run[::-1]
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


def claim_image(
    shape: tuple[int, int], matches: list[Match], class_ids: dict[str, int], dilation: int,
    image: np.ndarray | None = None, tie_margin: float = 0.0, ring: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per-pixel winner of one section's matches.

    image : (H, W) uint8 section image; when given, an element whose mask reaches the
    bottom edge of its window also claims its :func:`continuation` (at its plain score,
    below every match's own mask).
    tie_margin : where two matches' own masks claim a pixel, the smaller mask (the more
    specific element: a pavement layer on a girder) gets this much added to its score
    against the larger one, whatever else the section holds; 0 = the higher score wins.

    ring : (H, W) bool filled in place when given: pixels won by a grown ring (the mask
    grown by ``dilation``) rather than by an own mask or a continuation.

    Returns ``label`` (H, W) uint8 class id (0 = none), ``score`` (H, W) float32 winning
    score (-1 = none) and ``owner`` (H, W) int32 index into ``matches`` (-1 = none).
    """
    priority = np.full(shape, -1.0, dtype=np.float32)
    owner = np.full(shape, -1, dtype=np.int32)
    # mask area of the owner of each pixel claimed by an own mask (0 = a ring, a
    # continuation or nothing): the tie rule compares own masks only
    area = np.zeros(shape, dtype=np.float32)
    pad = max(int(dilation), 0)
    kernel = np.ones((2 * pad + 1, 2 * pad + 1), np.uint8)
    for index, match in enumerate(matches):
        core = np.pad(_off_lines(match, image), pad)
        size = float(match.mask.sum())
        layers = [(core, match.score + _CORE_BONUS, size)]
        if pad > 0:
            layers.append((cv2.dilate(core.astype(np.uint8), kernel) > 0, match.score, 0.0))
        r0, c0 = match.row - pad, match.col - pad
        lr0, lc0 = max(r0, 0), max(c0, 0)
        lr1, lc1 = min(r0 + core.shape[0], shape[0]), min(c0 + core.shape[1], shape[1])
        if lr1 <= lr0 or lc1 <= lc0:
            continue
        for layer_index, (layer, value, own_area) in enumerate(layers):
            part = layer[lr0 - r0 : lr1 - r0, lc0 - c0 : lc1 - c0]
            window = priority[lr0:lr1, lc0:lc1]
            held = area[lr0:lr1, lc0:lc1]
            if own_area > 0 and tie_margin > 0:
                both = held > 0
                mine = value + np.where(both & (own_area < held), tie_margin, 0.0)
                theirs = window + np.where(both & (held < own_area), tie_margin, 0.0)
                take = part & (mine > theirs)
            else:
                take = part & (value > window)
            window[take] = value
            held[take] = own_area
            owner[lr0:lr1, lc0:lc1][take] = index
            if ring is not None:
                ring[lr0:lr1, lc0:lc1][take] = layer_index == 1
        if image is not None:
            extra = continuation(image, match)
            take = extra & (match.score > priority)
            priority[take] = match.score
            area[take] = 0.0
            owner[take] = index
            if ring is not None:
                ring[take] = False
    label = np.zeros(shape, dtype=np.uint8)
    score = np.full(shape, -1.0, dtype=np.float32)
    claimed = owner >= 0
    if claimed.any():
        ids = np.array([class_ids[m.class_name] for m in matches], dtype=np.uint8)
        scores = np.array([m.score for m in matches], dtype=np.float32)
        label[claimed] = ids[owner[claimed]]
        score[claimed] = scores[owner[claimed]]
    return label, score, owner


def mapping_image(image: np.ndarray, label: np.ndarray) -> np.ndarray:
    """(H, W, 3) uint8 BGR: the section in grey, occupied matched pixels in red."""
    grey = np.where(image > 0, 160, 0).astype(np.uint8)
    out = np.dstack([grey, grey, grey])
    red = (label > 0) & (image > 0)
    out[red] = (0, 0, 255)
    return out
