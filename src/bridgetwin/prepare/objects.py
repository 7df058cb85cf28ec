"""The prepare stage on a cloud in memory: crop -> voxel subsampling -> outlier tests.

The per-region scoring (:func:`score_points`) is shared with the streamed version in
:mod:`bridgetwin.prepare.workflow`, which runs it tile by tile.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from bridgetwin.core.errors import EmptyCloudError
from bridgetwin.core.types import PointCloud
from bridgetwin.prepare.config import PrepareConfig
from bridgetwin.prepare.crop import crop_mask, describe_crop
from bridgetwin.prepare.outliers import MomentSum, capped_mean, has_neighbours, neighbour_distances
from bridgetwin.prepare.subsample import voxel_subsample_index


@dataclass(frozen=True)
class PrepareReport:
    """What the prepare stage did.

    points_in : points read; points_cropped : left after the crop
    points_subsampled : left after voxel subsampling
    statistical_outliers, radius_outliers : points each test flagged (a point may be
        flagged by both); points_out : points written
    sor_threshold : the statistical test's cut on the mean neighbour distance, metres
        (nan when the test is off)
    streamed : True when the file was processed tile by tile; tiles : tiles used (1 in
        memory); out_path : the file written, or None
    """

    points_in: int
    points_cropped: int
    points_subsampled: int
    statistical_outliers: int
    radius_outliers: int
    points_out: int
    sor_threshold: float
    streamed: bool = False
    tiles: int = 1
    out_path: Path | None = None


@dataclass(frozen=True)
class Scores:
    """Outlier statistics of some subsampled points.

    mean_distance : (Q,) float64 mean distance to the ``sor_k`` nearest neighbours,
        metres, capped (see PrepareConfig.sor_max_distance); empty when the test is off
    radius_ok : (Q,) bool, True when the radius test passes (all True when it is off)
    """

    mean_distance: np.ndarray
    radius_ok: np.ndarray


def score_points(xyz: np.ndarray, query: np.ndarray, config: PrepareConfig) -> Scores:
    """Outlier statistics of ``xyz[query]`` with every point of ``xyz`` as a neighbour.

    One k-nearest-neighbour query serves both tests: the radius test passes when the
    ``ror_min_neighbours``-th neighbour lies within the radius.

    xyz : (N, 3) float64, metres, project CRS: subsampled points (a tile with its halo)
    query : (Q,) int64 indices into ``xyz``

    >>> import numpy as np
    >>> from bridgetwin.prepare.config import PrepareConfig
    >>> xyz = np.vstack([np.random.default_rng(0).uniform(0, 1, (300, 3)), [[9.0, 9.0, 9.0]]])
    >>> scores = score_points(xyz, np.arange(len(xyz)), PrepareConfig())
    >>> scores.mean_distance.shape, bool(scores.mean_distance[-1] > scores.mean_distance[:-1].max())
    ((301,), True)
    """
    sor_k = config.sor_k
    ror_n = config.ror_min_neighbours
    k = max(sor_k, ror_n)
    if k == 0 or len(query) == 0:
        return Scores(np.zeros(len(query) if sor_k else 0), np.ones(len(query), dtype=bool))
    distance = neighbour_distances(xyz, k, config.neighbourhood, query=query)
    mean = capped_mean(distance, sor_k, config.sor_max_distance) if sor_k else np.zeros(0)
    return Scores(mean, has_neighbours(distance, ror_n, config.radius))


def inlier_mask(scores: Scores, threshold: float) -> np.ndarray:
    """(Q,) bool, True for points both outlier tests keep.

    >>> import numpy as np
    >>> scores = Scores(mean_distance=np.array([0.05, 0.06, 0.9]), radius_ok=np.array([True, False, True]))
    >>> inlier_mask(scores, threshold=0.5).tolist()
    [True, False, False]
    """
    keep = scores.radius_ok.copy()
    if len(scores.mean_distance):
        keep &= scores.mean_distance <= threshold
    return keep


def apply_crop(cloud: PointCloud, config: PrepareConfig) -> PointCloud:
    """``cloud`` cut to the config's crop box and polygon.

    >>> import numpy as np
    >>> from bridgetwin.core.types import PointCloud
    >>> from bridgetwin.prepare.config import PrepareConfig
    >>> cloud = PointCloud(np.array([[0.0, 0.0, 0.0], [5.0, 0.0, 0.0], [20.0, 0.0, 0.0]]))
    >>> len(apply_crop(cloud, PrepareConfig(crop_box=(-1, -1, -1, 10, 1, 1))))
    2
    """
    mask = crop_mask(cloud.xyz, config.crop_box, config.crop_polygon)
    return cloud if mask is None else cloud.subset(mask)


def empty_crop_error(source: str, config: PrepareConfig) -> EmptyCloudError:
    """The error raised when the crop leaves no point.

    >>> from bridgetwin.prepare.config import PrepareConfig
    >>> print(empty_crop_error("scan.laz", PrepareConfig(crop_box=(0, 0, 0, 1, 1, 1))))
    scan.laz: the crop box ... removes every point; check its coordinates against the cloud's extent (bridgetwin info)
    """
    return EmptyCloudError(
        f"{source}: the {describe_crop(config.crop_box, config.crop_polygon)} removes every "
        "point; check its coordinates against the cloud's extent (bridgetwin info)"
    )


def prepare_cloud(
    cloud: PointCloud, config: PrepareConfig = PrepareConfig()
) -> tuple[PointCloud, PrepareReport]:
    """Crop, subsample and clean ``cloud`` in memory; all attributes follow the points.

    Returns the prepared cloud (points in their original order) and a report.

    >>> import numpy as np
    >>> from bridgetwin.core.types import PointCloud
    >>> from bridgetwin.prepare.config import PrepareConfig
    >>> cloud = PointCloud(np.random.default_rng(0).uniform(0, 2, (5000, 3)))
    >>> prepared, report = prepare_cloud(cloud, PrepareConfig(spacing=0.2))
    >>> report.points_in, report.points_out == len(prepared), report.points_subsampled <= 1000
    (5000, True, True)
    """
    cloud.require_points("prepare")
    cropped = apply_crop(cloud, config)
    if len(cropped) == 0:
        raise empty_crop_error(cloud.source, config)
    sub = cropped.subset(voxel_subsample_index(cropped.xyz, config.spacing))
    scores = score_points(sub.xyz, np.arange(len(sub)), config)
    threshold = (
        MomentSum.of(scores.mean_distance).threshold(config.sor_std_ratio)
        if config.sor_k > 0
        else float("nan")
    )
    keep = inlier_mask(scores, threshold)
    if not keep.any():
        raise EmptyCloudError(
            f"{cloud.source}: the outlier tests removed all {len(sub):,} points left after subsampling "
            "(a cloud this sparse or small has no neighbours to test against); raise sor_std_ratio or "
            "the radius, or turn the tests off with sor_k = 0 and ror_min_neighbours = 0"
        )
    out = sub.subset(keep)
    report = PrepareReport(
        points_in=len(cloud),
        points_cropped=len(cropped),
        points_subsampled=len(sub),
        statistical_outliers=int((scores.mean_distance > threshold).sum()),
        radius_outliers=int((~scores.radius_ok).sum()),
        points_out=len(out),
        sor_threshold=threshold,
    )
    return out, report
