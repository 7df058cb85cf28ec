"""Area-based template matching: normalized cross-correlation (OpenCV), several matches
per template and section with non-maximum suppression, and an optional rotation/scale
search for elements skewed or sized differently from their template.

Scores are ``cv2.TM_CCOEFF_NORMED`` clipped to [0, 1] (1 = perfect match). Section and
template are blurred by a small Gaussian first, so sparse or noisy occupancy still
correlates with the clean outline of a design template. Contextual matching comes free:
the whole template (element + context) is scored, only its mask is labeled.

A maximum counts only where the element itself is there (:func:`element_present`): its
outline has points, its own shape fits, its context is in place. A template with a design
anchor is looked for near the anchor's height and near its offset or the mirror of it;
a small element's match is then moved by a pixel or two to where its own outline fits
(:func:`refine`). A template on one side of the axis that stands for elements on both
sides is also looked for mirrored (:func:`sided_templates`).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Callable, Literal

import cv2
import numpy as np

from bridgetwin.core.errors import TemplateError
from bridgetwin.core.types import SectionImage, Template
from bridgetwin.segment.config import SegmentConfig

if TYPE_CHECKING:
    from bridgetwin.segment.sections import Slicing

Status = Literal["accepted", "uncertain"]


@dataclass(frozen=True, eq=False)
class Variant:
    """A template warped to one rotation and scale, at the section pixel size.

    image : (h, w) float32 blurred template; mask : (h, w) bool element pixels
    element : (h, w) float32, 1 on the element's own occupied pixels (its outline, less
        context lines passing through it)
    context : (h, w) float32 blurred template without the element's own pixels, or None
        when the template has no context
    labels : (h, w) bool, the mask less the context lines passing through it: the pixels
        a match labels (a bearing does not take the girder soffit above it)
    own : (h, w) float32, 1 on element pixels farther than ``support_reach`` metres from every
        context pixel (points there belong to the element, not to what it touches); when
        there are none (a bearing a few pixels high between girder and pier), the
        element pixels not on a context line
    shape : (h, w) float32 blurred outline of the element alone, or None without context
    near_mask : (h, w) bool, the mask grown by ``element_reach`` metres: where the
        element's own shape is compared
    squeezed : whether ``own`` is the fallback (its support is then counted on the
        occupied pixels themselves, not within ``support_reach``)
    sided : looked for only near its own anchor's offset, not also at the mirror of it
        (the template has a mirrored copy for the other side, :func:`sided_templates`)
    rotation : degrees, counter-clockwise in the image; scale : factor
    compared : (h, w) bool, where the context alone is compared with the section: off the
        mask, and only above the mask's top row when the template keeps context only
        there (:func:`context_rows`); None = off the mask
    closed : scored on images whose gaps of a pixel are closed (:func:`closed`), its own
        and the section's: the element is seen face-on (:func:`seen_face_on`)
    telling_context : whether the context holds enough points to be checked alone
        (:data:`_TELLING_CONTEXT`)
    context_pixels : (h, w) bool, the context's occupied pixels (off the mask), or None
    """

    template: Template
    image: np.ndarray
    mask: np.ndarray
    element: np.ndarray
    context: np.ndarray | None
    labels: np.ndarray
    rotation: float
    scale: float
    own: np.ndarray | None = None
    shape: np.ndarray | None = None
    near_mask: np.ndarray | None = None
    squeezed: bool = False
    sided: bool = False
    faces: tuple[np.ndarray, ...] = ()
    foot: np.ndarray | None = None
    compared: np.ndarray | None = None
    closed: bool = False
    telling_context: bool = True
    context_pixels: np.ndarray | None = None


@dataclass(frozen=True, eq=False)
class Match:
    """One accepted or uncertain match of a template in a section image.

    view, section : which image; row, col : top-left pixel of the (warped) template
    mask : (h, w) bool, the element pixels at that place (:attr:`Variant.labels`: the
    context lines running through it taken off); score : in [0, 1]
    outline : (h, w) bool, the template's whole mask, those lines included (a wing wall's
    top row, level with the road beside it); None = ``mask``
    """

    view: str
    section: int
    template: str
    class_name: str
    score: float
    row: int
    col: int
    mask: np.ndarray
    rotation: float
    scale: float
    status: Status
    outline: np.ndarray | None = None

    @property
    def key(self) -> str:
        """Stable identifier: ``view:section:template:row:col``."""
        return f"{self.view}:{self.section}:{self.template}:{self.row}:{self.col}"

    @property
    def shape(self) -> tuple[int, int]:
        return self.mask.shape

    def bbox(self, image: SectionImage) -> tuple[float, float, float, float]:
        """(u_min, h_min, u_max, h_max) of the matched window, metres, image frame."""
        px = image.pixel_size
        h, w = self.mask.shape
        u_min = image.t0 + self.col * px
        h_max = image.h0 - self.row * px
        return (u_min, h_max - h * px, u_min + w * px, h_max)


#: occupied 8-neighbours that make an empty pixel a hole in a filled face. A constant, not
#: an option: 7 of 8 fills single-pixel pinholes only, whatever the bridge; fewer would
#: close real gaps between elements
_HOLE_NEIGHBOURS = 7


def outline(image: np.ndarray) -> np.ndarray:
    """(H, W) uint8: occupied pixels with an empty 4-neighbour (255), else 0; empty
    pixels with at least 7 of 8 occupied neighbours count as occupied (scan holes).

    A slice that cuts through an element's face is a filled area; between faces it is the
    element's outline. Correlating outlines makes both look alike (and like a design
    template drawn as outlines); thin lines are their own outline.
    """
    occupied = (image > 0).astype(np.uint8)
    # a filled face scanned at about the pixel size has empty pixels inside; an empty
    # pixel with at least 7 of its 8 neighbours occupied is such a hole, not an edge
    ring = np.ones((3, 3), np.float32)
    ring[1, 1] = 0.0
    around = cv2.filter2D(occupied.astype(np.float32), -1, ring, borderType=cv2.BORDER_CONSTANT)
    occupied = np.where(around >= _HOLE_NEIGHBOURS - 0.5, 1, occupied).astype(np.uint8)
    cross = cv2.getStructuringElement(cv2.MORPH_CROSS, (3, 3))
    inner = cv2.erode(occupied, cross, borderType=cv2.BORDER_CONSTANT, borderValue=0)
    return ((occupied > inner) * 255).astype(np.uint8)


def closed(image: np.ndarray, close: bool = True) -> np.ndarray:
    """(H, W) uint8 occupancy with its gaps of a pixel closed (``close``; else as it is)."""
    return cv2.morphologyEx(image, cv2.MORPH_CLOSE, np.ones((3, 3), np.uint8)) if close else image


#: a template's context is checked alone (``min_context``) only where it holds at least
#: this share of the element's own occupied pixels: a pier's window under a box girder
#: wider than it holds a few soffit pixels of context, whose correlation is noise. A
#: constant, not an option: it says whether a template has a context to speak of
_TELLING_CONTEXT = 0.05

#: an element is seen face-on where at least this share of its occupied pixels have six
#: or more of their eight neighbours occupied: an area of points (a wall across the axis
#: in a cross-section, a pier's face), not lines (an outline has two or three, a doubled
#: line five). A constant, not an option: it only says which templates ``close_gaps``
#: applies to
_FACE_ON = 0.5
_NEIGHBOURS = np.array([[1, 1, 1], [1, 0, 1], [1, 1, 1]], np.float32)


def seen_face_on(image: np.ndarray, mask: np.ndarray) -> bool:
    """Whether a template's element, (h, w) bool ``mask`` over its (h, w) uint8 occupancy
    ``image``, is seen face-on: its points cover an area, not lines (:data:`_FACE_ON`)."""
    own = ((image >= 128) & mask).astype(np.float32)
    if own.sum() < 9:
        return False
    around = cv2.filter2D(own, -1, _NEIGHBOURS, borderType=cv2.BORDER_CONSTANT)
    return bool((around[own > 0] >= 6).mean() >= _FACE_ON)


def blur(image: np.ndarray, sigma: float) -> np.ndarray:
    """(H, W) float32 outline (:func:`outline`) of an image in [0, 1], Gaussian-blurred
    by ``sigma`` pixels (0 = none)."""
    out = outline(image).astype(np.float32) / 255.0
    if sigma > 0:
        out = cv2.GaussianBlur(out, (0, 0), sigma)
    return out


def _warp(image: np.ndarray, mask: np.ndarray, rotation: float, scale: float):
    """Rotate (degrees) and scale a template and its mask onto an enlarged canvas."""
    h, w = image.shape
    matrix = cv2.getRotationMatrix2D((w / 2.0, h / 2.0), rotation, scale)
    cos, sin = abs(matrix[0, 0]), abs(matrix[0, 1])
    new_w = max(int(np.ceil(h * sin + w * cos)), 1)
    new_h = max(int(np.ceil(h * cos + w * sin)), 1)
    matrix[0, 2] += new_w / 2.0 - w / 2.0
    matrix[1, 2] += new_h / 2.0 - h / 2.0
    warped = cv2.warpAffine(image, matrix, (new_w, new_h), flags=cv2.INTER_LINEAR)
    warped_mask = cv2.warpAffine(mask.astype(np.uint8) * 255, matrix, (new_w, new_h), flags=cv2.INTER_LINEAR)
    return warped, warped_mask >= 128


def _grid(lo: float, hi: float, step: float, neutral: float) -> list[float]:
    if hi - lo < 1e-9:
        return [lo]
    values = set(np.round(np.arange(lo, hi + 1e-9, step), 6).tolist())
    if lo <= neutral <= hi:
        values.add(neutral)
    return sorted(values)


#: a straight run of pixels reaching this far (and at least as far as its part inside the
#: mask) out of an element's mask is a line of the context, not of the element. A constant
#: in pixels, not an option: three pixels is the shortest run the raster tells from noise
_LINE_OUTSIDE = 3


def _inner(grid: np.ndarray) -> np.ndarray:
    """(h, w) bool: occupied pixels with occupied neighbours on both sides across the rows
    (above and below): inside a filled area rather than on a line one or two pixels thick."""
    up = np.zeros_like(grid)
    down = np.zeros_like(grid)
    up[1:] = grid[:-1]
    down[:-1] = grid[1:]
    return grid & up & down


def line_runs(occupied: np.ndarray, mask: np.ndarray, bridge: bool = False) -> list[tuple[int, int, int, int, bool]]:
    """The straight row or column runs of occupied pixels through a mask that belong to
    the context: ``(axis, index, start, stop, thin)`` with axis 0 = row ``index``, 1 =
    column ``index``, the run covering ``start:stop`` along it. Such a run lies mostly
    outside the mask (at least ``_LINE_OUTSIDE`` pixels and as many as inside). ``thin``:
    its part outside is mostly one or two pixels thick, a line (a girder soffit); else
    it crosses a filled area (a pier-head face seen in a thick slice, under a bearing).
    occupied, mask : (h, w) bool; ``bridge``: a run with single empty pixels is one run
    (a scanned soffit on a pixel edge, its points split over two rows with holes)."""
    out = []
    for axis, (grid, grid_mask) in enumerate(((occupied, mask), (occupied.T, mask.T))):
        rows = np.flatnonzero((grid & grid_mask).any(axis=1))
        if len(rows) == 0:
            continue
        line = grid[rows]
        if bridge:
            line[:, 1:-1] |= grid[rows, :-2] & grid[rows, 2:]
        padded = np.zeros((len(rows), line.shape[1] + 2), dtype=np.int8)
        padded[:, 1:-1] = line
        steps = np.diff(padded, axis=1)
        which, start = np.nonzero(steps == 1)
        stop = np.nonzero(steps == -1)[1]  # row by row, in the order of the starts
        # per row, running counts of the mask's pixels and of the filled (not thin) ones
        # outside it, so that a run's counts are two lookups
        counts = np.zeros((2, len(rows), line.shape[1] + 1), dtype=np.int32)
        np.cumsum(grid_mask[rows], axis=1, out=counts[0, :, 1:])
        np.cumsum(_inner(grid)[rows] & ~grid_mask[rows], axis=1, out=counts[1, :, 1:])
        inside, filled = counts[:, which, stop] - counts[:, which, start]
        outside = (stop - start) - inside
        keep = (inside > 0) & (outside >= np.maximum(_LINE_OUTSIDE, inside))
        for r, a, b, n, f in zip(rows[which[keep]].tolist(), start[keep].tolist(), stop[keep].tolist(),
                                 outside[keep].tolist(), filled[keep].tolist()):
            out.append((axis, r, a, b, f < 0.5 * n))
    return out


def through_lines(occupied: np.ndarray, mask: np.ndarray, thin: bool = True) -> np.ndarray:
    """(h, w) bool: occupied mask pixels on a line of the context (:func:`line_runs`)
    crossing or touching the element (a girder soffit above a bearing, a pier top below it);
    ``thin`` = False: also runs across filled areas."""
    out = np.zeros_like(mask)
    for axis, r, start, stop, is_thin in line_runs(occupied, mask):
        if thin and not is_thin:
            continue
        target, grid_mask = (out, mask) if axis == 0 else (out.T, mask.T)
        target[r, start:stop] |= grid_mask[r, start:stop]
    return out


def _variant(template: Template, image: np.ndarray, mask: np.ndarray, rotation: float,
             scale: float, config: SegmentConfig, close: bool = False) -> Variant:
    occupied = image >= 128
    through = through_lines(occupied, mask, thin=False)
    if (mask & occupied & ~through).sum() < 0.5 * (mask & occupied).sum():
        through[:] = False  # the element is itself such a line (pavement): keep it
    element = mask & occupied & ~through
    if not element.any():  # a mask drawn on blank context: the mask is the element
        element = mask.copy()
    context = np.where(mask & ~through, 0, image).astype(np.uint8)
    context_image = blur(closed(context, close), config.blur_pixels) if context.std() > 0 else None
    # mask pixels touching a context line just outside the mask are that line's (a pipe's
    # dilated mask reaching the cantilever soffit it hangs from)
    touching = cv2.dilate((occupied & ~mask).astype(np.uint8), np.ones((3, 3), np.uint8)) > 0
    labels = mask & ~through & ~touching
    if labels.sum() < 0.5 * (mask & ~through).sum():
        labels = mask & ~through  # the element is mostly such contact (a thin layer)
    reach = config.pixels(config.match.support_reach)
    others = (occupied & ~element).astype(np.uint8)
    if reach > 0:
        others = cv2.dilate(others, np.ones((2 * reach + 1, 2 * reach + 1), np.uint8))
    own = element & (others == 0)
    squeezed = not own.any()
    if squeezed:  # an element squeezed between context lines: off the lines
        own = element & ~(occupied & ~element)
    grow = config.pixels(config.match.element_reach)
    near_mask = cv2.dilate(mask.astype(np.uint8), np.ones((2 * grow + 1, 2 * grow + 1), np.uint8)) > 0
    shape = None
    if context_image is not None:
        shape = blur(closed(np.where(element, 255, 0).astype(np.uint8), close), config.blur_pixels)
        shape = np.where(near_mask, shape, 0.0).astype(np.float32)
    return Variant(
        template, blur(closed(image, close), config.blur_pixels), mask, element.astype(np.float32), context_image,
        labels if labels.any() else mask, rotation, scale, own.astype(np.float32), shape, near_mask,
        squeezed, faces=side_faces(own), foot=foot_columns(element, mask, context_image is not None),
        compared=~mask & context_rows(occupied & ~mask, mask), closed=close,
        telling_context=bool((occupied & ~mask).sum() >= _TELLING_CONTEXT * max(int(element.sum()), 1)),
        context_pixels=(occupied & ~mask) if context_image is not None else None,
    )


def context_rows(context: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """(h, w) bool: the rows of a template window where its context says something.
    A template that keeps context only above its element (what a deck carries, derived
    from a labeled section) says nothing of what lies beside or below it: there the
    section may hold anything (the ground at a pier's foot). Otherwise every row.

    context : (h, w) bool occupied pixels off the mask; mask : (h, w) bool"""
    rows = np.ones(mask.shape, dtype=bool)
    mask_rows = np.flatnonzero(mask.any(axis=1))
    context_rows_ = np.flatnonzero(context.any(axis=1))
    if len(mask_rows) and len(context_rows_) and context_rows_[-1] < mask_rows[0]:
        rows[mask_rows[0]:] = False
    return rows


def foot_columns(element: np.ndarray, mask: np.ndarray, contextual: bool) -> np.ndarray | None:
    """(w,) bool: the columns where a contextual element's own pixels reach the bottom row
    of its template window (a pier head's sides running on into the shaft), or None when
    they do not, the template has no context or its mask fills most of the window.
    element, mask : (h, w) bool."""
    if not contextual or mask.mean() > _ALL_ELEMENT or not element[-1].any():
        return None
    return element[-1].copy()


def side_faces(own: np.ndarray) -> tuple[np.ndarray, ...]:
    """The left and right faces of an element's own pixels, (h, w) bool ``own``: its
    pixels in the first and the last column of their bounding box, as (h, w) float32 masks
    (none when the element is under three columns wide or a face is a single pixel).
    A scanner beside the bridge may see only the outer side face of a small element."""
    cols = np.flatnonzero(own.any(axis=0))
    if len(cols) == 0 or cols[-1] - cols[0] < 2:
        return ()
    out = []
    for col in (cols[0], cols[-1]):
        face = np.zeros(own.shape, np.float32)
        face[:, col] = own[:, col]
        if face.sum() >= 2:
            out.append(face)
    return tuple(out)


def variants(template: Template, pixel_size: float, config: SegmentConfig) -> list[Variant]:
    """The template at ``pixel_size`` (rescaled if its own differs), warped over its
    declared rotation/scale ranges, and over the config's search ranges when on, for
    elements up to ``search_max_width`` wide (a girder or deck layer spanning the section
    is cut square by the section itself; piers and bearings may stand skewed)."""
    factor = template.pixel_size / pixel_size
    image, mask = template.image, template.mask
    if abs(factor - 1.0) > 1e-6:
        size = (max(int(round(image.shape[1] * factor)), 1), max(int(round(image.shape[0] * factor)), 1))
        image = cv2.resize(image, size, interpolation=cv2.INTER_AREA if factor < 1 else cv2.INTER_LINEAR)
        mask = cv2.resize(mask.astype(np.uint8), size, interpolation=cv2.INTER_NEAREST) > 0
        if not mask.any():
            raise TemplateError(
                f"template {template.name}: its mask vanishes when rescaled from "
                f"{template.pixel_size} m to {pixel_size} m pixels; draw it at a finer pixel size"
            )
    rot_lo, rot_hi = template.rotation_range
    sc_lo, sc_hi = template.scale_range
    cols = np.flatnonzero(mask.any(axis=0))
    width = (cols[-1] - cols[0] + 1) * pixel_size if len(cols) else 0.0
    if config.match.search and width <= config.match.search_max_width:
        rot_lo, rot_hi = min(rot_lo, config.match.search_rotation[0]), max(rot_hi, config.match.search_rotation[1])
        sc_lo, sc_hi = min(sc_lo, config.match.search_scale[0]), max(sc_hi, config.match.search_scale[1])
    close = config.match.close_gaps and seen_face_on(image, mask)
    out = []
    for rotation in _grid(rot_lo, rot_hi, config.match.rotation_step, 0.0):
        for scale in _grid(sc_lo, sc_hi, config.match.scale_step, 1.0):
            if rotation == 0.0 and scale == 1.0:
                warped, warped_mask = image, mask
            else:
                warped, warped_mask = _warp(image, mask, rotation, scale)
            if warped_mask.any():
                out.append(_variant(template, warped, warped_mask, rotation, scale, config, close))
    if template.class_name in config.match.foot_crop_classes and width <= config.match.foot_crop_width:
        out.extend(_variant(template, i, m, 0.0, 1.0, config, close) for i, m in _foot_crops(image, mask, config.match.foot_crops))
    upright = [v for v in out if v.rotation == 0.0 and v.scale == 1.0]
    if template.class_name in config.match.shaft_crop_classes and upright and upright[0].foot is None:
        # the whole element stands in its window (a head running on out of it fits any
        # height already); cut, it must be seen going on below
        cut = (_variant(template, i, m, 0.0, 1.0, config, close) for i, m in _foot_crops(image, mask, config.match.shaft_crops))
        out.extend(v for v in cut if v.foot is not None)
    return out


def _foot_crops(image: np.ndarray, mask: np.ndarray, shares: tuple[float, ...]) -> list[tuple[np.ndarray, np.ndarray]]:
    """(image, mask) of an element standing on the ground, cut off below ``shares`` of
    its mask height: where the terrain rises, less of a wing wall or a pier shows, and
    the whole template no longer fits the section."""
    rows = np.flatnonzero(mask.any(axis=1))
    if len(rows) == 0:
        return []
    height = rows[-1] - rows[0] + 1
    out = []
    for share in shares:
        bottom = rows[0] + max(int(np.ceil(share * height)), 1)
        if bottom <= rows[-1] and mask[:bottom].any():
            out.append((image[:bottom], mask[:bottom]))
    return out


@dataclass(frozen=True, eq=False)
class PreparedSection:
    """One section image ready for matching, padded by ``pad`` pixels on every side so a
    template may reach up to ``pad`` pixels beyond the image.

    blurred : (H + 2 pad, W + 2 pad) float32, see :func:`blur`
    near : same shape, float32, 1 where a pixel is occupied or has a point within reach
    total, squares : (H + 2 pad + 1, W + 2 pad + 1) float64 integral images of ``blurred``
    occupied : like ``near``, 1 only where a pixel itself holds a point
    """

    blurred: np.ndarray
    near: np.ndarray
    total: np.ndarray
    squares: np.ndarray
    pad: int
    occupied: np.ndarray | None = None


def prepare_section(image: np.ndarray, pad: int, sigma: float, reach: int = 0, close: bool = False) -> PreparedSection:
    """Blur, pad and integrate one (H, W) uint8 section image; ``reach`` (pixels) is how
    far from a point a pixel still counts as supported (0 = the point's own pixel);
    ``close``: its gaps of a pixel closed first (:func:`closed`; blurred image only)."""
    blurred = cv2.copyMakeBorder(blur(closed(image, close), sigma), pad, pad, pad, pad, cv2.BORDER_CONSTANT, value=0)
    occupied = cv2.copyMakeBorder((image > 0).astype(np.float32), pad, pad, pad, pad, cv2.BORDER_CONSTANT, value=0)
    near = cv2.dilate(occupied, np.ones((2 * reach + 1, 2 * reach + 1), np.uint8)) if reach > 0 else occupied
    total, squares = cv2.integral2(blurred, sdepth=cv2.CV_64F)
    return PreparedSection(blurred, near, total, squares, pad, occupied)


def correlate(section: PreparedSection, template: np.ndarray, min_contrast: float,
              region: tuple[int, int, int, int] | None = None) -> np.ndarray:
    """Scores in [0, 1] of ``template`` at every top-left offset of the padded section.

    region : (r0, r1, c0, c1) top-left offsets to score, end exclusive; None = all, giving
    (H'-h+1, W'-w+1). Subtract ``section.pad`` for image coordinates.
    Windows whose variance is below ``min_contrast`` times the template's score 0: the
    normalized score of a (nearly) empty window is noise, not a match.
    """
    h, w = template.shape
    if region is None:
        region = (0, section.blurred.shape[0] - h + 1, 0, section.blurred.shape[1] - w + 1)
    r0, r1, c0, c1 = region
    image = section.blurred[r0 : r1 + h - 1, c0 : c1 + w - 1]
    scores = cv2.matchTemplate(image, template, cv2.TM_CCOEFF_NORMED)
    np.clip(scores, 0.0, 1.0, out=scores)
    n = float(h * w)

    def window(integral):
        part = integral[r0 : r1 + h, c0 : c1 + w]
        return part[h:, w:] - part[:-h, w:] - part[h:, :-w] + part[:-h, :-w]

    mean = window(section.total) / n
    variance = window(section.squares) / n - mean * mean
    scores[variance < min_contrast * float(template.var())] = 0.0
    return scores


def anchor_reaches(template: Template, config: SegmentConfig) -> tuple[float | None, float | None]:
    """(height, offset) metres around its design anchor where ``template`` is looked for:
    ``anchor_reach`` and ``offset_reach``, narrowed to ``along_reach`` for a class that
    runs along the axis (``along_classes``): it keeps its place in the section all along
    the bridge, where a pier or a wall stands wherever the bridge needs it."""
    height, offset = config.match.anchor_reach, config.match.offset_reach
    if config.match.along_reach is not None and template.class_name in config.match.along_classes:
        height = config.match.along_reach if height is None else min(height, config.match.along_reach)
        offset = config.match.along_reach if offset is None else min(offset, config.match.along_reach)
    return height, offset


def search_region(image: SectionImage, pad: int, template: Template, shape: tuple[int, int],
                  reach: float | None) -> tuple[int, int, int, int]:
    """(r0, r1, c0, c1) top-left offsets (padded image) where a template is looked for:
    within ``reach`` metres of the height of its design anchor when it has one, else
    everywhere. Offsets (and stations in longitudinal sections) are not restricted: one
    template serves both bearings of a pier, both drain pipes, all piers."""
    h, w = shape
    rows, cols = image.image.shape[0] + 2 * pad - h + 1, image.image.shape[1] + 2 * pad - w + 1
    if template.anchor is None or reach is None:
        return 0, rows, 0, cols
    px = image.pixel_size
    steps = int(np.ceil(reach / px))
    _, h_anchor = template.anchor
    row = int(round((image.h0 - h_anchor) / px)) + pad
    r0, r1 = max(row - steps, 0), min(row + steps + 1, rows)
    c0, c1 = 0, cols  # offsets stay free: one template serves mirrored elements
    if r1 <= r0 or c1 <= c0:
        return 0, 0, 0, 0
    return r0, r1, c0, c1


def offset_allowed(image: SectionImage, pad: int, template: Template, width: int,
                   reach: float | None, mirror: bool = True) -> np.ndarray | None:
    """(W + 2 pad - width + 1,) bool over top-left columns of the padded image: within
    ``reach`` metres of the offset of the template's design anchor or of its mirror image
    across the axis (one template serves both bearings of a pier, both drain pipes).
    None = everywhere (no anchor, or ``reach`` None). A road divider is not looked for at
    the guardrails, whatever its look-alike there. ``mirror`` False: the anchor's offset
    only (a sided template, :func:`sided_templates`)."""
    if template.anchor is None or reach is None or image.view != "cross":
        return None
    px = image.pixel_size
    count = image.image.shape[1] + 2 * pad - width + 1
    t_left = image.t0 + (np.arange(count) - pad) * px  # offset of each window's left edge
    t_anchor = template.anchor[0] * 1.0
    t_mirror = -(t_anchor + width * px)
    near = np.abs(t_left - t_anchor) <= reach
    return near | (np.abs(t_left - t_mirror) <= reach) if mirror else near


def mirror_template(template: Template) -> Template:
    """The template flipped left to right across the bridge axis: image, mask and design
    section mirrored, anchor moved to the mirror of its window (offset t -> -t)."""
    width = template.image.shape[1] * template.pixel_size
    anchor = None if template.anchor is None else (-(template.anchor[0] + width), template.anchor[1])
    section = None if template.section is None else tuple(
        tuple(np.column_stack([width - ring[::-1, 0], ring[::-1, 1]]) for ring in polygon)
        for polygon in template.section)
    return replace(template, image=np.fliplr(template.image).copy(), mask=np.fliplr(template.mask).copy(),
                   anchor=anchor, section=section)


def window_side(template: Template) -> int:
    """-1 (left) or 1 (right): the side of the axis a cross-section template's window lies
    on wholly, by its design anchor; 0 when it straddles the axis or has no anchor."""
    if template.view != "cross" or template.anchor is None:
        return 0
    t0 = template.anchor[0]
    t1 = t0 + template.image.shape[1] * template.pixel_size
    return 1 if t0 >= -1e-9 else (-1 if t1 <= 1e-9 else 0)


def is_one_sided(template: Template) -> bool:
    """Whether a cross-section template's window lies wholly on one side of the axis
    (:func:`window_side`) and it stands for elements on both sides: its expected count
    is unknown or at least 2 (a left template of one bearing pair, of both drain pipes)."""
    if template.expected_count is not None and template.expected_count < 2:
        return False
    return window_side(template) != 0


def sided_templates(template: Template) -> list[Template]:
    """[template] or, for a one-sided template (:func:`is_one_sided`), [template for its
    own side, its mirror for the other side], each expecting half the count: an
    asymmetric element (a bearing with the girder web on one side of it) looks mirrored on
    the other side of the axis."""
    if not is_one_sided(template):
        return [template]
    count = None if template.expected_count is None else max(template.expected_count // 2, 1)
    own = replace(template, expected_count=count)
    return [own, mirror_template(own)]


def _ncc_at(section: PreparedSection, template: np.ndarray, row: int, col: int,
            keep: np.ndarray | None = None) -> float:
    """Score of ``template`` at padded (row, col); ``keep`` (h, w) bool limits the
    section window to those pixels (the rest is blanked)."""
    h, w = template.shape
    window = section.blurred[row : row + h, col : col + w]
    if keep is not None and window.shape == keep.shape:
        window = np.where(keep, window, 0.0).astype(np.float32)
    if window.shape != template.shape or window.std() == 0:
        return 0.0
    return float(np.clip(cv2.matchTemplate(window, template, cv2.TM_CCOEFF_NORMED)[0, 0], 0.0, 1.0))


#: an element whose mask covers more than this share of its window has no context to
#: speak of (an abutment wall filling its window): only its margin. A constant, not an
#: option: it says what a template is (contextual or not), which every stage must agree on
_ALL_ELEMENT = 0.75

#: an element whose mask's bounding box covers less than this share of its template
#: window is small: it is seen whole in a section, so most of its outline must have
#: points. A constant, not an option: :func:`is_small` classifies templates for matching,
#: lending and labeling alike, which must not disagree
_SMALL_SHARE = 0.25


def is_small(mask: np.ndarray) -> bool:
    """Whether a template's element, (h, w) bool ``mask`` over its window, is small: its
    bounding box covers less than a quarter of the window, the rest being its context (a
    hollow box girder filling its window is not small, however thin its walls)."""
    rows, cols = np.flatnonzero(mask.any(axis=1)), np.flatnonzero(mask.any(axis=0))
    if len(rows) == 0:
        return False
    box = (rows[-1] - rows[0] + 1) * (cols[-1] - cols[0] + 1)
    return bool(box < _SMALL_SHARE * mask.size)


def element_present(section: PreparedSection, variant: Variant, score: float, row: int, col: int,
                    config: SegmentConfig) -> bool:
    """Whether the element, in its context, is at padded (row, col): points lie near at
    least ``min_support`` of the element's own pixels; a small element (:func:`is_small`)
    also holds points in ``min_small_support`` of its pixels off its context (so a girder
    soffit does not stand in for a bearing under it), or, with ``side_face``, in as much of
    one of its side faces (:func:`side_faces`, the only face a scanner beside a tall pier
    sees); an element running out of the bottom of its window needs points going on below
    it (:func:`_continues`); for a contextual template,
    the element's own outline, compared with the section near its mask, scores at least
    ``min_shape``, and the context alone, compared with the section outside the element's
    mask, scores at least ``min_context`` (an element's look-alike out of its place is not
    the element) unless the mask fills most of the window, the context is only a few
    pixels (:data:`_TELLING_CONTEXT`) or, for a match accepted on its score (> t1), the
    section shows next to nothing where the context lies (:func:`_context_seen`: hidden
    there, not contradicted; an uncertain one still needs its context: with 70 % of every
    element gone, random-0's derived back wall and abutment templates passed on look-alikes
    and lost 0.30 and 0.13)."""
    h, w = variant.element.shape
    near = section.near[row : row + h, col : col + w]
    if near.shape != variant.element.shape:
        return False
    if float((near * variant.element).sum()) < config.match.min_support * float(variant.element.sum()):
        return False
    if variant.foot is not None and not _continues(section, variant, row, col, config):
        return False
    if variant.context is not None and is_small(variant.mask) and variant.own is not None:
        # a small element is seen whole: its own pixels, off the context, hold points
        exact = variant.squeezed and section.occupied is not None
        held = (section.occupied if exact else section.near)[row : row + h, col : col + w]
        if float((held * variant.own).sum()) < config.match.min_small_support * float(variant.own.sum()) and not (
            config.match.side_face and section.occupied is not None and _face_seen(section, variant, row, col, config)
        ):
            return False
    if variant.context is not None:
        if variant.shape is not None and _ncc_at(section, variant.shape, row, col, variant.near_mask) < config.match.min_shape:
            return False
        if variant.mask.mean() > _ALL_ELEMENT or not variant.telling_context:
            return True  # the window is the element and a margin, or a few context pixels: nothing to check
        if score > config.match.t1 and not _context_seen(section, variant, row, col, config):
            return True  # the scan shows next to nothing where the context lies: hidden, not contradicted
        compared = ~variant.mask if variant.compared is None else variant.compared
        return _ncc_at(section, variant.context, row, col, compared) >= config.match.min_context
    return True


def _context_seen(section: PreparedSection, variant: Variant, row: int, col: int, config: SegmentConfig) -> bool:
    """Whether points lie near at least ``min_context_seen`` of the context's occupied
    pixels at padded (row, col): a design wing wall drawn with the road inside it, where
    the survey sees the road from the deck, stands on the embankment where no scanner sees
    the road (box-2cell-check: its walls scored 0.84 there and were refused for a context
    of nothing). Always True for a class along the axis (``along_classes``): an approach
    slab's flat line without the embankment seen beside it fits the deck over the span
    (composite-curved's design approach slab lost 0.42 of its IoU there)."""
    if variant.template.class_name in config.match.along_classes:
        return True  # a slab's flat line is anything's look-alike: its context must be seen
    if variant.context_pixels is None or not variant.context_pixels.any():
        return True
    h, w = variant.context_pixels.shape
    near = section.near[row : row + h, col : col + w]
    if near.shape != variant.context_pixels.shape:
        return True
    return float(near[variant.context_pixels].mean()) >= config.match.min_context_seen


def _continues(section: PreparedSection, variant: Variant, row: int, col: int,
               config: SegmentConfig) -> bool:
    """Whether any point lies within ``continue_reach`` metres below the window, between
    the element's outer foot columns (:func:`foot_columns`) widened by ``element_reach``:
    a pier head goes on into its shaft (however it narrows or leans), an abutment seat
    with only the ground inside its window does not."""
    if config.match.continue_reach is None:
        return True
    h = variant.element.shape[0]
    cols = np.flatnonzero(variant.foot)
    grow = config.pixels(config.match.element_reach)
    c0, c1 = max(col + cols[0] - grow, 0), col + cols[-1] + grow + 1
    band = section.occupied[row + h : row + h + max(config.pixels(config.match.continue_reach), 1), c0:c1]
    if band.shape[0] == 0:
        return True  # the window reaches the image's bottom edge: nothing to look at
    return bool(band.any())


def _face_seen(section: PreparedSection, variant: Variant, row: int, col: int,
               config: SegmentConfig) -> bool:
    """Whether one side face of a small element (:func:`side_faces`) holds points in its
    own pixels (not merely near them) on at least ``min_small_support`` of them."""
    h, w = variant.element.shape
    occupied = section.occupied[row : row + h, col : col + w]
    if occupied.shape != variant.element.shape:
        return False
    return any(float((occupied * face).sum()) >= config.match.min_small_support * float(face.sum()) for face in variant.faces)


def peaks(scores: np.ndarray, shape: tuple[int, int], floor: float, count: int, overlap: float,
          accept=None, max_tries: int = 200):
    """Up to ``count`` (score, row, col) maxima >= ``floor``, each suppressing a window of
    ``overlap`` times the template ``shape`` around it (non-maximum suppression).

    accept : optional predicate (score, row, col) -> bool; a refused maximum suppresses
    only its 3x3 neighbourhood, and at most ``max_tries`` maxima are examined.
    """
    scores = scores.copy()
    reach_r = max(int(shape[0] * overlap), 1)
    reach_c = max(int(shape[1] * overlap), 1)
    found = []
    tries = 0
    while len(found) < count and tries < max_tries:
        tries += 1
        _, best, _, (col, row) = cv2.minMaxLoc(scores)
        if best < floor:
            break
        if accept is not None and not accept(float(best), int(row), int(col)):
            scores[max(row - 1, 0) : row + 2, max(col - 1, 0) : col + 2] = -1.0
            continue
        found.append((float(best), int(row), int(col)))
        scores[max(row - reach_r + 1, 0) : row + reach_r, max(col - reach_c + 1, 0) : col + reach_c] = -1.0
    return found


def refine(section: PreparedSection, variant: Variant, scores: np.ndarray, origin: tuple[int, int],
           row: int, col: int, config: SegmentConfig) -> tuple[int, int]:
    """A small element's match moved by up to ``refine_reach`` metres to where its own
    outline (without its context) fits the section best, among the places where the whole
    template scores within ``refine_drop`` of the match: the context finds the
    neighbourhood, the element fixes the place (a drain pipe under a cantilever whose
    pavement is missing). Other matches are returned unchanged.

    scores : the whole template's scores over the search region; origin : the region's
    top-left offset in the padded section; row, col : the match in ``scores``.
    """
    reach = config.pixels(config.match.refine_reach)
    if reach <= 0 or variant.shape is None or not is_small(variant.mask):
        return row, col
    best, place = -1.0, (row, col)
    top = float(scores[row, col])
    for dr in range(-reach, reach + 1):
        for dc in range(-reach, reach + 1):
            r, c = row + dr, col + dc
            if not (0 <= r < scores.shape[0] and 0 <= c < scores.shape[1]):
                continue
            if scores[r, c] < top - config.match.refine_drop:
                continue
            fit = _ncc_at(section, variant.shape, r + origin[0], c + origin[1], variant.near_mask)
            fit -= 1e-3 * (abs(dr) + abs(dc))  # ties stay nearest the template's own place
            if fit > best:
                best, place = fit, (r, c)
    return place


def match_section(
    section: PreparedSection,
    image: SectionImage,
    index: int,
    template_variants: list[Variant],
    config: SegmentConfig,
) -> list[Match]:
    """Matches (score >= t2) of one template's variants in one prepared section image.

    A template with a design anchor is looked for within ``anchor_reach`` metres of it.
    Rotated/scaled variants are tried only where the template as drawn is not accepted.
    A maximum where the element itself is absent (:func:`element_present`) is passed
    over: the context fits, but that is not a match of the element.
    Candidates of all variants are merged best first; one closer than ``nms_overlap``
    template sizes to a better one (by centre) is dropped. At most ``expected_count``
    (or ``max_matches``; in an elevation, which holds every pier of the bridge, at least one
    per template width) are kept. Rows and columns are in image coordinates.
    """
    template = template_variants[0].template
    cap = template.expected_count or config.match.max_matches
    if template.expected_count is None and image.view == "longitudinal":
        cap = max(cap, image.image.shape[1] // template.image.shape[1])
    pad = section.pad
    candidates = []
    base = [v for v in template_variants if v.rotation == 0.0 and v.scale == 1.0]
    warped = [v for v in template_variants if not (v.rotation == 0.0 and v.scale == 1.0)]
    for variant in base + warped:
        if variant is (warped[0] if warped else None) and candidates and max(c[0] for c in candidates) > config.match.t1:
            break  # the template as drawn is accepted here: no rotation/scale search
        h, w = variant.image.shape
        if h > section.blurred.shape[0] or w > section.blurred.shape[1]:
            continue
        height_reach, offset_reach = anchor_reaches(template, config)
        region = search_region(image, pad, template, (h, w), height_reach)
        if region[1] <= region[0] or region[3] <= region[2]:
            continue
        scores = correlate(section, variant.image, config.match.min_contrast, region)
        allowed = offset_allowed(image, pad, template, w, offset_reach, not variant.sided)
        if allowed is not None:
            scores[:, ~allowed[region[2] : region[2] + scores.shape[1]]] = 0.0

        def accept(score, row, col, variant=variant, region=region):
            return element_present(section, variant, score, row + region[0], col + region[2], config)

        for score, row, col in peaks(scores, (h, w), config.match.t2, cap, config.match.nms_overlap, accept):
            row, col = refine(section, variant, scores, (region[0], region[2]), row, col, config)
            candidates.append((score, row + region[0] - pad, col + region[2] - pad, variant))
    candidates.sort(key=lambda item: -item[0])
    kept: list[tuple[float, int, int, Variant]] = []
    for score, row, col, variant in candidates:
        window = (row, col, variant.image.shape)
        if not any(_windows_overlap(window, (krow, kcol, kvariant.image.shape), config.match.nms_overlap)
                   for _, krow, kcol, kvariant in kept):
            kept.append((score, row, col, variant))
        if len(kept) >= cap:
            break
    return [
        Match(
            image.view, index, template.name, template.class_name, score, row, col, variant.labels,
            variant.rotation, variant.scale, "accepted" if score > config.match.t1 else "uncertain", variant.mask,
        )
        for score, row, col, variant in kept
    ]


def _windows_overlap(a: tuple[int, int, tuple[int, int]], b: tuple[int, int, tuple[int, int]], share: float) -> bool:
    """Whether two windows, each (row, col, (h, w)), lie closer than ``share`` of their
    size, centre to centre on both axes: of two such matches of a template only the
    better is kept."""
    (row_a, col_a, (h_a, w_a)), (row_b, col_b, (h_b, w_b)) = a, b
    return (abs(row_a + h_a / 2.0 - row_b - h_b / 2.0) < share * max(h_a, h_b)
            and abs(col_a + w_a / 2.0 - col_b - w_b / 2.0) < share * max(w_a, w_b))


def track_drift(template_variants: list[Variant], found: dict[int, list[Match]], slicing: Slicing,
                searchable: np.ndarray, prepare: Callable[[int], PreparedSection], config: SegmentConfig) -> int:
    """Follow a cross-section template's matches into the next sections while its element
    drifts away from the design anchor: a flared wing wall moves outwards half a metre in
    each metre-thick section and leaves the ``offset_reach`` window after a few
    (random-9's outer three metres of each wall went unlabeled). Not a class that runs
    along the axis (``along_classes``): it keeps its place, and a road's flat line fits
    anywhere along itself, a drift of nothing.

    From each end of a row of sections where a match was found, the next section is
    searched around that match's window moved on by the drift since the section before
    (each coordinate by at most half its reach), only near that place (no mirror), and as
    long as the place is more than half a reach from the design anchor (or its mirror):
    nearer, the first search has looked already. Each step needs a match of its own
    (score >= t2) that overlaps none there, the nearest to the place. ``found``: section
    -> matches, extended in place; ``searchable``: (K,) bool sections that may be
    searched. Returns the count of (section, template) matchings run.
    """
    template = template_variants[0].template
    height_reach, offset_reach = config.match.anchor_reach, config.match.offset_reach
    if template.anchor is None or height_reach is None or offset_reach is None \
            or template.class_name in config.match.along_classes:
        return 0
    reach = np.array([offset_reach, height_reach])
    width = template.image.shape[1] * template.pixel_size
    designs = [np.array(template.anchor, dtype=float)]
    if not template_variants[0].sided:
        designs.append(np.array([-(template.anchor[0] + width), template.anchor[1]]))

    def corner(match: Match) -> np.ndarray:
        """(t, h) of the match's window's top-left corner, where the anchor would lie."""
        u_min, _, _, h_max = match.bbox(slicing.images[match.section])
        return np.array([u_min, h_max])

    def nearest(matches: list[Match], place: np.ndarray) -> Match | None:
        inside = [m for m in matches if np.all(np.abs(corner(m) - place) <= reach)]
        return min(inside, key=lambda m: float(np.abs(corner(m) - place).sum()), default=None)

    def follow(start: Match, step: int) -> int:
        """Matchings run following ``start`` section by section in direction ``step``."""
        last = corner(start)
        before = nearest(found.get(start.section - step, []), last)
        drift = np.zeros(2) if before is None else last - corner(before)
        runs, j = 0, start.section + step
        while 0 <= j < len(searchable) and searchable[j]:
            place = last + np.clip(drift, -reach / 2, reach / 2)
            if any(np.all(np.abs(place - design) <= reach / 2) for design in designs) \
                    or nearest(found.get(j, []), place) is not None:
                break
            moved = [replace(v, sided=True, template=replace(v.template, anchor=(float(place[0]), float(place[1]))))
                     for v in template_variants]
            runs += 1
            match = nearest(match_section(prepare(j), slicing.images[j], j, moved, config), place)
            if match is None or any(_windows_overlap((match.row, match.col, match.shape),
                                                     (other.row, other.col, other.shape), config.match.nms_overlap)
                                    for other in found.get(j, [])):
                break
            found.setdefault(j, []).append(match)
            drift, last = corner(match) - last, corner(match)
            j += step
        return runs

    return sum(follow(start, step) for step in (-1, 1) for k in sorted(found) for start in list(found[k]))


def section_pad(prepared: list[list[Variant]]) -> int:
    """Padding (pixels) that lets every variant reach half its size beyond the image."""
    return max(max(v.image.shape) // 2 for variants_ in prepared for v in variants_)


def fits_somewhere(template_variants: list[Variant], shape: tuple[int, int]) -> bool:
    """Whether the unwarped template, its blank margin left out, fits in an image of
    ``shape`` (H, W): a derived template keeps a blank row under its element, which may
    lie below a cloud's lowest point (matching pads the sections)."""
    base = next((v for v in template_variants if v.rotation == 0 and v.scale == 1), template_variants[0])
    drawn = (base.template.image > 0) | base.template.mask  # at the template's own pixel size
    rows, cols = np.flatnonzero(drawn.any(axis=1)), np.flatnonzero(drawn.any(axis=0))
    if len(rows) == 0:
        return base.image.shape[0] <= shape[0] and base.image.shape[1] <= shape[1]
    scale = np.array(base.image.shape) / np.array(drawn.shape)
    size = np.ceil(np.array([rows[-1] - rows[0] + 1, cols[-1] - cols[0] + 1]) * scale - 1e-9)
    return bool(size[0] <= shape[0] and size[1] <= shape[1])
