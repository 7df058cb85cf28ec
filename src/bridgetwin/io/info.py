"""A summary of a point cloud file: count, bounds, attributes, spacing, labels.

LAS/LAZ files are summarised from their header and streamed chunk by chunk, so a file
larger than memory can be described; other formats are read whole.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from bridgetwin.core.classes import class_name
from bridgetwin.core.types import PointCloud
from bridgetwin.io.config import DEFAULT_IO, CloudIOConfig
from bridgetwin.io.las import iter_las_chunks, las_info
from bridgetwin.io.registry import format_of, read_cloud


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


def spacing_sample(count: int, config: CloudIOConfig = DEFAULT_IO) -> np.ndarray:
    """Sorted indices of the seeded random sample (at most ``config.spacing_sample``) of
    ``count`` points used to estimate the spacing; (S,) int64."""
    rng = np.random.default_rng(config.seed)
    size = min(config.spacing_sample, count)
    return np.sort(rng.choice(count, size=size, replace=False)).astype(np.int64)


def sample_spacing(
    sample_xyz: np.ndarray, sample_index: np.ndarray, blocks: Iterable[tuple[int, np.ndarray]]
) -> float | None:
    """Median distance, metres, from each sample point to its nearest other point.

    sample_xyz : (S, 3) float64, metres; the sample points
    sample_index : (S,) int64, their indices in the whole cloud
    blocks : (start index, (B, 3) float64 points) covering the whole cloud in order; each
        block gets its own KD-tree, so the cloud never has to be in memory at once
    Returns None when no sample point has a neighbour.
    """
    from scipy.spatial import cKDTree

    if len(sample_xyz) == 0:
        return None
    best = np.full(len(sample_xyz), np.inf)
    for start, block in blocks:
        if len(block) == 0:
            continue
        bound = float(best.max())
        distance, _ = cKDTree(block).query(sample_xyz, k=2, distance_upper_bound=bound)
        inside = (sample_index >= start) & (sample_index < start + len(block))
        np.minimum(best, np.where(inside, distance[:, 1], distance[:, 0]), out=best)
    best = best[np.isfinite(best)]
    return float(np.median(best)) if len(best) else None


def estimate_spacing(xyz: np.ndarray, config: CloudIOConfig = DEFAULT_IO) -> float | None:
    """Median nearest-neighbour distance, metres, of a seeded sample of ``xyz``.

    xyz : (N, 3) float64, metres. Up to ``config.spacing_sample`` points are queried
    against KD-trees of blocks of ``config.chunk_size`` points. None with < 2 points.
    """
    if len(xyz) < 2:
        return None
    index = spacing_sample(len(xyz), config)
    step = config.chunk_size
    blocks = ((start, xyz[start : start + step]) for start in range(0, len(xyz), step))
    return sample_spacing(xyz[index], index, blocks)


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


def cloud_info(path: str | Path, config: CloudIOConfig = DEFAULT_IO) -> CloudInfo:
    """Summarise the point cloud file ``path`` (any registered format)."""
    path = Path(path)
    fmt = format_of(path)
    if fmt.name == "LAS":
        return _las_summary(path, config)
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
        spacing=estimate_spacing(cloud.xyz, config=config),
        label_counts=tally.label_counts(cloud.classes),
        instance_counts=tally.instance_counts(cloud.classes),
        details={},
    )


def _las_summary(path: Path, config: CloudIOConfig) -> CloudInfo:
    """Counts and the spacing sample in one streamed pass; the sample's neighbours from the
    coordinates kept in memory, or from a second pass for files above
    ``config.info_memory_points``."""
    header = las_info(path)
    picks = spacing_sample(header.count, config)
    keep_all = header.count <= config.info_memory_points
    tally, parts, blocks, done, attributes = _Tally(), [], [], 0, None
    for chunk in iter_las_chunks(path, config=config):
        tally.add(chunk)
        attributes = chunk.attributes() if attributes is None else attributes
        low, high = np.searchsorted(picks, [done, done + len(chunk)])
        parts.append(chunk.xyz[picks[low:high] - done])
        if keep_all:
            blocks.append((done, chunk.xyz))
        done += len(chunk)
    sample = np.concatenate(parts) if parts else np.zeros((0, 3))
    spacing = None
    if header.count >= 2:
        source = blocks if keep_all else _las_blocks(path, config)
        spacing = sample_spacing(sample, picks, source)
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


def _las_blocks(path: Path, config: CloudIOConfig) -> Iterator[tuple[int, np.ndarray]]:
    start = 0
    for chunk in iter_las_chunks(path, config=config):
        yield start, chunk.xyz
        start += len(chunk)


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
