"""Outlier tests: statistical (mean distance to the k nearest neighbours) and radius
(too few neighbours within a radius). Both run on KD-trees (scipy cKDTree, all cores)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from bridgetwin.core.errors import ParameterError
from bridgetwin.core.types import PointCloud
from bridgetwin.prepare.config import PrepareConfig

_DEFAULT = PrepareConfig()


@dataclass(frozen=True)
class MomentSum:
    """Count, mean and sum of squared deviations of a statistic; parts of a large
    cloud combine exactly enough for a global mean/std without holding every value."""

    count: int = 0
    mean: float = 0.0
    m2: float = 0.0

    @staticmethod
    def of(values: np.ndarray) -> MomentSum:
        values = np.asarray(values, dtype=np.float64)
        if len(values) == 0:
            return MomentSum()
        mean = float(values.mean())
        return MomentSum(len(values), mean, float(((values - mean) ** 2).sum()))

    def __add__(self, other: MomentSum) -> MomentSum:
        """Chan et al.'s pairwise combination of two moment sums."""
        n = self.count + other.count
        if n == 0:
            return MomentSum()
        delta = other.mean - self.mean
        mean = self.mean + delta * other.count / n
        m2 = self.m2 + other.m2 + delta * delta * self.count * other.count / n
        return MomentSum(n, mean, m2)

    @property
    def std(self) -> float:
        """Population standard deviation (ddof = 0, as Open3D and PCL use)."""
        return float(np.sqrt(self.m2 / self.count)) if self.count else 0.0

    def threshold(self, std_ratio: float) -> float:
        """Mean + ``std_ratio`` x std: the statistical test's cut."""
        return self.mean + std_ratio * self.std


def neighbour_distances(
    xyz: np.ndarray,
    k: int,
    max_distance: float = np.inf,
    query: np.ndarray | None = None,
    tree: cKDTree | None = None,
) -> np.ndarray:
    """(Q, k) float64 distances, metres, from each query point to its ``k`` nearest other
    points of ``xyz``, increasing; ``inf`` where fewer than ``k`` lie within
    ``max_distance``.

    xyz : (N, 3) float64, metres, project CRS: the points searched (queries among them)
    query : (Q,) int indices into ``xyz`` of the points asked about; None = all
    tree : a cKDTree of ``xyz`` when one is at hand
    """
    _check_k(k)
    xyz = np.asarray(xyz, dtype=np.float64)
    points = xyz if query is None else xyz[query]
    if len(points) == 0:
        return np.zeros((0, k), dtype=np.float64)
    tree = cKDTree(xyz) if tree is None else tree
    bound = float(max_distance) if np.isfinite(max_distance) else np.inf
    distance, _ = tree.query(points, k=k + 1, distance_upper_bound=bound, workers=-1)
    return np.asarray(distance).reshape(len(points), k + 1)[:, 1:]  # drop the point itself


def capped_mean(distance: np.ndarray, k: int, max_distance: float = np.inf) -> np.ndarray:
    """(Q,) mean of the first ``k`` columns of ``distance`` (Q, >= k) with every value
    (and every missing neighbour, ``inf``) counted as at most ``max_distance``."""
    return np.minimum(distance[:, :k], max_distance).mean(axis=1)


def mean_neighbour_distance(
    xyz: np.ndarray, k: int, max_distance: float = np.inf, query: np.ndarray | None = None
) -> np.ndarray:
    """(Q,) float64 mean distance, metres, from each query point to its ``k`` nearest
    other points of ``xyz`` (N, 3); distances above ``max_distance`` (and missing
    neighbours) count as ``max_distance``. ``query`` indexes ``xyz``; None = all."""
    distance = neighbour_distances(xyz, k, max_distance, query)
    return capped_mean(distance, k, max_distance)


def has_neighbours(distance: np.ndarray, count: int, radius: float) -> np.ndarray:
    """(Q,) bool, True where at least ``count`` neighbours lie within ``radius`` metres,
    from sorted neighbour distances (Q, >= count)."""
    if count == 0:
        return np.ones(len(distance), dtype=bool)
    return distance[:, count - 1] <= radius


def statistical_outlier_mask(
    xyz: np.ndarray,
    k: int = _DEFAULT.sor_k,
    std_ratio: float = _DEFAULT.sor_std_ratio,
    max_distance: float = _DEFAULT.sor_max_distance,
) -> np.ndarray:
    """(N,) bool, True for inliers: mean distance to the ``k`` nearest neighbours at most
    the global mean + ``std_ratio`` x std of that statistic (Open3D / PCL rule).

    xyz : (N, 3) float64, metres, project CRS
    max_distance : neighbour distance cap, metres (``np.inf`` = no cap, as Open3D)
    """
    _check_ratio(std_ratio)
    mean = mean_neighbour_distance(xyz, k, max_distance)
    if len(mean) == 0:
        return np.zeros(0, dtype=bool)
    return mean <= MomentSum.of(mean).threshold(std_ratio)


def radius_outlier_mask(
    xyz: np.ndarray,
    radius: float = _DEFAULT.radius,
    min_neighbours: int = _DEFAULT.ror_min_neighbours,
) -> np.ndarray:
    """(N,) bool, True for inliers: at least ``min_neighbours`` other points within
    ``radius`` metres. xyz : (N, 3) float64, metres, project CRS."""
    if not radius > 0:
        raise ParameterError(f"radius: must be > 0 metres, got {radius!r}")
    if isinstance(min_neighbours, bool) or min_neighbours < 0:
        raise ParameterError(f"min_neighbours: must be an integer >= 0, got {min_neighbours!r}")
    if min_neighbours == 0:
        return np.ones(len(xyz), dtype=bool)
    distance = neighbour_distances(xyz, min_neighbours, radius)
    return has_neighbours(distance, min_neighbours, radius)


def remove_statistical_outliers(
    cloud: PointCloud,
    k: int = _DEFAULT.sor_k,
    std_ratio: float = _DEFAULT.sor_std_ratio,
    max_distance: float = _DEFAULT.sor_max_distance,
) -> PointCloud:
    """``cloud`` without its statistical outliers (see :func:`statistical_outlier_mask`);
    all attributes follow the kept points."""
    return cloud.subset(statistical_outlier_mask(cloud.xyz, k, std_ratio, max_distance))


def remove_radius_outliers(
    cloud: PointCloud,
    radius: float = _DEFAULT.radius,
    min_neighbours: int = _DEFAULT.ror_min_neighbours,
) -> PointCloud:
    """``cloud`` without points that have fewer than ``min_neighbours`` others within
    ``radius`` metres; all attributes follow the kept points."""
    return cloud.subset(radius_outlier_mask(cloud.xyz, radius, min_neighbours))


def _check_k(k: int) -> None:
    if isinstance(k, bool) or not isinstance(k, (int, np.integer)) or k < 1:
        raise ParameterError(f"k: the number of neighbours must be an integer >= 1, got {k!r}")


def _check_ratio(std_ratio: float) -> None:
    if not std_ratio > 0:
        raise ParameterError(f"std_ratio: must be > 0, got {std_ratio!r}")
