"""Options of the prepare stage, validated before any point is read."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from bridgetwin.core.config import bounded, check_fields
from bridgetwin.core.errors import ParameterError


#: an outlier test over more neighbours than this looks at a whole element, not at a point's
#: surroundings (and its neighbour table would not fit in memory)
MAX_NEIGHBOURS = 1000
#: bounds of the voxel edge, metres: finer than a scanner resolves, coarser than elements keep their shape
MIN_SPACING = 0.0005
MAX_SPACING = 5.0



@dataclass(frozen=True)
class PrepareConfig:
    """Crop, outlier removal, voxel subsampling and streaming options.

    The stage runs, in this order: crop -> voxel subsampling -> outlier tests -> output.

    spacing : voxel edge of the subsampling grid, metres (> 0). One real point is kept per
        occupied voxel: the one nearest the voxel centre. The grid is anchored at the CRS
        origin (voxel ``i`` covers ``[i * spacing, (i + 1) * spacing)`` on each axis), so
        the kept points do not depend on which other points are loaded with them.
    crop_box : (xmin, ymin, zmin, xmax, ymax, zmax), metres, project CRS, or None. Points
        on the box faces are kept.
    crop_polygon : ((x, y), ...) plan polygon, metres, project CRS, at least 3 vertices,
        or None. Points inside or on the boundary are kept; z is not limited.
    sor_k : neighbours of the statistical outlier test (0 disables it).
    sor_std_ratio : a point is an outlier when the mean distance to its ``sor_k`` nearest
        neighbours exceeds the global mean of that statistic + ``sor_std_ratio`` times
        its standard deviation (the rule of Open3D / PCL ``StatisticalOutlierRemoval``).
    sor_max_distance : neighbour distances above this are counted as this value, metres.
        A point with fewer than ``sor_k`` neighbours within it gets the capped value for
        the missing ones, so it still scores high. The cap bounds the neighbourhood, which
        makes tiled (streamed) processing give exactly the in-memory result.
    ror_radius : radius of the radius outlier test, metres; None = 4 x ``spacing``.
    ror_min_neighbours : a point with fewer other points than this within ``ror_radius``
        is an outlier (0 disables the test).
    chunk_size : points read per chunk when streaming a LAS/LAZ file.
    tile_points : target number of points per tile when streaming; sets the tile edge
        from the scan's plan density. Memory use is proportional to it, not to the file
        size.
    density_cell : plan cell edge, metres, of the density estimate from the first chunk
        (points per occupied cell area, so empty parts of the scanned area do not
        enlarge the tiles).
    memory_bytes_per_point : peak memory of preparing one input point in memory, bytes
        (``bench/io_prepare.py`` measured 245 bytes per point, 2454 MiB peak for 10.5 M
        points; the default leaves room for attributes and spare); with ``memory_share`` it
        decides between in-memory and streamed processing of a LAS/LAZ file: the file is
        streamed when count x memory_bytes_per_point exceeds memory_share x the memory
        available now.

    Why these defaults. Both outlier tests look at the subsampled cloud, where a surface
    has about one point per ``spacing`` square whatever the scanner distance, and both see
    the same cloud (a point is dropped when either test flags it), so their result does
    not depend on their order. Stray points 0.3 m or more off the surfaces (multipath,
    birds, traffic) are caught by the radius test: with the default radius of 4 x 5 cm =
    0.2 m a surface point has roughly pi * 4**2 ~ 50 neighbours (about a quarter of that on
    a corner edge, still far above 3), while a stray point 0.3 m off the surface has none
    except other strays, which at 1 % of the points lie about half a metre apart. The
    statistical test (k = 8, 3 sigma) removes what the radius test cannot: small
    clusters of strays far from everything, whose 8-neighbour mean distance is metres
    while a surface point's is about 1.5 x ``spacing``. Its ratio (3.0; Open3D's
    tutorial uses 20 neighbours and 2.0) is set high because the cut is
    relative: on a scan without strays it falls to the tail of the surface points
    themselves (sparse far faces, edges): on the clean curved-350 synthetic scan it cuts
    0.88 % of the points at 3.0 (cut 8.1 cm) and 1.4 % at 2.5; set ``sor_k = 0`` for a
    scan known to be clean. With 1 % strays the strays widen the distribution, the cut
    rises to about 0.3 m and practically no surface point is cut. Measured with
    ``bench/outliers.py`` on the curved-350 synthetic scan (10.5 M points) at 5 cm:
    99.996 % of 105 162 strays removed, all but 1 of 9.1 M surface points kept; the radius
    test alone flags 99.995 % of the strays.
    """

    spacing: float = bounded(0.05, low=MIN_SPACING, high=MAX_SPACING)
    crop_box: tuple[float, float, float, float, float, float] | None = None
    crop_polygon: tuple[tuple[float, float], ...] | None = None
    sor_k: int = bounded(8, low=0, high=MAX_NEIGHBOURS)
    sor_std_ratio: float = bounded(3.0, above=0.0)
    sor_max_distance: float = bounded(1.0, above=0.0)
    ror_radius: float | None = bounded(None, above=0.0)
    ror_min_neighbours: int = bounded(3, low=0, high=MAX_NEIGHBOURS)
    chunk_size: int = bounded(1_000_000, low=1, high=10**9)
    tile_points: int = bounded(2_000_000, low=1000, high=10**9)
    density_cell: float = bounded(1.0, above=0.0)
    memory_bytes_per_point: int = bounded(400, low=1)
    memory_share: float = bounded(0.5, above=0.0)

    def __post_init__(self) -> None:
        for name in ("sor_k", "ror_min_neighbours", "chunk_size", "tile_points", "memory_bytes_per_point"):
            if isinstance(getattr(self, name), bool) or not isinstance(getattr(self, name), (int, np.integer)):
                raise ParameterError(f"prepare: {name} must be an integer, got {getattr(self, name)!r}")
        check_fields(self, "prepare")
        if self.crop_box is not None:
            box = tuple(float(v) for v in self.crop_box)
            if len(box) != 6 or not all(math.isfinite(v) for v in box):
                raise ParameterError(
                    "crop_box: give 6 finite numbers xmin,ymin,zmin,xmax,ymax,zmax (metres)"
                )
            if any(box[i] > box[i + 3] for i in range(3)):
                raise ParameterError(
                    f"crop_box: minimum above maximum in {box}; "
                    "order is xmin,ymin,zmin,xmax,ymax,zmax"
                )
            object.__setattr__(self, "crop_box", box)
        if self.crop_polygon is not None:
            polygon = np.asarray(self.crop_polygon, dtype=np.float64)
            if polygon.ndim != 2 or polygon.shape[1] != 2 or len(polygon) < 3:
                raise ParameterError(
                    f"crop_polygon: needs at least 3 (x, y) vertices, got shape {polygon.shape}"
                )
            if not np.isfinite(polygon).all():
                raise ParameterError("crop_polygon: NaN or infinite vertex coordinates")
            object.__setattr__(self, "crop_polygon", tuple(map(tuple, polygon.tolist())))

    @property
    def radius(self) -> float:
        """The radius of the radius outlier test, metres."""
        return 4.0 * self.spacing if self.ror_radius is None else float(self.ror_radius)

    @property
    def neighbourhood(self) -> float:
        """The largest distance any outlier test looks at, metres (the tile halo)."""
        reach = 0.0
        if self.sor_k > 0:
            reach = max(reach, self.sor_max_distance)
        if self.ror_min_neighbours > 0:
            reach = max(reach, self.radius)
        return reach
