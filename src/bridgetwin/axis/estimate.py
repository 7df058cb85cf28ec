"""Estimate the bridge axis from a point cloud: the horizontal centreline of the deck and
the height profile of its top surface.

The deck is found in a plan grid of the highest point per cell: cells well above a
terrain model (the lowest points, minimum-filtered over a wide window), locally smooth
(tree crowns are rough) and connected; the largest such component is the deck. Its
centreline is first measured across the principal direction, then re-measured twice in
the frame of the previous estimate, so curved decks (radius down to 150 m) come out right.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from bridgetwin.axis.frame import axis_frame
from bridgetwin.core.config import bounded, check_fields
from bridgetwin.core.errors import AxisError
from bridgetwin.core.types import Alignment, PointCloud


@dataclass(frozen=True)
class AxisConfig:
    """Tolerances of axis estimation (metres unless stated).

    cell : plan grid cell edge for the deck-top raster
    terrain_window : width of the minimum filter that turns lowest points into terrain
    min_clearance : a deck top lies at least this high above the terrain
    max_roughness : deck-top cells differ from the 3x3 median by less than this
    max_slope : deck-top cells slope less than this (rise over run of the 3x3 median
        surface): a deck is near level (grade and cross-fall of a few per cent), an
        embankment beside the abutment falls at 1:1.5 and stands as high above the foot
        of its slope as a deck above the valley
    min_length : a deck shorter than this is not a deck
    bin_length : station bin for the centreline and height samples
    smooth_bins : Gaussian smoothing of the centreline samples, in bins
    iterations : re-measurements in the frame of the previous estimate
    min_bin_fill : a bin with fewer deck cells than this fraction of the median bin is
        skipped (partial bins at the deck ends)
    edge_quantile : quantile of deck-cell offsets taken as the deck edges (robust to spill)
    min_width_share : a bin whose deck cells span less than this share of the median
        deck width is skipped: it saw one side only (where the deck meets the embankment,
        a scan shadow), and its centre would pull the axis aside
    band_margin : the re-measurements take a bin's deck level from its cells within half
        the deck width (twice their median distance from the earlier estimate) plus this
        of it: the fill's top beside the deck's ends is not the deck
    min_level_cover : a bin whose cells at its level (within ``max_roughness`` of its
        median height) cover less than this share of its area (bin length times the
        median deck width) has lost the deck's top surface (a pavement unscanned for tens
        of metres shows the slab under it, the cantilevers and the inside of a box
        girder): its centre counts, its height is interpolated from the bins either side
    max_extension : how far the axis may be carried beyond the deck that stands clear of
        the terrain, metres, at each end: the approach slabs, wing walls and back walls
        lie where the deck meets the embankment, and sections must hold them
    extension_height : a bin beyond the deck continues the structure while its top surface
        lies within this of the axis height carried on at the end grade, metres
    extension_cover : ... and covers at least this share of the deck width
    wall_height : ... or while walls stand in it: plan cells within the deck width (plus
        ``wall_margin``) whose points span at least this height and reach within it of the
        axis height (wing walls beside an unscanned fill)
    wall_margin : metres beyond the deck edges where such walls are looked for (flared
        wing walls)
    min_wall_cells : a bin holds walls when at least this many cells qualify (one cell may
        be a bush)
    """

    cell: float = bounded(0.5, above=0.0)
    terrain_window: float = bounded(5.0, above=0.0)
    min_clearance: float = bounded(2.5, low=0.0)
    max_roughness: float = bounded(0.3, above=0.0)
    max_slope: float = bounded(0.2, above=0.0)
    min_length: float = bounded(10.0, above=0.0)
    bin_length: float = bounded(2.0, above=0.0)
    smooth_bins: float = bounded(2.0, low=0.0)
    iterations: int = bounded(2, low=0, high=20)
    edge_quantile: float = bounded(0.02, low=0.0, high=0.5)
    min_bin_fill: float = bounded(0.6, low=0.0, high=1.0)
    min_width_share: float = bounded(0.9, low=0.0, high=1.0)
    band_margin: float = bounded(1.0, low=0.0)
    min_level_cover: float = bounded(0.5, low=0.0, high=1.0)
    max_extension: float = bounded(15.0, low=0.0, high=1000.0)
    extension_height: float = bounded(0.5, above=0.0)
    extension_cover: float = bounded(0.3, low=0.0, high=1.0)
    wall_height: float = bounded(1.0, above=0.0)
    wall_margin: float = bounded(1.0, low=0.0)
    min_wall_cells: int = bounded(2, low=1)

    def __post_init__(self) -> None:
        check_fields(self, "axis")


#: plan cells the deck search may allocate, a dozen arrays of them: 10 x 1 km at 0.5 m
_MAX_PLAN_CELLS = 40_000_000

#: a rise per metre of the deck-top surface above this is a step (a kerb, a railing, the
#: rim of a scan gap), not a slope; a constant, since it only tells the two apart
_STEP_SLOPE = 2.5


def deck_top_cells(xyz: np.ndarray, config: AxisConfig = AxisConfig()) -> np.ndarray:
    """(K, 3) float64 plan-cell centres (x, y) with the deck-top height z, project CRS.

    xyz : (N, 3) float64, metres. Raises :class:`AxisError` when no deck is found.
    """
    lo = xyz[:, :2].min(axis=0)
    extent = xyz[:, :2].max(axis=0) - lo
    shape = tuple(int(v) for v in np.floor(extent / config.cell) + 1)
    if shape[0] * shape[1] > _MAX_PLAN_CELLS:
        raise AxisError(
            f"axis: the cloud spans {extent[0]:,.0f} x {extent[1]:,.0f} m in plan, "
            f"{shape[0] * shape[1]:,} cells of {config.cell:g} m, more than {_MAX_PLAN_CELLS:,}; "
            "remove its far outliers or crop it to the bridge (bridgetwin prepare, --crop-box), "
            "or give the axis with --axis"
        )
    if min(shape) < 2:
        raise AxisError(
            f"axis: no deck found (the cloud spans only {extent[0]:.1f} x {extent[1]:.1f} m in plan); "
            "give the axis with --axis"
        )
    ij = np.floor((xyz[:, :2] - lo) / config.cell).astype(np.int64)
    flat = ij[:, 0] * shape[1] + ij[:, 1]
    top = np.full(shape[0] * shape[1], -np.inf)
    low = np.full(shape[0] * shape[1], np.inf)
    np.maximum.at(top, flat, xyz[:, 2])
    np.minimum.at(low, flat, xyz[:, 2])
    top = top.reshape(shape)
    low = low.reshape(shape)
    occupied = np.isfinite(top)
    window = max(int(round(config.terrain_window / config.cell)), 3)
    terrain = ndimage.minimum_filter(np.where(occupied, low, np.inf), size=window, mode="nearest")
    filled_top = np.where(occupied, top, np.nan)
    median = _median3(filled_top)
    smooth = np.abs(top - median) < config.max_roughness
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        rise_x, rise_y = np.gradient(median, config.cell)
    slope = np.hypot(rise_x, rise_y)
    # a slope is a plane falling by at most its run (an embankment: 1:1.5); a kerb, a
    # railing or the rim of a scan gap is a step (NaN beside a gap counts as level)
    steep = (slope > config.max_slope) & (slope < _STEP_SLOPE)
    # and an area; steps on a deck are thin lines
    steep = ndimage.binary_opening(steep, structure=np.ones((3, 3)), iterations=2)
    deck = occupied & np.isfinite(terrain) & (top - terrain > config.min_clearance) & smooth
    labels, count = ndimage.label(deck, structure=np.ones((3, 3)))
    if count == 0:
        raise AxisError(
            "axis: no deck found (no smooth surface stands "
            f"{config.min_clearance} m above the terrain); give the axis with --axis"
        )
    sizes = np.bincount(labels.ravel())[1:]
    best = labels == int(np.argmax(sizes)) + 1
    # the embankments beside the abutments join the deck: steep areas leave it (after the
    # deck is found, so that a steep rim round a scan gap never cuts the deck in two)
    level = best & ~steep
    i, j = np.nonzero(level if level.sum() >= 0.5 * best.sum() else best)
    cells = np.column_stack([lo[0] + (i + 0.5) * config.cell, lo[1] + (j + 0.5) * config.cell, top[i, j]])
    return cells


def _median3(grid: np.ndarray) -> np.ndarray:
    """3x3 median ignoring NaN cells (NaN where the whole window is empty)."""
    padded = np.pad(grid, 1, constant_values=np.nan)
    stack = np.stack(
        [padded[di : di + grid.shape[0], dj : dj + grid.shape[1]] for di in range(3) for dj in range(3)]
    )
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN windows give NaN
        return np.nanmedian(stack, axis=0)


def _binned_centre(s: np.ndarray, t: np.ndarray, z: np.ndarray, config: AxisConfig,
                   band: float | None = None):
    """Per station bin: (station, offset of the deck centre, deck-top height).

    band : a bin's level is the median height of its cells within this many metres of
        the offset 0 (the frame of an earlier estimate), and its centre and width are
        measured on the cells at that level: where the deck meets the embankment, the
        fill's top beside it stands as clear of the terrain model as the deck, and its
        cells pulled random-3's last bins 0.8 m down; None = the median of all its cells
    """
    edges = np.arange(s.min(), s.max() + config.bin_length, config.bin_length)
    index = np.clip(np.digitize(s, edges) - 1, 0, len(edges) - 2)
    order = np.argsort(index, kind="stable")
    index, s, t, z = index[order], s[order], t[order], z[order]
    splits = np.flatnonzero(np.diff(index)) + 1
    q = config.edge_quantile
    rows = []
    counts = np.diff(np.concatenate([[0], splits, [len(s)]]))
    enough = max(3, int(config.min_bin_fill * np.median(counts)))
    for ss, tt, zz in zip(np.split(s, splits), np.split(t, splits), np.split(z, splits)):
        if len(tt) < enough:  # partial bins at the deck ends bias the centre
            continue
        inside = np.abs(tt) <= band if band is not None else np.ones(len(tt), dtype=bool)
        level = np.median(zz[inside]) if inside.any() else np.median(zz)
        flat = np.abs(zz - level) < config.max_roughness  # drop parapets, crowns
        if flat.sum() < 3:
            continue
        left, right = np.quantile(tt[flat], [q, 1 - q])
        rows.append((ss.mean(), 0.5 * (left + right), level, right - left, flat.sum()))
    out = np.array(rows).reshape(-1, 5)
    # a bin that does not see the whole deck width (where the deck meets the embankment,
    # a scan shadow) has its centre off to the side it saw: only full-width bins count
    full = out[:, 3] >= config.min_width_share * np.median(out[:, 3]) if len(out) else out[:, 3] > 0
    out = out[full]
    if len(out) < 2:
        raise AxisError("axis: the deck is too short to fit an axis; give the axis with --axis")
    out[:, 2] = _level_where_covered(out, config)
    out = out[:, :3]
    out[:, 1] = ndimage.gaussian_filter1d(out[:, 1], config.smooth_bins, mode="nearest")
    out[:, 2] = ndimage.gaussian_filter1d(out[:, 2], config.smooth_bins, mode="nearest")
    return out


def _level_where_covered(bins: np.ndarray, config: AxisConfig) -> np.ndarray:
    """(B,) deck-top heights of ``bins`` (B, 5: station, centre, level, width, cells at
    the level): a bin whose cells at its level cover less than ``min_level_cover`` of its
    area takes the height interpolated along the station from the covered bins (the level
    it measured is another surface's), unless fewer than two bins are covered."""
    area = config.bin_length * float(np.median(bins[:, 3]))
    covered = bins[:, 4] * config.cell**2 >= config.min_level_cover * area
    if covered.sum() < 2:
        return bins[:, 2]
    return np.interp(bins[:, 0], bins[covered, 0], bins[covered, 2])


def estimate_axis(cloud: PointCloud, config: AxisConfig = AxisConfig()) -> Alignment:
    """The bridge axis of ``cloud``: deck-top centreline in plan, z = deck-top height.

    Returns an :class:`Alignment` in the project CRS, ordered along the principal direction
    of the deck. It covers the deck that stands clear of the terrain; with
    ``max_extension`` it is carried on at each end while the top surface goes on at the
    deck's height (:func:`extend_ends`). Raises :class:`AxisError` when no deck can be
    found.
    """
    cloud.require_points("axis estimation")
    cells = deck_top_cells(cloud.xyz, config)
    centre = cells[:, :2].mean(axis=0)
    d = cells[:, :2] - centre
    cov = np.einsum("ni,nj->ij", d, d) / len(d)
    _, vectors = np.linalg.eigh(cov)
    u_dir = vectors[:, 1]
    if u_dir[0] < 0 or (abs(u_dir[0]) < 1e-12 and u_dir[1] < 0):
        u_dir = -u_dir
    v_dir = np.array([u_dir[1], -u_dir[0]])
    u = d @ u_dir
    v = d @ v_dir
    if np.ptp(u) < config.min_length:
        raise AxisError(
            f"axis: the deck found is only {np.ptp(u):.1f} m long; give the axis with --axis"
        )
    samples = _binned_centre(u, v, cells[:, 2], config)
    plan = centre + samples[:, :1] * u_dir + samples[:, 1:2] * v_dir
    alignment = Alignment(np.column_stack([plan, samples[:, 2]]))
    for _ in range(config.iterations):
        frame = axis_frame(alignment)
        sth = frame.to_sth(cells)
        band = 2.0 * float(np.median(np.abs(sth[:, 1]))) + config.band_margin  # a deck's |t| spreads evenly to its half width
        samples = _binned_centre(sth[:, 0], sth[:, 1], cells[:, 2], config, band)
        points = frame.from_sth(np.column_stack([samples[:, 0], samples[:, 1], np.zeros(len(samples))]))
        alignment = Alignment(np.column_stack([points[:, :2], samples[:, 2]]))
    half_width = _half_width(cells, alignment, config)
    return extend_ends(alignment, cloud.xyz, half_width, config)


def _half_width(cells: np.ndarray, alignment: Alignment, config: AxisConfig) -> float:
    """Half the deck width, metres: the edge quantiles of the deck cells' offsets."""
    t = axis_frame(alignment).to_sth(cells)[:, 1]
    left, right = np.quantile(t, [config.edge_quantile, 1 - config.edge_quantile])
    return 0.5 * float(right - left)


def extend_ends(alignment: Alignment, xyz: np.ndarray, half_width: float, config: AxisConfig) -> Alignment:
    """``alignment`` carried on straight at each end, at its end grade, bin by bin while
    the top surface of the points goes on there: within ``extension_height`` of the
    carried-on axis height over at least ``extension_cover`` of the deck width; at most
    ``max_extension`` metres. This is where the deck meets the embankment: the abutment,
    its back and wing walls and the approach slab.

    xyz : (N, 3) float64, metres, project CRS; half_width : metres
    """
    if config.max_extension <= 0 or len(alignment.points) < 2:
        return alignment
    points = alignment.points
    pieces = [points]
    for end_points, before in ((points, True), (points[::-1], False)):
        end, far = end_points[0], _back(end_points, 10.0)
        chord = end - far
        norm = float(np.linalg.norm(chord[:2]))
        if norm < 1e-9:
            continue
        plan = _end_tangent(end_points[:, :2], 20.0)
        direction = np.array([plan[0], plan[1], chord[2] / norm])  # z: rise per metre
        length = _extension(end, direction, xyz, half_width, config)
        if length <= 0:
            continue
        steps = np.append(np.arange(config.bin_length, length, config.bin_length), length)
        added = end + steps[:, None] * direction
        pieces = [added[::-1], *pieces] if before else [*pieces, added]
    return Alignment(np.vstack(pieces))


def _end_tangent(plan: np.ndarray, length: float) -> np.ndarray:
    """(2,) unit tangent pointing out of the polyline ``plan`` (K, 2) at its first point:
    the slope there of a parabola fitted to the points within ``length`` metres of it,
    in the frame of the chord. A chord alone would put a kink into a curved axis, and the
    last segment alone is noisy."""
    end = plan[0]
    chord = end - _back(plan, length)[:2]
    u_dir = chord / np.linalg.norm(chord)
    v_dir = np.array([-u_dir[1], u_dir[0]])
    d = plan - end
    near = np.linalg.norm(d, axis=1) <= length
    u, v = d[near] @ u_dir, d[near] @ v_dir
    if len(u) < 3:
        return u_dir
    _, slope, _ = np.polyfit(u, v, 2)[::-1]  # v = a + slope u + c u^2: slope at u = 0
    tangent = u_dir + slope * v_dir
    return tangent / np.linalg.norm(tangent)


def _back(points: np.ndarray, length: float) -> np.ndarray:
    """The first point of the polyline ``points`` at least ``length`` metres (in plan) from
    its first point, else its last: the chord to it gives the end direction, steadier
    than the last segment alone."""
    distance = np.linalg.norm(points[:, :2] - points[0, :2], axis=1)
    far = np.flatnonzero(distance >= length)
    return points[far[0]] if len(far) else points[-1]


def _extension(end: np.ndarray, direction: np.ndarray, xyz: np.ndarray, half_width: float,
               config: AxisConfig) -> float:
    """Metres the structure goes on beyond ``end`` along unit ``direction`` (x, y, dz per
    metre in plan)."""
    plan = direction[:2]
    right = np.array([plan[1], -plan[0]])
    d = xyz[:, :2] - end[:2]
    along = d @ plan
    near = (along > 0) & (along <= config.max_extension) & (np.abs(d @ right) <= half_width + config.wall_margin)
    if not near.any():
        return 0.0
    along, across = along[near], (d @ right)[near]
    height = xyz[near, 2] - (end[2] + along * direction[2])
    on_top = np.abs(height) <= config.extension_height
    walls = _wall_cells(along, across, height, config)
    cells = max(int(np.ceil(2 * half_width / config.cell)), 1)
    reached = 0.0
    misses = 0
    for start in np.arange(0.0, config.max_extension, config.bin_length):
        in_bin = (along > start) & (along <= start + config.bin_length)
        columns = np.unique(np.floor((across[on_top & in_bin] + half_width) / config.cell))
        wall_count = np.count_nonzero((walls[:, 0] > start) & (walls[:, 0] <= start + config.bin_length))
        if len(columns) >= config.extension_cover * cells or wall_count >= config.min_wall_cells:
            reached, misses = start + config.bin_length, 0
        else:
            misses += 1
            if misses >= 2:  # one bin may be a gap in the scan; two are the end
                break
    return min(reached, config.max_extension)


def _wall_cells(along: np.ndarray, across: np.ndarray, height: np.ndarray, config: AxisConfig) -> np.ndarray:
    """(W, 2) along, across centres of the plan cells that hold a wall: points spanning at
    least ``wall_height`` whose top reaches within ``wall_height`` of the axis height.

    along, across, height : (N,) metres beyond the axis end, offset, height above the
    carried-on axis
    """
    if len(along) == 0:
        return np.zeros((0, 2))
    cell = np.floor(np.column_stack([along, across]) / config.cell).astype(np.int64)
    keys, inverse = np.unique(cell, axis=0, return_inverse=True)
    inverse = inverse.ravel()
    top = np.full(len(keys), -np.inf)
    bottom = np.full(len(keys), np.inf)
    np.maximum.at(top, inverse, height)
    np.minimum.at(bottom, inverse, height)
    wall = (top - bottom >= config.wall_height) & (np.abs(top) <= config.wall_height)
    return (keys[wall] + 0.5) * config.cell


def check_axis_overlap(alignment: Alignment, xyz: np.ndarray, source: str, min_fraction: float = 0.2) -> None:
    """Raise :class:`AxisError` when fewer than ``min_fraction`` of the points lie along
    the axis (within its station range and 50 m of it)."""
    frame = axis_frame(alignment)
    sample = xyz[:: max(len(xyz) // 20000, 1)]
    sth = frame.to_sth(sample)
    along = (sth[:, 0] >= -1.0) & (sth[:, 0] <= frame.length + 1.0) & (np.abs(sth[:, 1]) < 50.0)
    if along.mean() < min_fraction:
        raise AxisError(
            f"{source}: the axis does not overlap the point cloud "
            f"({100 * along.mean():.0f}% of the points lie along it); check its CRS and file"
        )
