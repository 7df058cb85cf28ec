"""Slice a cloud into sections along the axis and flatten each slice to an image.

Cross-sections are contiguous slabs of station ``s`` (perpendicular to the local tangent,
because ``s`` comes from the curved axis frame), turned at a skewed bridge's ends to the
angle of its abutments (:func:`estimate_skew`); together they hold every point exactly
once. Longitudinal sections are slabs of offset ``t`` around given offsets, unrolled along
the axis: columns are stations. All images of one view share one pixel grid, so a point's
pixel is (section, row, col) and ``flat = (section * H + row) * W + col``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal, NamedTuple

import numpy as np

from bridgetwin.axis.frame import AxisFrame
from bridgetwin.core.errors import ParameterError, SegmentationError
from bridgetwin.core.types import SectionImage
from bridgetwin.segment.config import SegmentConfig


@dataclass(frozen=True, eq=False)
class Slicing:
    """Points assigned to the slices of one view and to pixels of their images.

    view : "cross" (columns are offset t) or "longitudinal" (columns are station s)
    centres : (K,) float64, metres; station (cross) or offset (longitudinal) of each slice
    thickness : slice thickness, metres
    section : (N,) int32, slice of each point; -1 = in no slice (longitudinal only)
    row, col : (N,) int32, pixel of each point in its image; -1 where outside the image
    stack : (K, H, W) uint8 occupancy images, 255 = at least one point
    images : K :class:`SectionImage` views on ``stack``
    """

    view: Literal["cross", "longitudinal"]
    centres: np.ndarray
    thickness: float
    section: np.ndarray
    row: np.ndarray
    col: np.ndarray
    stack: np.ndarray
    images: tuple[SectionImage, ...]

    @property
    def shape(self) -> tuple[int, int]:
        return self.stack.shape[1], self.stack.shape[2]

    def flat_index(self) -> np.ndarray:
        """(N,) int64 index of each point's pixel in ``stack.ravel()``; -1 = none."""
        h, w = self.shape
        inside = (self.section >= 0) & (self.row >= 0) & (self.col >= 0)
        flat = (self.section.astype(np.int64) * h + self.row) * w + self.col
        return np.where(inside, flat, -1)

    def points_of(self, index: int) -> np.ndarray:
        """(M,) int64 indices of the points in slice ``index``."""
        return np.flatnonzero(self.section == index)


class SectionSkew(NamedTuple):
    """The angle of the cross-sections to the axis normal, degrees (positive: the right
    side, offset t > 0, further along), ``degrees[0]`` up to ``stations[0]`` and
    ``degrees[1]`` from ``stations[1]`` on, linear in between."""

    stations: tuple[float, float]
    degrees: tuple[float, float]

    def shear(self, sth: np.ndarray) -> np.ndarray:
        """(N, 3) ``sth`` with each station moved to where its skewed section meets the
        axis: s - tan(angle) t. A section of one sheared station is a skewed plane.
        Square sections: ``sth`` itself."""
        if not any(self.degrees):
            return sth
        angle = np.interp(sth[:, 0], self.stations, self.degrees)
        out = np.array(sth, dtype=np.float64, copy=True)
        out[:, 0] -= np.tan(np.radians(angle)) * sth[:, 1]
        return out

    def record(self) -> dict:
        """The skew as ``matching.json`` keeps it."""
        return {"stations": list(self.stations), "degrees": list(self.degrees)}

    @classmethod
    def from_record(cls, record: dict | None) -> SectionSkew:
        """The skew of a :meth:`record`; square for a folder written before skews were."""
        if not record:
            return NO_SKEW
        return cls(tuple(map(float, record["stations"])), tuple(map(float, record["degrees"])))


NO_SKEW = SectionSkew((0.0, 1.0), (0.0, 0.0))


def estimate_skew(sth: np.ndarray, span: tuple[float, float], config: SegmentConfig) -> SectionSkew:
    """The skew of the bridge's ends: at each end of ``span`` (the axis's first and last
    station), the angle that lines up the vertical faces within ``skew_reach`` of it.

    A plan cell whose points stand on at least ``skew_levels`` levels of a pixel's height
    is a face (an abutment's front, a back wall, a wing wall, a pier); a deck, seen on
    top and below, stands on two or three. The angle whose sections gather those cells
    into the fewest stations wins (the sum of squared cells per pixel of sheared
    station, against the square sections), if it gathers them ``skew_min_gain`` times as
    well and is ``skew_min_deg`` or more; else the end is square. Faces along the axis
    (walls, parapets) are as spread at every angle and do not vote.
    """
    section = config.section
    if section.skew_deg is not None:
        return SectionSkew(span, (float(section.skew_deg[0]), float(section.skew_deg[1])))
    reach = min(section.skew_reach, (span[1] - span[0]) / 2)
    ends = (span[0] + reach, span[1] - reach)
    s = sth[:, 0]
    degrees = tuple(
        _end_skew(sth[near], config)
        for near in ((s <= ends[0]) & (s >= span[0] - reach), (s >= ends[1]) & (s <= span[1] + reach))
    )
    return SectionSkew(ends if ends[1] > ends[0] else (ends[0], ends[0] + 1.0), degrees)


#: metres of offset and height from the axis within which faces are looked for (a wide
#: deck, a tall pier; not a far-off stray point, whose cell index would overflow)
_FACE_BAND = (50.0, 150.0)
#: fewer face cells than this (two metres of a face) tell no angle
_MIN_FACE_CELLS = 20


def _end_skew(sth: np.ndarray, config: SegmentConfig) -> float:
    section = config.section
    band = (np.abs(sth[:, 1]) <= _FACE_BAND[0]) & (np.abs(sth[:, 2]) <= _FACE_BAND[1])
    cells = _face_cells(sth[band], section.pixel_size, section.skew_levels)
    if len(cells) < _MIN_FACE_CELLS:
        return 0.0
    angles = np.arange(-section.skew_max_deg, section.skew_max_deg + 0.25, 0.5)
    gathered = np.array([_gathered(cells, angle, section.pixel_size) for angle in angles])
    best = int(np.argmax(gathered))
    square = _gathered(cells, 0.0, section.pixel_size)
    if abs(angles[best]) < section.skew_min_deg or gathered[best] < section.skew_min_gain * square:
        return 0.0
    return float(angles[best])


def _face_cells(sth: np.ndarray, pixel: float, levels: int) -> np.ndarray:
    """(M, 2) float64 (s, t) centres of the plan cells whose points stand on at least
    ``levels`` distinct heights of one ``pixel``."""
    if len(sth) == 0:
        return np.zeros((0, 2))
    cell = np.floor(sth / pixel).astype(np.int64)
    cell -= cell.min(axis=0)
    size = cell.max(axis=0) + 1
    column = cell[:, 0] * size[1] + cell[:, 1]
    stacked = np.unique(column * size[2] + cell[:, 2]) // size[2]
    columns, counts = np.unique(stacked, return_counts=True)
    faces = columns[counts >= levels]
    return np.column_stack([faces // size[1], faces % size[1]]).astype(np.float64) * pixel


def _gathered(cells: np.ndarray, angle: float, pixel: float) -> float:
    station = cells[:, 0] - np.tan(np.radians(angle)) * cells[:, 1]
    counts = np.bincount(np.floor((station - station.min()) / pixel).astype(np.int64)).astype(np.float64)
    return float(np.square(counts).sum())


def auto_thickness(frame: AxisFrame, config: SegmentConfig) -> float:
    """Cross-section thickness, metres: thin enough that the sagitta of the tightest
    curve over one slice stays below a pixel (d = sqrt(8 R px)), within the config bounds.

    The upper bound (1 m by default) keeps slices thinner than the smallest element along
    the axis (bearings, pier heads), so an element is never smeared across a whole slice.
    """
    if config.section.thickness is not None:
        return float(config.section.thickness)
    angle = np.unwrap(np.arctan2(frame.tangents[:, 1], frame.tangents[:, 0]))
    if len(angle) > 2:
        curvature = np.abs(np.gradient(angle, frame.stations))
        kernel = max(int(10.0 / max(frame.stations[1] - frame.stations[0], 1e-6)), 1)
        curvature = np.convolve(curvature, np.ones(kernel) / kernel, mode="same")
        kappa = float(curvature.max())
    else:
        kappa = 0.0
    limit = np.inf if kappa < 1e-9 else np.sqrt(8.0 * config.section.pixel_size / kappa)
    return float(np.clip(limit, config.section.min_thickness, config.section.max_thickness))


def _extent(values: np.ndarray, pixel_size: float, max_side: int) -> tuple[float, float]:
    lo, hi = float(values.min()), float(values.max())
    if (hi - lo) / pixel_size + 1 > max_side:
        lo, hi = (float(v) for v in np.quantile(values, [0.001, 0.999]))
        if (hi - lo) / pixel_size + 1 > max_side:
            middle = 0.5 * (lo + hi)
            lo, hi = middle - 0.5 * max_side * pixel_size, middle + 0.5 * (max_side - 2) * pixel_size
    return lo, hi


def check_stack_size(count: int, height: int, width: int, config: SegmentConfig,
                     length: float | None = None) -> None:
    """Refuse ``count`` section images of ``height`` x ``width`` pixels before they are
    allocated when they would take more than ``config.section.max_stack_bytes``. length :
    metres along the axis the cross-sections span, named in the message (a stray point
    far beyond the bridge makes them many)."""
    size = float(count) * float(height) * float(width)
    if size > config.section.max_stack_bytes:
        stretch = "" if length is None else (
            f"; they span {length:,.0f} m along the axis: if a stray point stretches the cloud, crop it "
            "to the bridge (bridgetwin prepare --crop-box), else")
        raise ParameterError(
            f"segment: {count:,} sections of {height:,} x {width:,} px would take {size / 2**30:,.1f} GiB, "
            f"more than max_stack_bytes ({config.section.max_stack_bytes / 2**30:g} GiB){stretch or ';'} raise "
            f"pixel_size (now {config.section.pixel_size:g} m) or the section thickness"
        )


def _rasterize(
    section: np.ndarray,
    u: np.ndarray,
    h: np.ndarray,
    count: int,
    config: SegmentConfig,
    u_range: tuple[float, float] | None = None,
    length: float | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, float, float]:
    """Pixels of (u, h) on a grid shared by ``count`` slices; returns row, col, stack, u0, h0.
    u_range : (min, max) of u the images cover, metres; None = the points' extent, within
    ``max_image_side``; length : metres along the axis that cross-sections span (for the
    message of :func:`check_stack_size`)."""
    px = config.section.pixel_size
    chosen = section >= 0
    if not chosen.any():
        raise SegmentationError("segment: no point lies in any section; check the axis")
    u_lo, u_hi = _extent(u[chosen], px, config.section.max_image_side) if u_range is None else u_range
    h_lo, h_hi = _extent(h[chosen], px, config.section.max_image_side)
    u0 = np.floor(u_lo / px) * px
    h0 = np.ceil(h_hi / px) * px
    if h0 == h_hi:
        h0 += px
    width = int(np.floor((u_hi - u0) / px)) + 1
    height = int(np.floor((h0 - h_lo) / px)) + 1
    col = np.floor((u - u0) / px).astype(np.int64)
    row = np.floor((h0 - h) / px).astype(np.int64)
    inside = chosen & (row >= 0) & (row < height) & (col >= 0) & (col < width)
    check_stack_size(count, height, width, config, length)
    stack = np.zeros((count, height, width), dtype=np.uint8)
    stack[section[inside], row[inside], col[inside]] = 255
    row = np.where(inside, row, -1).astype(np.int32)
    col = np.where(inside, col, -1).astype(np.int32)
    return row, col, stack, float(u0), float(h0)


def cross_sections(sth: np.ndarray, thickness: float, config: SegmentConfig) -> Slicing:
    """Contiguous cross-sections covering every point.

    sth : (N, 3) float64 station, offset, height of the points, metres (axis frame)
    thickness : slab thickness along the axis, metres
    """
    s = sth[:, 0]
    origin = config.section.origin
    start = origin + np.floor((s.min() - origin) / thickness) * thickness
    count = int(np.floor((s.max() - start) / thickness)) + 1
    length = count * thickness
    check_stack_size(count, 1, 1, config, length)
    section = np.floor((s - start) / thickness).astype(np.int64)
    centres = start + (np.arange(count) + 0.5) * thickness
    row, col, stack, t0, h0 = _rasterize(section, sth[:, 1], sth[:, 2], count, config, length=length)
    images = tuple(
        SectionImage(stack[k], config.section.pixel_size, t0, h0, float(centres[k]), thickness, "cross")
        for k in range(count)
    )
    return Slicing("cross", centres, thickness, section.astype(np.int32), row, col, stack, images)


def longitudinal_sections(sth: np.ndarray, offsets, config: SegmentConfig,
                          stations: tuple[float, float] | None = None) -> Slicing:
    """Unrolled elevations: for each offset, the points within half the slab width of it.

    Columns are stations (``SectionImage.t0`` holds the station of column 0 and
    ``SectionImage.station`` the slab's offset). A point near two offsets goes to the
    nearer one; a point near none is in no slice (section -1).
    stations : (first, last) station the elevations span, metres (the whole bridge, however
        long: ``max_image_side`` limits only their height); None = the points' extent
    """
    offsets = np.asarray(sorted(float(o) for o in offsets), dtype=np.float64)
    if len(offsets) == 0:
        raise SegmentationError("segment: longitudinal sections need at least one offset")
    half = 0.5 * config.section.longitudinal_thickness
    distance = np.abs(sth[:, 1:2] - offsets[None, :])
    nearest = np.argmin(distance, axis=1)
    section = np.where(distance[np.arange(len(sth)), nearest] < half, nearest, -1)
    if stations is not None:
        section = np.where((sth[:, 0] >= stations[0]) & (sth[:, 0] <= stations[1]), section, -1)
    row, col, stack, s0, h0 = _rasterize(section, sth[:, 0], sth[:, 2], len(offsets), config, stations)
    images = tuple(
        SectionImage(
            stack[k], config.section.pixel_size, s0, h0, float(offsets[k]), config.section.longitudinal_thickness,
            "longitudinal",
        )
        for k in range(len(offsets))
    )
    return Slicing(
        "longitudinal", offsets, config.section.longitudinal_thickness, section.astype(np.int32), row, col,
        stack, images,
    )
