"""Label refinement in 3D after the pixel -> point mapping.

A section pixel is ``pixel_size`` wide, so a mask that stops at the ground in the image
still takes the ground points in the pixel row where an abutment or a pier stands on it.
:func:`ground_points` finds the terrain from the lowest points of the cloud and
:func:`drop_ground` gives those points back (unlabeled). Likewise a small element's mask
shares pixels with the lines it touches; :func:`split_lines` gives the line back the
points that lie on it, :func:`split_slopes` does the same for a sloped face running out of
the mask (a girder web's foot over a bearing), and :func:`split_feet` gives an element
standing on a surface the points of its foot above that surface. :func:`split_depth`
splits across the slab where a wall's mask fills the image of the slice in which the
girder ends.

The splits read one view's points and settings from a :class:`SplitContext` (built once
per view by :func:`split_context`) and return the label changes they make as a
:class:`Change`; the caller applies them. They never write to the labels they are given.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from functools import cached_property

import cv2
import numpy as np
from scipy import ndimage
from scipy.spatial import cKDTree

from bridgetwin.segment.config import SegmentConfig
from bridgetwin.segment.match import Match, line_runs
from bridgetwin.segment.sections import Slicing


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


def ground_points(sth: np.ndarray, candidates: np.ndarray, config: SegmentConfig,
                  terrain: Terrain | None = None) -> np.ndarray:
    """(N,) bool: ``candidates`` points that lie on the terrain.

    The terrain is the lowest point of each ``ground_cell`` plan cell, where that lowest
    point is no more than ``ground_slope * ground_reach`` above the lowest of every cell
    within ``ground_reach`` (the top of a pier or abutment, with nothing scanned below it,
    is not terrain: the ground beside it is much lower). A candidate is on the terrain
    when it lies at most ``ground_clearance`` above its own cell's terrain, or above that
    of a neighbouring terrain cell up the slope (at most ``ground_step`` higher: a cell of
    an embankment's slope spans the rise to the next one); with ``ground_clearance`` None
    no point is.
    sth : (N, 3) float64 station, offset, height, metres; candidates : (N,) bool;
    terrain : :func:`terrain_of` these points, when the caller has it
    """
    out = np.zeros(len(sth), dtype=bool)
    if config.ground.ground_clearance is None or not candidates.any():
        return out
    terrain = terrain if terrain is not None else terrain_of(sth, config)
    chosen = np.flatnonzero(candidates)
    out[chosen] = sth[chosen, 2] <= terrain.level.ravel()[terrain.index[chosen]] + config.ground.ground_clearance
    return out


def _slope_level(lowest: np.ndarray, terrain: np.ndarray, step: float | None) -> np.ndarray:
    """(rows, cols) float64 the terrain's height in each terrain cell (-inf elsewhere): its
    lowest point, or the highest of its 8-neighbouring terrain cells' that is at most
    ``step`` above it (None: its own only). A wall standing on the terrain is not climbed:
    its top lies more than a step above its foot."""
    own = np.where(terrain, lowest, -np.inf)
    if step is None:
        return own
    level = own.copy()
    padded = np.pad(own, 1, constant_values=-np.inf)
    rows, cols = own.shape
    for dr in (-1, 0, 1):
        for dc in (-1, 0, 1):
            near = padded[1 + dr : 1 + dr + rows, 1 + dc : 1 + dc + cols]
            up = terrain & (near <= own + step)
            level = np.where(up, np.maximum(level, near), level)
    return level


@dataclass(frozen=True)
class Terrain:
    """The terrain under a cloud in plan cells of ``ground_cell``.

    index : (N,) int64 every point's flat cell index (:func:`terrain_cells`)
    lowest : (rows, cols) float64 lowest height per cell, metres (+inf = empty)
    cells : (rows, cols) bool the terrain cells (:func:`ground_points`)
    level : (rows, cols) float64 the terrain's height in them, a step up the slope
        included (:func:`_slope_level`); -inf elsewhere
    origin : (2,) float64 station and offset of cell (0, 0)'s corner, metres
    cell : cell edge, metres
    """

    index: np.ndarray
    lowest: np.ndarray
    cells: np.ndarray
    level: np.ndarray
    origin: np.ndarray
    cell: float

    def highest_under(self, station: float, t_lo: float, t_hi: float) -> float:
        """The highest terrain level in the plan cells at ``station`` from offset ``t_lo``
        to ``t_hi``, metres; -inf where none of them is terrain."""
        rows, cols = self.level.shape
        i = int(np.floor((station - self.origin[0]) / self.cell))
        j0 = max(int(np.floor((t_lo - self.origin[1]) / self.cell)), 0)
        j1 = min(int(np.floor((t_hi - self.origin[1]) / self.cell)), cols - 1)
        if not 0 <= i < rows or j1 < j0:
            return -np.inf
        return float(self.level[i, j0 : j1 + 1].max())


def terrain_of(sth: np.ndarray, config: SegmentConfig) -> Terrain:
    """The :class:`Terrain` of the points ``sth`` (N, 3), station, offset, height."""
    index, lowest = terrain_cells(sth, config.ground.ground_cell)
    reach = max(int(round(config.ground.ground_reach / config.ground.ground_cell)), 1)
    around = ndimage.minimum_filter(lowest, size=2 * reach + 1, mode="constant", cval=np.inf)
    seeds = np.isfinite(lowest) & (lowest <= around + config.ground.ground_slope * config.ground.ground_reach)
    cells = grow_terrain(lowest, seeds, config.ground.ground_step)
    return Terrain(index, lowest, cells, _slope_level(lowest, cells, config.ground.ground_step),
                   sth[:, :2].min(axis=0), config.ground.ground_cell)


def span_ends(terrain: Terrain, clearance: float, half_width: float = 1.0) -> tuple[float, float] | None:
    """(first, last) station, metres, of the terrain rows holding points near the axis
    (within ``half_width`` of it) whose ground there lies more than ``clearance`` below
    it, or is no terrain at all (nothing seen under the deck): the deck over its valley,
    between the embankments; None when there is no such row."""
    rows, cols = terrain.level.shape
    t = terrain.origin[1] + (np.arange(cols) + 0.5) * terrain.cell
    near = np.abs(t) <= half_width
    if not near.any():
        return None
    seen = terrain.lowest[:, near]
    ground = terrain.level[:, near].max(axis=1)  # -inf where no cell near the axis is terrain
    below = (ground < -clearance) & np.isfinite(seen).any(axis=1)
    if not below.any():
        return None
    first, last = np.flatnonzero(below)[[0, -1]]
    return (float(terrain.origin[0] + first * terrain.cell), float(terrain.origin[0] + (last + 1) * terrain.cell))


def off_the_ground(matches: list[Match], kept: np.ndarray, images: tuple, terrain: Terrain | None,
                   config: SegmentConfig) -> np.ndarray:
    """(len(matches),) bool: kept cross-section matches of a class lying on the ground
    (``match.lying_classes``) whose element's bottom lies more than ``match.lying_reach``
    above the highest terrain under it (:meth:`Terrain.highest_under`, at the section's
    station over the element's offsets). images : the cross-sections' SectionImages."""
    out = np.zeros(len(matches), dtype=bool)
    lying = set(config.match.lying_classes)
    if terrain is None or config.match.lying_reach is None or not lying:
        return out
    for i, (match, keep) in enumerate(zip(matches, kept)):
        if not keep or match.view != "cross" or match.class_name not in lying or not match.mask.any():
            continue
        image = images[match.section]
        px = image.pixel_size
        columns = np.flatnonzero(match.mask.any(axis=0))
        bottom = image.h0 - (match.row + int(np.flatnonzero(match.mask.any(axis=1)).max()) + 1) * px
        t_lo = image.t0 + (match.col + int(columns[0])) * px
        t_hi = image.t0 + (match.col + int(columns[-1]) + 1) * px
        ground = terrain.highest_under(image.station, t_lo, t_hi)
        out[i] = np.isfinite(ground) and bottom > ground + config.match.lying_reach
    return out


def open_road(sth: np.ndarray, config: SegmentConfig, terrain: Terrain | None = None) -> np.ndarray:
    """(N,) bool: the points in stations (rows of ``ground_cell`` plan cells along the
    axis) where the terrain climbs onto the road's level (within the half height of
    ``deck_band`` of the axis) from below it, by no more than ``ground_step`` from one
    cell to the next: the road on an embankment beyond the bridge, whose edges run down
    its slopes. Between the wing walls the road's edge drops by a wall's height: there
    the road is the approach slab. All False with ``ground_step`` None. terrain :
    :func:`terrain_of` these points, when the caller has it."""
    if config.ground.ground_step is None or len(sth) == 0:
        return np.zeros(len(sth), dtype=bool)
    terrain = terrain if terrain is not None else terrain_of(sth, config)
    lowest, band = terrain.lowest, config.section.deck_band[1]
    road = terrain.cells & (np.abs(lowest) <= band)
    below = np.where(terrain.cells & (lowest < -band), lowest, -np.inf)
    ring = np.ones((3, 3), dtype=bool)
    highest_below = ndimage.maximum_filter(below, footprint=ring, mode="constant", cval=-np.inf)
    entry = road & (lowest <= highest_below + config.ground.ground_step)
    rows = entry.any(axis=1)
    return rows[terrain.index // lowest.shape[1]]


def grow_terrain(lowest: np.ndarray, terrain: np.ndarray, step: float | None) -> np.ndarray:
    """(rows, cols) bool: ``terrain`` cells grown over every cell whose lowest point lies at
    most ``step`` metres above an 8-neighbouring terrain cell's, repeatedly: the ground
    rising steeply towards an abutment (an embankment) is terrain all the way up, while a
    support top stays apart (its vertical faces rise more than a step within one cell).
    lowest : (rows, cols) float64 lowest height per cell, metres (+inf = empty);
    terrain : (rows, cols) bool seed cells; step : None = no growing."""
    if step is None:
        return terrain
    grown = terrain.copy()
    ring = np.ones((3, 3), dtype=bool)
    while True:
        edge = ndimage.binary_dilation(grown, ring) & ~grown & np.isfinite(lowest)
        if not edge.any():
            return grown
        highest = ndimage.maximum_filter(np.where(grown, lowest, -np.inf), footprint=ring, mode="constant",
                                         cval=-np.inf)
        new = edge & (lowest <= highest + step)
        if not new.any():
            return grown
        grown |= new


def drop_ground(sth: np.ndarray, label: np.ndarray, classes: dict[int, str], config: SegmentConfig,
                terrain: Terrain | None = None) -> np.ndarray:
    """(N,) bool: points labeled with one of ``ground_classes`` that lie on the terrain
    (:func:`ground_points`); the caller unlabels them. At the road's level (within
    ``deck_band``'s half height of the axis) only those at an element's foot
    (:func:`rises_above`) or on the open road (:func:`open_road`) count: an approach slab's
    top is the road between the wing walls, a wing wall's top lies level with the
    embankment; the road beyond the walls, on the embankment, is ground. label : (N,)
    uint8 class ids; terrain : :func:`terrain_of` these points, when the caller has it."""
    ids = [key for key, name in classes.items() if name in config.ground.ground_classes]
    if not ids:
        return np.zeros(len(label), dtype=bool)
    candidates = np.isin(label, ids)
    if terrain is None and candidates.any() and config.ground.ground_clearance is not None:
        terrain = terrain_of(sth, config)
    out = ground_points(sth, candidates, config, terrain)
    if config.ground.ground_rise is None:
        return out
    # at the road's level (the axis runs on the deck top) the terrain is the road's own
    # structure: an element's top there stays the element unless the element rises above it
    road = out & (np.abs(sth[:, 2]) <= config.section.deck_band[1])
    if road.any():
        road &= ~open_road(sth, config, terrain)
    for key in ids:
        mine = label == key
        if (road & mine).any():
            top = road[mine] & ~rises_above(sth[mine], road[mine], config.ground.ground_cell, config.ground.ground_rise,
                                            config.ground.ground_rise_reach)
            out[np.flatnonzero(mine)[top]] = False
    return out


def rises_above(sth: np.ndarray, chosen: np.ndarray, cell: float, rise: float, reach: float) -> np.ndarray:
    """(n,) bool: the ``chosen`` points of one element class above which the class goes on
    up by more than ``rise`` metres within ``reach`` metres around them (in plan cells of
    ``cell``): the foot of a pier or a wall, where its mask took the ground it stands on
    (up to a slice's thickness in front of a wall seen face-on). Where nothing of the
    class rises above, the point on the terrain is the element's own top: an approach slab
    lying in the road, the top of a back wall or a wing wall level with the embankment
    behind it (the terrain grows over them from the road).

    sth : (n, 3) float64 station, offset, height of the class's points, metres
    chosen : (n,) bool the points to test
    """
    index, _ = terrain_cells(sth, cell)
    ij = np.floor((sth[:, :2] - sth[:, :2].min(axis=0)) / cell).astype(np.int64)
    shape = tuple(int(v) for v in ij.max(axis=0) + 1)
    highest = np.full(shape[0] * shape[1], -np.inf)
    np.maximum.at(highest, index, sth[:, 2])
    size = 2 * max(int(round(reach / cell)), 1) + 1
    around = ndimage.maximum_filter(highest.reshape(shape), size=size, mode="constant", cval=-np.inf).ravel()
    return chosen & (around[index] > sth[:, 2] + rise)


class PixelPoints:
    """The points of every pixel of a view: ``of(flat)`` gives the indices of the points
    in the pixels with those flat indices (``Slicing.flat_index`` convention). The points
    are sorted by pixel on the first call (a view without small elements never needs it)."""

    def __init__(self, flat: np.ndarray):
        self.flat = flat

    @cached_property
    def order(self) -> np.ndarray:
        return np.argsort(self.flat, kind="stable")

    @cached_property
    def sorted(self) -> np.ndarray:
        return self.flat[self.order]

    def of(self, pixels: np.ndarray) -> np.ndarray:
        lo = np.searchsorted(self.sorted, pixels, "left")
        counts = np.searchsorted(self.sorted, pixels, "right") - lo
        if not counts.any():
            return np.zeros(0, dtype=np.int64)
        # the runs lo[k] .. lo[k] + counts[k] of every pixel, end to end
        starts = np.repeat(lo - np.cumsum(counts) + counts, counts)
        return self.order[starts + np.arange(int(counts.sum()))]


@dataclass(frozen=True, eq=False)
class Change:
    """New labels for some points, what a split returns: the points ``index`` (n,) int64,
    sorted and unique, take the class ids ``label`` (n,) uint8.

    >>> change = Change.to(np.array([4, 1]), 7).then(Change.to(np.array([4]), 2))
    >>> change.index.tolist(), change.label.tolist()
    ([1, 4], [7, 2])
    >>> label = np.zeros(6, np.uint8); change.apply(label); label.tolist()
    [0, 7, 0, 0, 2, 0]
    """

    index: np.ndarray
    label: np.ndarray

    @classmethod
    def of(cls, index: np.ndarray, label: np.ndarray) -> Change:
        """The changes ``index`` (n,) -> ``label`` (n,); of a point listed twice the later entry counts."""
        order = np.argsort(index, kind="stable")
        index, label = np.asarray(index, dtype=np.int64)[order], np.asarray(label, dtype=np.uint8)[order]
        last = np.ones(len(index), dtype=bool)
        last[:-1] = index[1:] != index[:-1]
        return cls(index[last], label[last])

    @classmethod
    def to(cls, index: np.ndarray, label: int) -> Change:
        """The points ``index`` (n,) all take class ``label``."""
        return cls.of(index, np.full(len(index), label, dtype=np.uint8))

    @classmethod
    def between(cls, before: np.ndarray, after: np.ndarray) -> Change:
        """The changes that turn labels ``before`` (N,) into ``after`` (N,)."""
        index = np.flatnonzero(before != after)
        return cls(index, after[index].astype(np.uint8))

    @classmethod
    def none(cls) -> Change:
        return cls(np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.uint8))

    def __len__(self) -> int:
        return len(self.index)

    def then(self, later: Change) -> Change:
        """These changes followed by ``later`` (which wins where both move a point)."""
        if not len(later):
            return self
        if not len(self):
            return later
        return Change.of(np.concatenate([self.index, later.index]), np.concatenate([self.label, later.label]))

    def apply(self, label: np.ndarray) -> None:
        """Write the changes into ``label`` (N,) uint8, in place (the caller's step)."""
        label[self.index] = self.label

    def over(self, label: np.ndarray) -> Relabeled:
        """``label`` (N,) as it reads after these changes, without writing to it."""
        return Relabeled(label, self)


@dataclass(frozen=True, eq=False)
class Relabeled:
    """Read-only labels ``base`` (N,) uint8 with a :class:`Change` laid over them:
    ``relabeled[index]`` gives the labels of the points ``index`` after the change (a split
    made of several runs reads what the runs before it moved)."""

    base: np.ndarray
    change: Change

    def __getitem__(self, index: np.ndarray) -> np.ndarray:
        out = self.base[index]
        if len(self.change) and len(out):
            at = np.minimum(np.searchsorted(self.change.index, index), len(self.change) - 1)
            hit = self.change.index[at] == index
            out = out.copy()
            out[hit] = self.change.label[at[hit]]
        return out


@dataclass(frozen=True, eq=False)
class SplitContext:
    """What the line, foot and face splits of one view read, built once per view by
    :func:`split_context`.

    uh : (N, 2) float64 image coordinates of every point (offset or station, height), metres
    depth : (N,) float64 coordinate across the slab (station or offset), metres, so a line
        is a plane; None = lines in the section only (and no face or depth split)
    section : (N,) int slice of each point (-1 = none)
    stack : (K, H, W) uint8 section images, occupied > 0
    points : the points of every pixel of the view
    line_tolerance, line_reclaim, foot_tolerance, depth_tolerance : from
        :class:`~bridgetwin.segment.config.SegmentConfig` (metres; None = that split off)
    foot_reach : metres (None = no foot split); foot_pixels : the same in whole pixels
    pixel : the section images' pixel size, metres
    """

    uh: np.ndarray
    depth: np.ndarray | None
    section: np.ndarray
    stack: np.ndarray
    points: PixelPoints
    line_tolerance: float | None
    line_reclaim: bool
    foot_reach: float | None
    foot_pixels: int
    foot_tolerance: float
    depth_tolerance: float | None
    pixel: float

    @property
    def shape(self) -> tuple[int, int]:
        """(H, W) of the section images."""
        return self.stack.shape[1], self.stack.shape[2]

    def occupied(self, section: int) -> np.ndarray:
        """(H, W) bool occupancy of slice ``section``."""
        return self.stack[section] > 0

    def depth_of(self, index: np.ndarray) -> np.ndarray | None:
        """(n,) depth across the slab of the points ``index``; None without depth."""
        return None if self.depth is None else self.depth[index]

    def xyz(self, index: np.ndarray) -> np.ndarray:
        """(n, 3) image coordinates and depth of the points ``index`` (:func:`_points3d`)."""
        return _points3d(self.uh, self.depth, index)


def split_context(slicing: Slicing, uh: np.ndarray, depth: np.ndarray | None, config: SegmentConfig) -> SplitContext:
    """The :class:`SplitContext` of one view: its slicing's points and images, the points'
    image coordinates ``uh`` (N, 2) and ``depth`` (N,) across the slab (metres, None =
    none), and the split settings of ``config`` (the one place the splits read it)."""
    return SplitContext(
        uh=uh, depth=depth, section=slicing.section, stack=slicing.stack, points=PixelPoints(slicing.flat_index()),
        line_tolerance=config.split.line_tolerance, line_reclaim=config.split.line_reclaim, foot_reach=config.split.foot_reach,
        foot_pixels=0 if config.split.foot_reach is None else config.pixels(config.split.foot_reach),
        foot_tolerance=config.split.foot_tolerance, depth_tolerance=config.split.depth_tolerance,
        pixel=config.section.pixel_size,
    )


def _fit_line(along: np.ndarray, across: np.ndarray, depth: np.ndarray | None = None) -> np.ndarray:
    """(3,) coefficients (a, b, c) of
    across = a + b * along + c * depth, least squares: a line in the section, or a plane
    when ``depth`` (the coordinate across the slab) is given (a girder soffit on a grade
    rises within a slice); b or c = 0 where that coordinate has no spread."""
    depth = np.zeros_like(along) if depth is None else depth
    centred = [v - v.mean() for v in (along, depth)]
    usable = [np.ptp(v) >= 1e-6 for v in centred]
    design = np.column_stack([v for v, ok in zip(centred, usable) if ok] or [np.zeros_like(along)])
    solved = np.linalg.lstsq(design, across - across.mean(), rcond=None)[0] if any(usable) else np.zeros(1)
    slopes = np.zeros(2)
    slopes[np.flatnonzero(usable)] = solved[: int(sum(usable))]
    a = across.mean() - slopes[0] * along.mean() - slopes[1] * depth.mean()
    return np.array([a, slopes[0], slopes[1]])


def _line_distance(coef: np.ndarray, along: np.ndarray, across: np.ndarray, depth: np.ndarray | None) -> np.ndarray:
    """(n,) signed distance (metres, along ``across``) of points from a fitted line or plane."""
    fitted = coef[0] + coef[1] * along + (coef[2] * depth if depth is not None else 0.0)
    return across - fitted


def _points3d(uh: np.ndarray, depth: np.ndarray | None, index: np.ndarray) -> np.ndarray:
    """(n, 3) float64 image coordinates and depth across the slab of the points ``index``,
    metres (depth 0 without one): the points in 3D, for planes and neighbours."""
    return np.column_stack([uh[index], np.zeros(len(index)) if depth is None else depth[index]])


def _refit_line(along: np.ndarray, across: np.ndarray, depth: np.ndarray | None, tolerance: float):
    """:func:`_fit_line` once more without the points off the first fit by more than
    twice ``tolerance`` (or the median distance): a web foot, a kerb face or a wall edge in
    the run. Returns the coefficients, (n,) bool of the points near the first fit and
    (n,) bool of those the final fit used, and the rms distance of the latter from it."""
    coef = _fit_line(along, across, depth)
    near = np.abs(_line_distance(coef, along, across, depth))
    near = near <= max(2.0 * tolerance, float(np.median(near)))
    kept = np.ones(len(along), dtype=bool)
    if 3 <= near.sum() < len(along):
        kept = near
        coef = _fit_line(along[kept], across[kept], None if depth is None else depth[kept])
    residual = _line_distance(coef, along[kept], across[kept], None if depth is None else depth[kept])
    return coef, near, kept, float(np.sqrt(np.mean(residual**2)))


def _clip_window(occupied: np.ndarray, match_mask: np.ndarray, origin: tuple[int, int]):
    """A match's window clipped to its (H, W) section: (rows, cols) of the section it
    covers, its occupancy and its mask there; None when it lies outside."""
    height, width = occupied.shape
    h, w = match_mask.shape
    r0, c0 = origin
    rows = np.arange(max(r0, 0), min(r0 + h, height))
    cols = np.arange(max(c0, 0), min(c0 + w, width))
    if len(rows) == 0 or len(cols) == 0:
        return None
    window = occupied[rows[0] : rows[-1] + 1, cols[0] : cols[-1] + 1]
    mask = match_mask[rows[0] - r0 : rows[-1] - r0 + 1, cols[0] - c0 : cols[-1] - c0 + 1]
    return rows, cols, window, mask


def _match_window(context: SplitContext, match: Match):
    """A match's window in its section (:func:`_clip_window`): (rows, cols) of the section
    it covers, its occupancy and its mask there, and the flat pixel index (in the view's
    stack) of each of its cells; None when it lies outside its section."""
    clipped = _clip_window(context.occupied(match.section), match.mask, (match.row, match.col))
    if clipped is None:
        return None
    rows, cols, window, mask = clipped
    height, width = context.shape
    return rows, cols, window, mask, match.section * height * width + rows[:, None] * width + cols[None, :]


def split_lines(context: SplitContext, label: np.ndarray, match: Match, element: int) -> Change:
    """Where a straight line of the section (a girder soffit, a deck top, a pier top) runs
    through a small element's mask and on beyond it, split the shared pixels point by
    point: the points within ``line_tolerance`` of the line (fitted to its points outside
    the mask) go to the line, with the label most common among those outside points (a
    drain pipe hanging 3 cm under a cantilever does not take the soffit's points); with
    ``line_reclaim`` the points farther from the line on the element's side (the side of
    the element's other points: a bearing's top under the soffit) go to the element,
    whichever of the two held the pixel. Other points keep their label. Returns the
    changes; ``label`` is only read.

    label : (N,) uint8 class ids of the view's points; match : the small element's match
    (its mask at its row, col in its section); element : its class id (only its points,
    the line's and unlabeled ones move). With ``context.depth`` the line is a plane.
    """
    windowed = _match_window(context, match)
    if windowed is None:
        return Change.none()
    rows, cols, window, mask, pixels = windowed
    mask_flat = pixels[mask & window]
    # a row line touching the mask's top or bottom is shared too: the labeling mask leaves
    # out the soffit row that a drain pipe's top reaches into
    tall = ndimage.binary_dilation(mask, structure=np.ones((3, 1), dtype=bool))
    runs = [run for run in line_runs(window, tall, bridge=True) if run[0] == 0]
    runs += [run for run in line_runs(window, mask, bridge=True) if run[0] == 1]
    change = Change.none()
    for axis, line, start, stop, thin in runs:  # axis 0: rows, 1: columns
        grid_mask = tall if axis == 0 else mask.T
        inside = grid_mask[line, start:stop]
        cells = np.arange(start, stop)
        if axis == 0:
            r, c = np.full(len(cells), rows[line]), cols[cells]
        else:
            r, c = rows[cells], np.full(len(cells), cols[line])
        flat = pixels[r - rows[0], c - cols[0]]
        run = _Run(flat[~inside], flat[inside], mask_flat, axis, element)
        split = _split_run if thin else _split_face
        change = change.then(split(context, change.over(label), run))  # a run reads what the runs before it moved
    return change


#: pixels around a small element's mask where a sloped face running out of it must have
#: points, and how far out it must go on: a girder web rising out of a bearing's mask, not
#: the element's own face that a larger claim took a pixel of
_SLOPE_RING = 2
_SLOPE_REACH = 5
#: points of a face that make a line: a web's foot, not a few specks
_SLOPE_POINTS = 8
#: a line within this of the rows or columns is :func:`split_lines`'s (a soffit, a pier face)
_SLOPE_TURN_DEG = 10.0


def split_slopes(context: SplitContext, label: np.ndarray, match: Match, element: int) -> Change:
    """Where a sloped face of a larger element runs out of a small element's mask (the foot
    of a girder's inclined web over a bearing at its edge), the mask's points on it go to
    that element. The face is a line of the section through at least :data:`_SLOPE_POINTS`
    points of that element within :data:`_SLOPE_REACH` pixels of the mask, within
    ``line_tolerance`` of it, some of them within :data:`_SLOPE_RING` pixels and some
    farther, and turned more than :data:`_SLOPE_TURN_DEG` from the rows and columns
    (those are :func:`split_lines`'s). Of the mask's points within ``line_tolerance`` of
    the line, those that go on from the face's points without a gap of a pixel along it
    are the face's. Returns the changes; ``label`` is only read.

    label : (N,) uint8 class ids of the view's points; match : the small element's match;
    element : its class id (only its points move).
    """
    if context.line_tolerance is None:
        return Change.none()
    windowed = _match_window(context, match)
    if windowed is None:
        return Change.none()
    _, _, window, mask, pixels = windowed
    out = cv2.distanceTransform(np.where(mask, 0, 255).astype(np.uint8), cv2.DIST_L2, 3)
    movable = context.points.of(pixels[mask & window])
    movable = movable[label[movable] == element]
    near = context.points.of(pixels[window & (out > 0) & (out <= _SLOPE_RING)])
    if not len(movable) or not ((label[near] != element) & (label[near] != 0)).any():
        return Change.none()
    far = context.points.of(pixels[window & (out > _SLOPE_RING) & (out <= _SLOPE_REACH)])
    around = np.concatenate([near, far])
    is_near = np.arange(len(around)) < len(near)
    theirs = (label[around] != element) & (label[around] != 0)
    change = Change.none()
    for owner in np.unique(label[around[theirs]]):
        of_owner = theirs & (label[around] == owner)
        face, face_near = around[of_owner], is_near[of_owner]
        for centre, direction, on in _sloped_lines(context.uh[face], face_near, context.line_tolerance,
                                                   _SLOPE_POINTS, np.sin(np.radians(_SLOPE_TURN_DEG))):
            if not (on & face_near).any() or not (on & ~face_near).any():
                continue
            normal = np.array([-direction[1], direction[0]])
            rel = context.uh[movable] - centre
            off = rel @ normal
            close = np.flatnonzero(np.abs(off) <= context.line_tolerance)
            going_on = _chained(rel[close] @ direction, (context.uh[face[on]] - centre) @ direction, context.pixel)
            close = close[going_on]
            # the line drawn on through the element's own body (its front face, seen
            # filled in the section) is not the face: there its points lie either side
            rest = np.setdiff1d(np.arange(len(movable)), close)
            close = close[~_between(rel[close], rel[rest], off[rest], context.line_tolerance, context.pixel)]
            change = change.then(Change.to(movable[close], int(owner)))
    return change


def _between(points: np.ndarray, others: np.ndarray, side: np.ndarray, tolerance: float, reach: float) -> np.ndarray:
    """(n,) bool: which of the ``points`` (n, 2) have ``others`` (m, 2) within ``reach``
    on both sides of a line, by their signed distances ``side`` (m,) from it beyond
    ``tolerance``."""
    if len(points) == 0 or len(others) == 0:
        return np.zeros(len(points), dtype=bool)
    tree = cKDTree(others)
    above, below = np.zeros(len(points), dtype=bool), np.zeros(len(points), dtype=bool)
    for i, near in enumerate(tree.query_ball_point(points, reach)):
        if near:
            above[i] = bool((side[near] > tolerance).any())
            below[i] = bool((side[near] < -tolerance).any())
    return above & below


def _sloped_lines(uh: np.ndarray, first: np.ndarray, tolerance: float, least: int, min_sin: float,
                  count: int = 2, trials: int = 48):
    """Up to ``count`` sloped lines through the points ``uh`` (n, 2), metres, each through
    at least ``least`` of them within ``tolerance`` and through one of the ``first`` (n,)
    bool and one of the others; sloped: its direction more than ``min_sin`` (a sine) off
    the rows and the columns. Two-point samples, one of each kind, the best refitted by
    total least squares; the points of one line are taken away before the next is looked
    for. Yields (centre (2,), unit direction (2,), (n,) bool the points on it)."""
    rng = np.random.default_rng(0)
    left = np.ones(len(uh), dtype=bool)
    for _ in range(count):
        index, ones, others = np.flatnonzero(left), np.flatnonzero(left & first), np.flatnonzero(left & ~first)
        if len(index) < least or not len(ones) or not len(others):
            return
        a, b = uh[rng.choice(ones, trials)], uh[rng.choice(others, trials)]
        d = b - a
        length = np.linalg.norm(d, axis=1)
        keep = (length > 1e-9) & (np.minimum(np.abs(d[:, 0]), np.abs(d[:, 1])) >= min_sin * length)
        if not keep.any():
            return
        nx, ny, a = -d[keep, 1] / length[keep], d[keep, 0] / length[keep], a[keep]
        # elementwise, not a batched matmul: numpy's BLAS here is a slow, safe kernel
        distance = np.abs((uh[index, 0][None, :] - a[:, :1]) * nx[:, None] + (uh[index, 1][None, :] - a[:, 1:]) * ny[:, None])
        on = index[distance[int(np.argmax((distance <= tolerance).sum(axis=1)))] <= tolerance]
        if len(on) < least:
            return
        centre = uh[on].mean(axis=0)
        _, vectors = np.linalg.eigh(np.cov((uh[on] - centre).T))
        mine = left & (np.abs((uh - centre) @ vectors[:, 0]) <= tolerance)
        direction = vectors[:, 1]
        if mine.sum() < least or min(abs(direction[0]), abs(direction[1])) < min_sin:
            return
        yield centre, direction, mine
        left &= ~mine


def _chained(along: np.ndarray, start: np.ndarray, gap: float) -> np.ndarray:
    """(n,) bool: which of the positions ``along`` (n,) are reached from the positions
    ``start`` (m,) through steps of at most ``gap`` along the line."""
    if len(along) == 0 or len(start) == 0:
        return np.zeros(len(along), dtype=bool)
    every = np.concatenate([start, along])
    order = np.argsort(every)
    group = np.concatenate([[0], np.cumsum(np.diff(every[order]) > gap)])
    of = np.empty(len(every), dtype=np.int64)
    of[order] = group
    return np.isin(of[len(start):], of[: len(start)])


@dataclass(frozen=True, eq=False)
class _Run:
    """One line run of :func:`split_lines`: ``outside`` / ``inside`` (n,) flat pixels of the
    run out of and in the mask, ``mask_flat`` every occupied pixel of the mask, ``axis`` 0
    for a row run and 1 for a column run, ``element`` the small element's class id."""

    outside: np.ndarray
    inside: np.ndarray
    mask_flat: np.ndarray
    axis: int
    element: int


def _split_run(context: SplitContext, label: np.ndarray | Relabeled, run: _Run) -> Change:
    """One thin line run of :func:`split_lines`."""
    points, uh, tolerance = context.points, context.uh, context.line_tolerance
    out_points = points.of(run.outside)
    in_points = points.of(run.inside)
    if len(out_points) < 3 or len(in_points) == 0:
        return Change.none()
    along, across = (0, 1) if run.axis == 0 else (1, 0)
    dig = context.depth_of
    coef, _, _, rms = _refit_line(uh[out_points, along], uh[out_points, across], dig(out_points), tolerance)
    plane = None
    if rms > tolerance and context.depth is not None:
        # not a line in the section but a plane in 3D (the edge row of a face seen side-on,
        # a pier head in an elevation; a soffit sloping within the slab), or neither
        plane = _robust_plane(context.xyz(out_points), tolerance)
        if plane is None:
            return _split_nearest(context, label, run, out_points, in_points)

    def distance(index: np.ndarray) -> np.ndarray:
        if plane is None:
            return _line_distance(coef, uh[index, along], uh[index, across], dig(index))
        return (context.xyz(index) - plane[0]) @ plane[1]

    element = run.element
    owner = int(np.bincount(label[out_points]).argmax())
    movable = in_points[np.isin(label[in_points], (element, 0, owner) if context.line_reclaim else (element, 0))]
    off = distance(movable)
    on = np.abs(off) <= tolerance
    change = Change.none()
    if context.line_reclaim and owner != element:
        rest = points.of(np.setdiff1d(run.mask_flat, run.inside))
        rest = rest[label[rest] == element]
        if len(rest):
            side = np.sign(np.median(distance(rest)))
            change = Change.to(movable[~on & (np.sign(off) == side) & (side != 0)], element)
    return change.then(Change.to(movable[on], owner))


def _split_nearest(context: SplitContext, label: np.ndarray | Relabeled, run: _Run, out_points: np.ndarray,
                   in_points: np.ndarray) -> Change:
    """A run of :func:`split_lines` that is no line but the edge row of a face seen side-on
    (a pier head or a girder web in an elevation): each point of the shared pixels goes to
    whichever lies nearer in 3D, the run's points outside the mask (the face) or the
    element's points in the rest of its mask. ``out_points`` / ``in_points`` : the points
    of the run's pixels out of and in the mask."""
    rest = context.points.of(np.setdiff1d(run.mask_flat, run.inside))
    rest = rest[label[rest] == run.element]
    movable = in_points[label[in_points] == run.element]  # points an earlier run gave away stay so
    if len(rest) == 0 or len(movable) == 0:
        return Change.none()
    to_face, _ = cKDTree(context.xyz(out_points)).query(context.xyz(movable))
    to_element, _ = cKDTree(context.xyz(rest)).query(context.xyz(movable))
    owner = int(np.bincount(label[out_points]).argmax())
    return Change.to(movable[to_face < to_element], owner).then(Change.to(movable[to_face >= to_element], run.element))


def _split_face(context: SplitContext, label: np.ndarray | Relabeled, run: _Run) -> Change:
    """A run of :func:`split_lines` across a filled area (a pier-head or wall face seen in
    a thick slice): when the run's points outside the mask lie on one plane (rms distance
    at most ``line_tolerance``), the points of the shared pixels within ``line_tolerance``
    of that plane go to it (the face); the rest keep their label (the element in front
    of the face). When they do not, each shared point goes to the nearer of the two
    (:func:`_split_nearest`)."""
    if context.depth is None:
        return Change.none()
    out_points = context.points.of(run.outside)
    in_points = context.points.of(run.inside)
    if len(out_points) < 3 or len(in_points) == 0:
        return Change.none()
    plane = _robust_plane(context.xyz(out_points), context.line_tolerance)
    owner = int(np.bincount(label[out_points]).argmax())
    movable = in_points[np.isin(label[in_points], (run.element, 0))]
    if plane is None:
        # not one plane (a column through a girder web, a bearing and the pier head under
        # it in an elevation): each shared point goes to the nearer of the two
        return _split_nearest(context, label, run, out_points, in_points)
    centre, normal = plane
    near = np.abs((context.xyz(movable) - centre) @ normal) <= context.line_tolerance
    return Change.to(movable[near], owner)


def _robust_plane(xyz: np.ndarray, tolerance: float) -> tuple[np.ndarray, np.ndarray] | None:
    """(centre, unit normal) of the plane through most of ``xyz`` (n, 3): fitted, refitted
    without the points beyond twice ``tolerance`` of it (a few points of another surface in
    the run); None when the rms distance of the kept points exceeds ``tolerance`` or they
    are fewer than half."""
    def fit(points):
        centre = points.mean(axis=0)
        values, vectors = np.linalg.eigh(np.cov((points - centre).T))
        return centre, vectors[:, 0]

    centre, normal = fit(xyz)
    distance = np.abs((xyz - centre) @ normal)
    kept = distance <= max(2.0 * tolerance, float(np.median(distance)))
    if kept.sum() < max(3, len(xyz) // 2):
        return None
    centre, normal = fit(xyz[kept])
    rms = np.sqrt(np.mean(((xyz[kept] - centre) @ normal) ** 2))
    return (centre, normal) if rms <= tolerance else None


def grow_labels(sth: np.ndarray, label: np.ndarray, config: SegmentConfig,
                terrain: Terrain | None = None, fixed: np.ndarray | None = None,
                within: Callable[[np.ndarray, np.ndarray], np.ndarray] | None = None) -> np.ndarray:
    """(N,) uint8 labels grown into the unlabeled points next to them: an unlabeled point
    within ``grow_reach`` metres (3D) of labeled points takes the class most of its 8 nearest
    there hold, ``grow_steps`` times over, so labels reach at most ``grow_steps * grow_reach`` into
    what no match claimed (the face of a wall the template did not fit in one slice). The
    terrain (:func:`ground_points`) is never grown into.

    sth : (N, 3) float64 station, offset, height, metres; label : (N,) uint8 class ids;
    terrain : :func:`terrain_of` these points, when the caller has it; fixed : (256,)
    bool over class ids, classes that never grow (``claim.still_classes``); within :
    (point indices (M,), class ids (M,)) -> (M,) bool, whether each point may take that
    class (a class running along the axis keeps its section: it grows where its matches
    claim the pixel, or the next one, in its slice or the next, not onto a face across
    its end); asked only for the points a step would label
    """
    out = label.copy()
    if config.claim.grow_reach is None or not (label > 0).any():
        return out
    open_points = np.flatnonzero((label == 0) & ~ground_points(sth, label == 0, config, terrain))
    # an open point out of reach of every labeled point can only be reached, one step
    # later, by the points labeled in between: each step searches those alone
    sources = np.flatnonzero((out > 0) & (True if fixed is None else ~fixed[out]))
    if len(sources) == 0:
        return out
    for _ in range(config.claim.grow_steps):
        if len(open_points) == 0:
            break
        distance, index = cKDTree(sth[sources]).query(sth[open_points], k=8, distance_upper_bound=config.claim.grow_reach,
                                                      workers=-1)
        found = np.isfinite(distance)
        taken = found.any(axis=1)
        if not taken.any():
            break
        near = np.where(found[taken], out[sources[np.minimum(index[taken], len(sources) - 1)]], 0)
        classes = np.unique(near[near > 0])
        votes = np.stack([(near == c).sum(axis=1) for c in classes], axis=1)
        chosen = classes[np.argmax(votes, axis=1)]
        points = open_points[taken]
        allowed = np.ones(len(points), dtype=bool) if within is None else within(points, chosen)
        out[points[allowed]] = chosen[allowed]
        sources = points[allowed]
        taken[np.flatnonzero(taken)[~allowed]] = False
        open_points = open_points[~taken]
        if len(sources) == 0:
            break
    return out


def nearest_core(xyz: np.ndarray, label: np.ndarray, ring: np.ndarray, reach: float) -> Change:
    """A point won by a grown ring (the element mask grown for scan noise) takes the class
    of its nearest point won by an own mask, in 3D within ``reach`` metres: the ring of a
    guardrail over the cantilever tip gives the tip's points back to the girder while the
    guardrail's own noisy points stay guardrail. Points with no such neighbour keep their
    label. Returns the changes; ``label`` is only read.

    xyz : (N, 3) float64 point coordinates, metres (any frame); label : (N,) uint8 class
    ids; ring : (N,) bool points whose label came from a ring
    """
    chosen = np.flatnonzero(ring & (label > 0))
    if len(chosen) == 0:
        return Change.none()
    # the own-mask points in the voxels around the ring points, for a small tree
    low = xyz.min(axis=0)
    dims = np.floor((xyz.max(axis=0) - low) / reach).astype(np.int64) + 3
    key = np.zeros(len(xyz), dtype=np.int64)
    for axis in range(3):  # column by column: no (N, 3) integer copy
        key *= dims[axis]
        key += np.floor((xyz[:, axis] - low[axis]) / reach).astype(np.int64) + 1
    steps = np.array([(a * dims[1] + b) * dims[2] + c for a in (-1, 0, 1) for b in (-1, 0, 1) for c in (-1, 0, 1)])
    around = np.unique((key[chosen][:, None] + steps[None, :]).ravel())
    core = np.flatnonzero((label > 0) & ~ring)
    core = core[np.isin(key[core], around)]
    if len(core) == 0:
        return Change.none()
    distance, index = cKDTree(xyz[core]).query(xyz[chosen], k=1, distance_upper_bound=reach)
    found = np.isfinite(distance)
    return Change.of(chosen[found], label[core[index[found]]])


def foot_band(mask: np.ndarray, reach: int) -> np.ndarray:
    """(h, w) bool: the ``reach`` pixels straight below the lowest pixel of every column of
    ``mask`` (h, w) bool, where an element standing on a surface meets it (a divider's
    foot on the pavement: its template drew the pavement there, the scan may not)."""
    band = np.zeros_like(mask)
    cols = np.flatnonzero(mask.any(axis=0))
    if len(cols) == 0 or reach <= 0:
        return band
    bottom = mask.shape[0] - 1 - np.argmax(mask[::-1, cols], axis=0)
    for step in range(1, reach + 1):
        rows = bottom + step
        inside = rows < mask.shape[0]
        band[rows[inside], cols[inside]] = True
    return band & ~mask


def split_feet(context: SplitContext, label: np.ndarray, match: Match, element: int) -> Change:
    """Where a small element stands on a surface (a road divider or a guardrail kerb on the
    pavement), split the pixels between its mask and that surface point by point. The
    surface is a thin straight row run of the section (:func:`line_runs`) through the
    ``foot_reach`` metres below the mask (:func:`foot_band`) or ending within that reach
    of it, the highest such run, fitted as a plane (across the slab with ``depth``) to its
    points away from the element; it must be one plane (rms distance at most
    ``foot_tolerance``). In the band's pixels from the mask down to that run, points more
    than ``foot_tolerance`` above the plane and within ``foot_reach`` of the element's own
    points (in 3D) go to the element; those within ``foot_tolerance`` of it, over the run
    (or within ``foot_reach`` of its ends: the foot may overhang where the element hides
    the surface), go to the surface (its most common label among the fitted points).
    Points below the plane, and points of other classes, keep their label. Returns the
    changes; ``label`` is only read.

    Arguments as in :func:`split_lines`; ``match.mask`` is the element's labeling mask.
    """
    if context.foot_reach is None:
        return Change.none()
    windowed = _match_window(context, match)
    if windowed is None:
        return Change.none()
    rows, cols, window, mask, flat = windowed
    reach = context.foot_pixels
    band = foot_band(mask, reach)
    # runs through the band or ending within reach of it (the foot overhangs the run's end)
    wide = ndimage.binary_dilation(band, np.ones((1, 2 * reach + 1), dtype=bool)) & ~mask
    runs = [(line, start, stop) for axis, line, start, stop, thin in line_runs(window, wide) if axis == 0 and thin]
    if not runs:
        return Change.none()
    line = min(run[0] for run in runs)  # the surface right under the element: the highest run
    on_line = np.zeros_like(band)
    over = np.zeros(band.shape[1], dtype=bool)
    for _, start, stop in (run for run in runs if run[0] == line):
        on_line[line, start:stop] = True
        over[max(start - reach, 0) : stop + reach] = True  # the foot may overhang the run's end
    points = context.points
    surface = points.of(flat[on_line & ~wide])
    shared = band & window
    shared[line + 1 :] = False  # from the mask down to the surface
    own = points.of(flat[mask & window])
    own = own[label[own] == element]
    if len(surface) < 3 or len(own) == 0 or not shared.any():
        return Change.none()
    on_run, off_run = points.of(flat[shared & over[None, :]]), points.of(flat[shared & ~over[None, :]])
    moving = np.concatenate([on_run, off_run])
    foot = _Foot(surface, own, moving, np.arange(len(moving)) < len(on_run), element)
    return _stand_on(context, label, foot)


@dataclass(frozen=True, eq=False)
class _Foot:
    """The points of one :func:`split_feet`: ``surface`` indices of the surface's points
    away from the element, ``own`` of the element's points in its mask, ``moving`` of the
    points of the shared pixels, ``over`` (len(moving),) bool: over the surface itself
    (only those may go to it); ``element`` the element's class id."""

    surface: np.ndarray
    own: np.ndarray
    moving: np.ndarray
    over: np.ndarray
    element: int


def _stand_on(context: SplitContext, label: np.ndarray, foot: _Foot) -> Change:
    """The split of :func:`split_feet`. A point goes up to the element only within
    ``foot_reach`` of one of its own points, in 3D: a foot is part of the element above it
    (a pier face under a bearing's misplaced mask is not)."""
    if len(foot.moving) == 0:
        return Change.none()
    uh, dig, tolerance = context.uh, context.depth_of, context.foot_tolerance
    coef, _, kept, rms = _refit_line(uh[foot.surface, 0], uh[foot.surface, 1], dig(foot.surface), tolerance)
    surface = foot.surface[kept]
    if rms > tolerance:
        return Change.none()  # not one plane (a pier top seen with its faces in a thick slice): no surface
    owner = int(np.bincount(label[surface]).argmax())
    keep = np.isin(label[foot.moving], (foot.element, 0, owner))
    movable, over = foot.moving[keep], foot.over[keep]
    off = _line_distance(coef, uh[movable, 0], uh[movable, 1], dig(movable))
    up = movable[off > tolerance]
    change = Change.none()
    if len(up):
        distance, _ = cKDTree(context.xyz(foot.own)).query(
            context.xyz(up), k=1, distance_upper_bound=context.foot_reach
        )
        change = Change.to(up[np.isfinite(distance)], foot.element)
    if owner != 0:
        change = change.then(Change.to(movable[(np.abs(off) <= tolerance) & over], owner))
    return change


def split_depth(context: SplitContext, label: np.ndarray, own: np.ndarray, beyond: np.ndarray, side: int,
                deep: np.ndarray | None = None) -> Change:
    """A larger element whose mask fills a slice's image face-on (an abutment wall in the
    slice where the girder ends) ends at its face: when its other points in the slice lie
    on one face across the slab (within ``depth_tolerance``, rms, of a plane
    depth = a + b u + c h fitted to them), its points more than ``depth_tolerance``
    beyond that face towards the neighbouring slice on ``side`` take the class that
    slice holds in their pixel (the girder, the pavement, the guardrail beyond the wall).
    Towards a slice behind a wall, that is, beyond ``deep`` more: a back wall's end faces
    run back from its face as deep as the wall, and the wing wall the slice behind holds
    there goes on from them. Returns the changes; ``label`` is only read.

    label : (N,) uint8 class ids; own : (N,) bool point in a pixel won by a larger
    element's own match; beyond : (N,) uint8 class of the larger element (own match or
    lent) that wins the point's pixel in the neighbouring slice on ``side`` (+1 the next
    slice, higher depth; -1 the previous one); 0 = none. Needs ``context.depth``.
    deep : (K, 256) float64, for each slice and class, how deep a wall of the class
    reaches behind its face when ``side`` is behind it (0 = not at all, or not behind)
    """
    if context.depth_tolerance is None or context.depth is None:
        return Change.none()
    uh, depth, section, tolerance = context.uh, context.depth, context.section, context.depth_tolerance
    chosen = np.flatnonzero(own & (beyond > 0) & (label > 0) & (beyond != label) & (section >= 0))
    if len(chosen) == 0:
        return Change.none()
    label = label.copy()  # the faces of one slice are found in turn: each sees what the one before moved
    moves = []
    for k, winner in np.unique(np.column_stack([section[chosen], label[chosen]]), axis=0):
        mine = chosen[(section[chosen] == k) & (label[chosen] == winner)]
        rest = np.flatnonzero((section == k) & (label == winner) & own & ((beyond == 0) | (beyond == winner)))
        plane = _face_plane(uh, depth, rest, tolerance)
        if plane is None:
            continue
        off = _beyond_plane(uh, depth, plane, mine)
        moved = mine[off * side > tolerance + (0.0 if deep is None else deep[k, winner])]
        label[moved] = beyond[moved]
        moves.append(moved)
    moved = np.concatenate(moves) if moves else np.zeros(0, dtype=np.int64)
    return Change.of(moved, label[moved])


def face_plane(context: SplitContext, face: np.ndarray) -> np.ndarray | None:
    """(3,) the plane depth = a + b u + c h of a wall's face, fitted to its points
    ``face`` (n,) (:func:`_face_plane`); None without depths across the slab or when they
    are not one face."""
    if context.depth_tolerance is None or context.depth is None:
        return None
    return _face_plane(context.uh, context.depth, face, context.depth_tolerance)


def split_behind(context: SplitContext, label: np.ndarray, plane: np.ndarray | None, ending: np.ndarray, wall: int,
                 side: int, depth: float | None = None) -> Change:
    """An element running along the axis that ends in a slice ends at the face of the wall
    across the axis there (a deck at its back wall): of the points ``ending`` (an element
    present in the neighbouring slice on ``side`` and not in the one on the other side, at
    the wall's top), those more than ``depth_tolerance`` behind the wall's face, away from
    ``side``, are the wall's (its top, level with the road); with ``depth`` (the wall's
    depth along the axis, metres) only those less than that and ``depth_tolerance``
    behind it. ``plane`` is the wall's face (:func:`face_plane`); None moves nothing.
    Returns the changes; ``label`` is only read.

    ending : (n,) int64 point indices; wall : the wall's class id; side : +1 the element
    goes on into the next slice (higher depth), -1 into the previous one
    """
    if plane is None or len(ending) == 0:
        return Change.none()
    behind = -side * _beyond_plane(context.uh, context.depth, plane, ending)
    taken = behind > context.depth_tolerance
    if depth is not None:
        taken &= behind < depth + context.depth_tolerance
    return Change.to(ending[taken & (label[ending] != wall)], wall)


def _beyond_plane(uh: np.ndarray, depth: np.ndarray, plane: np.ndarray, index: np.ndarray) -> np.ndarray:
    """(n,) depth of the points ``index`` beyond the face depth = a + b u + c h of
    ``plane`` (a, b, c) (:func:`_face_plane`), metres."""
    return depth[index] - (plane[0] + plane[1] * uh[index, 0] + plane[2] * uh[index, 1])


def _face_plane(uh: np.ndarray, depth: np.ndarray, index: np.ndarray, tolerance: float) -> np.ndarray | None:
    """(3,) coefficients (a, b, c) of depth = a + b u + c h fitted to the points ``index``,
    once more without those off the first fit; None when fewer than 3 points or when
    they are not one face (rms distance above ``tolerance``)."""
    if len(index) < 3:
        return None
    coef, near, _, rms = _refit_line(uh[index, 0], depth[index], uh[index, 1], tolerance)
    if near.sum() < 3:
        return None
    return coef if rms <= tolerance else None
