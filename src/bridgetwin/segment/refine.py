"""Label refinement in 3D after the pixel -> point mapping.

A section pixel is ``pixel_size`` wide, so a mask that stops at the ground in the image
still takes the ground points in the pixel row where an abutment or a pier stands on it.
:func:`ground_points` finds the terrain from the lowest points of the cloud and
:func:`drop_ground` gives those points back (unlabeled). Likewise a small element's mask
shares pixels with the lines it touches; :func:`split_lines` gives the line back the
points that lie on it.
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage

from bridgetwin.segment.config import SegmentConfig


def terrain_cells(sth: np.ndarray, cell: float):
    """Lowest height per plan cell.

    sth : (N, 3) float64 station, offset, height, metres (axis frame)
    cell : plan cell edge, metres
    Returns ``(index, lowest)``: (N,) int64 flat cell index of every point and
    (rows, cols) float64 lowest height per cell (+inf where a cell holds no point).
    """
    ij = np.floor((sth[:, :2] - sth[:, :2].min(axis=0)) / cell).astype(np.int64)
    shape = tuple(int(v) for v in ij.max(axis=0) + 1)
    index = ij[:, 0] * shape[1] + ij[:, 1]
    lowest = np.full(shape[0] * shape[1], np.inf)
    np.minimum.at(lowest, index, sth[:, 2])
    return index, lowest.reshape(shape)


def ground_points(sth: np.ndarray, candidates: np.ndarray, config: SegmentConfig) -> np.ndarray:
    """(N,) bool: ``candidates`` points that lie on the terrain.

    The terrain is the lowest point of each ``ground_cell`` plan cell, where that lowest
    point is no more than ``ground_slope * ground_reach`` above the lowest of every cell
    within ``ground_reach`` (the top of a pier or abutment, with nothing scanned below it,
    is not terrain: the ground beside it is much lower). A candidate is on the terrain
    when it lies at most ``ground_clearance`` above its own cell's terrain.
    sth : (N, 3) float64 station, offset, height, metres; candidates : (N,) bool
    """
    out = np.zeros(len(sth), dtype=bool)
    if not candidates.any():
        return out
    index, lowest = terrain_cells(sth, config.ground_cell)
    reach = max(int(round(config.ground_reach / config.ground_cell)), 1)
    finite = np.where(np.isfinite(lowest), lowest, np.inf)
    around = ndimage.minimum_filter(finite, size=2 * reach + 1, mode="constant", cval=np.inf)
    terrain = np.isfinite(finite) & (finite <= around + config.ground_slope * config.ground_reach)
    level = np.where(terrain, finite, -np.inf).ravel()
    chosen = np.flatnonzero(candidates)
    out[chosen] = sth[chosen, 2] <= level[index[chosen]] + config.ground_clearance
    return out


def drop_ground(sth: np.ndarray, label: np.ndarray, classes: dict[int, str], config: SegmentConfig) -> np.ndarray:
    """(N,) bool: points labeled with one of ``ground_classes`` that lie on the terrain
    (:func:`ground_points`); the caller unlabels them. label : (N,) uint8 class ids."""
    ids = [key for key, name in classes.items() if name in config.ground_classes]
    if config.ground_clearance is None or not ids:
        return np.zeros(len(label), dtype=bool)
    return ground_points(sth, np.isin(label, ids), config)


def _runs(line: np.ndarray) -> list[tuple[int, int]]:
    """(start, stop) of the runs of True in a 1D bool array."""
    edges = np.flatnonzero(np.diff(np.concatenate([[0], line.astype(np.int8), [0]])))
    return list(zip(edges[::2].tolist(), edges[1::2].tolist()))


class PixelPoints:
    """The points of every pixel of a view: ``of(flat)`` gives the indices of the points
    in the pixels with those flat indices (``Slicing.flat_index`` convention)."""

    def __init__(self, flat: np.ndarray):
        self.order = np.argsort(flat, kind="stable")
        self.sorted = flat[self.order]

    def of(self, pixels: np.ndarray) -> np.ndarray:
        lo = np.searchsorted(self.sorted, pixels, "left")
        hi = np.searchsorted(self.sorted, pixels, "right")
        if not (hi > lo).any():
            return np.zeros(0, dtype=np.int64)
        return np.concatenate([self.order[a:b] for a, b in zip(lo, hi) if b > a])


def _fit_line(along: np.ndarray, across: np.ndarray) -> tuple[float, float]:
    """(a, b) of across = a + b * along, least squares; b = 0 when ``along`` has no spread."""
    if np.ptp(along) < 1e-6:
        return float(np.median(across)), 0.0
    b, a = np.polyfit(along, across, 1)
    return float(a), float(b)


#: a run of pixels reaching this far out of a small element's mask (and at least as far
#: as its part inside) is a line of the context (as in :func:`match.through_lines`)
_LINE_OUTSIDE = 3


def split_lines(
    label: np.ndarray, uh: np.ndarray, occupied: np.ndarray, match_mask: np.ndarray, origin: tuple[int, int],
    section: int, shape: tuple[int, int], points: PixelPoints, element: int, config: SegmentConfig,
) -> None:
    """Where a straight line of the section (a girder soffit, a deck top, a pier top) runs
    through a small element's mask and on beyond it, give the line back the points of the
    shared pixels that lie on it: within ``line_tolerance`` of the line fitted to its
    points outside the mask. They take the label most common among those outside points
    (a drain pipe hanging 3 cm under a cantilever does not take the soffit's points);
    the other points of those pixels keep their label. Changes ``label`` in place.

    uh : (N, 2) float64 image coordinates of every point (offset or station, height),
        metres; occupied : (H, W) bool section occupancy; match_mask : (h, w) bool mask
        at top-left ``origin`` (row, col); section : slice index; shape : (H, W);
        element : class id of the small element (only its points and unlabeled ones move)
    """
    height, width = shape
    h, w = match_mask.shape
    r0, c0 = origin
    rows = np.arange(max(r0, 0), min(r0 + h, height))
    cols = np.arange(max(c0, 0), min(c0 + w, width))
    if len(rows) == 0 or len(cols) == 0:
        return
    window = occupied[rows[0] : rows[-1] + 1, cols[0] : cols[-1] + 1]
    mask = match_mask[rows[0] - r0 : rows[-1] - r0 + 1, cols[0] - c0 : cols[-1] - c0 + 1]
    base = section * height * width
    for axis in (0, 1):  # 0: rows (lines along the offset), 1: columns (vertical lines)
        grid, grid_mask = (window, mask) if axis == 0 else (window.T, mask.T)
        for line in np.flatnonzero((grid & grid_mask).any(axis=1)):
            for start, stop in _runs(grid[line]):
                inside = grid_mask[line, start:stop]
                if not inside.any() or int((~inside).sum()) < max(_LINE_OUTSIDE, int(inside.sum())):
                    continue
                cells = np.arange(start, stop)
                if axis == 0:
                    r, c = np.full(len(cells), rows[line]), cols[cells]
                else:
                    r, c = rows[cells], np.full(len(cells), cols[line])
                flat = base + r * width + c
                out_points = points.of(flat[~inside])
                in_points = points.of(flat[inside])
                if len(out_points) < 3 or len(in_points) == 0:
                    continue
                along, across = (0, 1) if axis == 0 else (1, 0)
                a, b = _fit_line(uh[out_points, along], uh[out_points, across])
                owner = int(np.bincount(label[out_points]).argmax())
                in_points = in_points[np.isin(label[in_points], (element, 0))]
                on = np.abs(uh[in_points, across] - (a + b * uh[in_points, along])) <= config.line_tolerance
                label[in_points[on]] = owner
