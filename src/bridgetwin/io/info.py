"""A summary of a point cloud file: count, bounds, attributes, spacing, labels.

LAS/LAZ files are summarised from their header and streamed chunk by chunk, so a file
larger than memory can be described; other formats are read whole.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from bridgetwin.core.classes import class_name
from bridgetwin.core.types import PointCloud
from bridgetwin.io.config import DEFAULT_IO, CloudIOConfig
from bridgetwin.io.las import iter_las_chunks, las_info
from bridgetwin.io.registry import format_of, read_cloud

log = logging.getLogger(__name__)

#: ``progress(step, points done, points in all)``
Progress = Callable[[str, int, int], None]


@dataclass(frozen=True)
class CloudInfo:
    """What :func:`cloud_info` found in a point cloud file.

    path : the file; format : its type from the extension (LAS, LAZ, E57, PLY, XYZ, ...)
    count : number of points
    bounds : (2, 3) float64 metres, file CRS (row 0 minimum, row 1 maximum), or None
        for an empty cloud
    attributes : optional attributes present (names of :meth:`PointCloud.attributes`)
    spacing : estimated point spacing, metres (median nearest-neighbour distance of a
        random sample), or None with fewer than 2 points
    label_counts : class name -> number of points, for the labels present
    instance_counts : class name -> number of distinct instances (instance id > 0)
    details : format specific facts (LAS version, point format, compression)
    """

    path: Path
    format: str
    count: int
    bounds: np.ndarray | None
    attributes: tuple[str, ...]
    classes: dict[int, str]
    crs: str | None
    origin: np.ndarray
    spacing: float | None
    label_counts: dict[str, int]
    instance_counts: dict[str, int]
    details: dict[str, object]

    def to_json(self) -> dict:
        """A JSON-serialisable dict of this summary."""
        return {
            "path": str(self.path),
            "format": self.format,
            "count": self.count,
            "bounds": None if self.bounds is None else self.bounds.tolist(),
            "attributes": list(self.attributes),
            "classes": {str(k): v for k, v in sorted(self.classes.items())},
            "crs": self.crs,
            "origin": self.origin.tolist(),
            "spacing": self.spacing,
            "label_counts": self.label_counts,
            "instance_counts": self.instance_counts,
            **self.details,
        }


# Sliding-midpoint splits without shrinking the node boxes build a KD-tree of millions of
# points about twice as fast as the default median splits; queries are as fast, answers
# the same (measured in bench/info_speed.py).
_FAST_BUILD = {"balanced_tree": False, "compact_nodes": False}


def spacing_sample(count: int, config: CloudIOConfig = DEFAULT_IO) -> np.ndarray:
    """Sorted indices of the seeded random sample (at most ``config.spacing_sample``) of
    ``count`` points used to estimate the spacing; (S,) int64."""
    rng = np.random.default_rng(config.seed)
    size = min(config.spacing_sample, count)
    return np.sort(rng.choice(count, size=size, replace=False)).astype(np.int64)


def cloud_spacing(xyz: np.ndarray, config: CloudIOConfig = DEFAULT_IO) -> float | None:
    """Median distance, metres, from each point of a seeded sample of ``xyz`` to its
    nearest other point; None with fewer than 2 points (a summary, not a requirement:
    :func:`bridgetwin.mesh.robust.estimate_spacing` is the one that raises).

    xyz : (N, 3) float64, metres. Up to ``config.spacing_sample`` points (see
    :func:`spacing_sample`) are queried against one KD-tree of every point, on all cores.

    >>> cloud_spacing(np.array([[0.0, 0, 0], [0.5, 0, 0], [2.0, 0, 0]]))
    0.5
    """
    from scipy.spatial import cKDTree

    if len(xyz) < 2:
        return None
    index = spacing_sample(len(xyz), config)
    distance, _ = cKDTree(xyz, **_FAST_BUILD).query(xyz[index], k=2, workers=-1)
    return float(np.median(distance[:, 1]))


def sample_spacing(
    sample_xyz: np.ndarray, sample_index: np.ndarray, blocks: Iterable[tuple[int, np.ndarray]]
) -> float | None:
    """:func:`cloud_spacing` of a cloud that is never in memory at once: the median
    distance, metres, from each sample point to its nearest other point of the cloud.

    sample_xyz : (S, 3) float64, metres; the sample points
    sample_index : (S,) int64, their indices in the whole cloud
    blocks : (start index, (B, 3) float64 points) covering the whole cloud in order

    The sample is a part of the cloud, so each point's nearest other sample point bounds
    its answer from the start; a block is only searched (KD-tree, all cores) for the
    points whose bound reaches the block's bounding box, within that bound (points of like
    bounds searched together). The result is the same as one KD-tree over every point.
    None when the sample has fewer than 2 points.
    """
    from scipy.spatial import cKDTree

    if len(sample_xyz) < 2:
        return None
    best = cKDTree(sample_xyz, **_FAST_BUILD).query(sample_xyz, k=2, workers=-1)[0][:, 1]
    for start, block in blocks:
        if len(block) == 0:
            continue
        low, high = block.min(axis=0), block.max(axis=0)
        gap = np.linalg.norm(np.maximum(0.0, np.maximum(low - sample_xyz, sample_xyz - high)), axis=1)
        todo = np.flatnonzero(gap < best)
        if len(todo) == 0:
            continue
        tree = cKDTree(block, **_FAST_BUILD)
        # a search costs the points within its bound: query points of like bounds together
        # (within a factor 2), so a few isolated points do not widen every search
        octave = np.floor(np.log2(best[todo]))
        for level in np.unique(octave):
            group = todo[octave == level]
            distance, _ = tree.query(sample_xyz[group], k=2, distance_upper_bound=float(best[group].max()), workers=-1)
            own = (sample_index[group] >= start) & (sample_index[group] < start + len(block))
            best[group] = np.minimum(best[group], np.where(own, distance[:, 1], distance[:, 0]))
    return float(np.median(best))


class _Tally:
    """Label and instance counts accumulated over chunks."""

    def __init__(self) -> None:
        self.labels = np.zeros(256, dtype=np.int64)
        self.pairs: set[tuple[int, int]] = set()

    def add(self, cloud: PointCloud) -> None:
        if cloud.label is None:
            return
        self.labels += np.bincount(cloud.label, minlength=256)
        if cloud.instance is not None:
            keep = cloud.instance > 0
            keys = (cloud.label[keep].astype(np.int64) << 32) | cloud.instance[keep].astype(np.int64)
            keys = np.unique(keys)  # 1-D int64 keys sort far faster than rows
            self.pairs.update(zip((keys >> 32).tolist(), (keys & 0xFFFFFFFF).tolist()))

    def label_counts(self, classes: dict[int, str]) -> dict[str, int]:
        return {class_name(classes, k): int(v) for k, v in enumerate(self.labels) if v > 0}

    def instance_counts(self, classes: dict[int, str]) -> dict[str, int]:
        counts: dict[str, int] = {}
        for label, _ in sorted(self.pairs):
            name = class_name(classes, label)
            counts[name] = counts.get(name, 0) + 1
        return counts


def cloud_info(path: str | Path, config: CloudIOConfig = DEFAULT_IO, progress: Progress | None = None) -> CloudInfo:
    """Summarise the point cloud file ``path`` (any registered format).

    progress : called as ``progress(step, points done, points in all)`` while a LAS/LAZ
        file is streamed, step "read" (and "spacing" for the second pass of a file above
        ``config.info_memory_points``)
    """
    path = Path(path)
    fmt = format_of(path)
    if fmt.name == "LAS":
        return _las_summary(path, config, progress or _silent)
    cloud = read_cloud(path)
    tally = _Tally()
    tally.add(cloud)
    bounds = None if len(cloud) == 0 else np.array([cloud.xyz.min(axis=0), cloud.xyz.max(axis=0)])
    return CloudInfo(
        path=path,
        format=path.suffix.lstrip(".").upper(),
        count=len(cloud),
        bounds=bounds,
        attributes=tuple(cloud.attributes()),
        classes=cloud.classes,
        crs=cloud.crs,
        origin=cloud.origin,
        spacing=cloud_spacing(cloud.xyz, config=config),
        label_counts=tally.label_counts(cloud.classes),
        instance_counts=tally.instance_counts(cloud.classes),
        details={},
    )


def _silent(step: str, done: int, total: int) -> None:
    pass


def _las_summary(path: Path, config: CloudIOConfig, progress: Progress) -> CloudInfo:
    """Counts and the spacing sample in one streamed pass; the spacing from one KD-tree
    of the coordinates kept in memory, or, for files above ``config.info_memory_points``,
    from a second pass block by block (:func:`sample_spacing`)."""
    header = las_info(path)
    picks = spacing_sample(header.count, config)
    keep_all = header.count <= config.info_memory_points
    tally, parts, kept, done, attributes = _Tally(), [], [], 0, None
    for chunk in iter_las_chunks(path, config=config):
        tally.add(chunk)
        attributes = chunk.attributes() if attributes is None else attributes
        low, high = np.searchsorted(picks, [done, done + len(chunk)])
        parts.append(chunk.xyz[picks[low:high] - done])
        if keep_all:
            kept.append(chunk.xyz)
        done += len(chunk)
        progress("read", done, header.count)
    log.info("streamed %s: %d points", path, done)
    spacing, start = None, time.perf_counter()
    if header.count >= 2 and keep_all:
        spacing = cloud_spacing(np.concatenate(kept), config)
    elif header.count >= 2:
        spacing = sample_spacing(np.concatenate(parts), picks, _las_blocks(path, config, progress, header.count))
    log.info("spacing of %d sampled points (%s) in %.2f s", len(picks),
             "one KD-tree" if keep_all else "second pass, block by block", time.perf_counter() - start)
    return CloudInfo(
        path=path,
        format=path.suffix.lstrip(".").upper(),
        count=header.count,
        bounds=header.bounds if header.count else None,
        attributes=tuple(attributes or header.attributes),
        classes=header.classes,
        crs=header.crs,
        origin=header.origin,
        spacing=spacing,
        label_counts=tally.label_counts(header.classes),
        instance_counts=tally.instance_counts(header.classes),
        details={
            "las_version": header.version,
            "point_format": header.point_format,
            "compressed": header.compressed,
        },
    )


def _las_blocks(path: Path, config: CloudIOConfig, progress: Progress, total: int) -> Iterator[tuple[int, np.ndarray]]:
    start = 0
    for chunk in iter_las_chunks(path, config=config):
        yield start, chunk.xyz
        start += len(chunk)
        progress("spacing", start, total)


def info_tables(info: CloudInfo) -> list:
    """Rich tables for people: the summary, then points and instances per class."""
    from rich.table import Table

    summary = Table(title=str(info.path), show_header=False, title_justify="left")
    summary.add_column("field", style="bold")
    summary.add_column("value")
    summary.add_row("format", info.format)
    summary.add_row("points", f"{info.count:,}")
    if info.bounds is not None:
        for axis, name in enumerate("xyz"):
            low, high = info.bounds[:, axis]
            summary.add_row(f"{name} range", f"{low:.3f} .. {high:.3f}  ({high - low:.3f} m)")
    summary.add_row("attributes", ", ".join(info.attributes) or "none")
    summary.add_row("spacing", "n/a" if info.spacing is None else f"{info.spacing:.4f} m")
    summary.add_row("crs", info.crs or "unknown")
    summary.add_row("origin", ", ".join(f"{v:.3f}" for v in info.origin))
    for key, value in info.details.items():
        summary.add_row(key.replace("_", " "), str(value))
    tables = [summary]
    if info.label_counts:
        per_class = Table(title="classes", title_justify="left")
        per_class.add_column("class")
        per_class.add_column("points", justify="right")
        per_class.add_column("instances", justify="right")
        for name, count in info.label_counts.items():
            per_class.add_row(name, f"{count:,}", str(info.instance_counts.get(name, 0)))
        tables.append(per_class)
    return tables
