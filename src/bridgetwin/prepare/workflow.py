"""The prepare stage on files, streamed tile by tile for LAS/LAZ larger than memory.

Streaming never holds the whole cloud:

1. The file is read in chunks; each chunk is cropped and its points are appended to
   temporary tile files on disk. Tiles are squares in plan aligned to the voxel grid, so
   a voxel belongs to exactly one tile core. Each tile also receives a halo: the points of
   the voxels within :attr:`PrepareConfig.neighbourhood` of its core.
2. Each tile is subsampled (a voxel's winner depends only on that voxel's points, so the
   halo's subsampled points are the true ones) and its core points are scored against
   core + halo; since no test looks further than the halo, the scores equal the in-memory
   ones. Scores are stored beside the points and the statistical test's mean and standard
   deviation are accumulated.
3. The global cut is applied tile by tile and the kept points are appended to the output.

Memory is bounded by the chunk size and the points of one tile (set from
:attr:`PrepareConfig.tile_points` and the scan's plan density), not by the file size.
"""

from __future__ import annotations

import math
import tempfile
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from bridgetwin.core.errors import EmptyCloudError, InputFileError, ParameterError
from bridgetwin.io.atomic import remove_leftovers, tiles_prefix
from bridgetwin.io.lock import output_lock
from bridgetwin.core.types import PointCloud
from bridgetwin.prepare.config import PrepareConfig
from bridgetwin.prepare.crop import crop_mask
from bridgetwin.prepare.outliers import MomentSum
from bridgetwin.prepare.objects import (
    PrepareReport,
    Scores,
    empty_crop_error,
    inlier_mask,
    prepare_cloud,
    score_points,
)
from bridgetwin.prepare.subsample import voxel_keys, voxel_subsample_index

if TYPE_CHECKING:
    from bridgetwin.io.las import LasInfo

LAS_SUFFIXES = (".las", ".laz")

Progress = Callable[[str, int, int], None]
"""progress(step, done, total): step is "read", "score" or "write"; done/total count
points for "read" and tiles for the others."""

_ATTRIBUTE_FIELDS = {
    "intensity": ("intensity", "<u2", ()),
    "rgb": ("rgb", "<u2", (3,)),
    "normals": ("normals", "<f4", (3,)),
    "label": ("label", "u1", ()),
    "instance": ("instance", "<i4", ()),
}


def prepare_file(
    in_path: str | Path,
    out_path: str | Path,
    config: PrepareConfig = PrepareConfig(),
    progress: Progress | None = None,
    stream: bool | None = None,
    work_dir: str | Path | None = None,
) -> PrepareReport:
    """Prepare the point cloud file ``in_path`` into ``out_path``; returns the report.

    stream : True = tile by tile (LAS/LAZ input and output only), False = in memory,
        None = stream when the LAS/LAZ file would not fit comfortably in the memory
        available now (see :attr:`PrepareConfig.memory_bytes_per_point`). Other formats
        are always read in memory.
    work_dir : folder for the temporary tiles (default: beside ``out_path``); removed after.

    The output is written atomically: after a failure nothing is left under ``out_path``.

    >>> import tempfile
    >>> from pathlib import Path
    >>> import numpy as np
    >>> from bridgetwin.core.types import PointCloud
    >>> from bridgetwin.io import write_cloud
    >>> folder = Path(tempfile.mkdtemp())
    >>> _ = write_cloud(PointCloud(np.random.default_rng(0).uniform(0, 2, (5000, 3))), folder / "scan.laz")
    >>> report = prepare_file(folder / "scan.laz", folder / "prepared.laz", PrepareConfig(spacing=0.2))
    >>> report.points_in, report.streamed, Path(report.out_path).name
    (5000, False, 'prepared.laz')
    """
    from bridgetwin.io.registry import format_of

    in_path, out_path = Path(in_path), Path(out_path)
    format_of(out_path)  # an unknown output extension fails before any work
    if out_path.resolve() == in_path.resolve():
        raise ParameterError(f"{out_path}: output would overwrite the input; give another name")
    if stream is None:
        stream = should_stream(in_path, config)
    if stream:
        for path, what in ((in_path, "input"), (out_path, "output")):
            if path.suffix.lower() not in LAS_SUFFIXES:
                raise ParameterError(
                    f"{path}: streaming needs a .las/.laz {what}; convert it or use --no-stream"
                )
    if not in_path.is_file():
        raise InputFileError(f"{in_path}: point cloud not found; check the path")
    with output_lock(out_path, folder=False):
        if not stream:
            return _prepare_in_memory(in_path, out_path, config, progress)
        return _prepare_streamed(in_path, out_path, config, progress, work_dir)


def should_stream(path: str | Path, config: PrepareConfig = PrepareConfig()) -> bool:
    """True when the LAS/LAZ file ``path`` is too large to prepare in memory now.

    >>> import tempfile
    >>> from pathlib import Path
    >>> import numpy as np
    >>> from bridgetwin.core.types import PointCloud
    >>> from bridgetwin.io import write_cloud
    >>> path = write_cloud(PointCloud(np.zeros((10, 3))), Path(tempfile.mkdtemp()) / "scan.laz")
    >>> should_stream(path)
    False
    """
    import psutil

    from bridgetwin.io.las import las_info

    path = Path(path)
    if path.suffix.lower() not in LAS_SUFFIXES:
        return False
    need = las_info(path).count * config.memory_bytes_per_point
    return need > config.memory_share * psutil.virtual_memory().available


def _prepare_in_memory(
    in_path: Path, out_path: Path, config: PrepareConfig, progress: Progress | None
) -> PrepareReport:
    from bridgetwin.io.registry import read_cloud, write_cloud

    _report(progress, "read", 0, 1)
    cloud = read_cloud(in_path)
    _report(progress, "read", 1, 1)
    _report(progress, "score", 0, 1)
    out, report = prepare_cloud(cloud, config)
    _report(progress, "score", 1, 1)
    _report(progress, "write", 0, 1)
    write_cloud(out, out_path)
    _report(progress, "write", 1, 1)
    return replace(report, out_path=out_path)


# --- tiles -------------------------------------------------------------------------------


@dataclass(frozen=True)
class TileGrid:
    """Square plan tiles aligned to the voxel grid.

    spacing : voxel edge, metres; voxels_per_tile : tile edge in voxels
    halo : halo width in voxels (<= voxels_per_tile)
    Tile (i, j) has the voxels with x index in [i*v, (i+1)*v) and y index in [j*v, (j+1)*v).
    """

    spacing: float
    voxels_per_tile: int
    halo: int

    @staticmethod
    def for_scan(
        count: int, bounds: np.ndarray, sample: np.ndarray, config: PrepareConfig
    ) -> TileGrid:
        """A grid whose tiles hold about ``config.tile_points`` points.

        The plan density is the larger of two estimates: the file's mean over its
        bounding box (``count`` points in ``bounds`` (2, 3), metres), and the density of
        ``sample`` (the first chunk, (N, 3) float64, metres) per occupied plan cell of
        edge ``config.density_cell``. The second keeps tiles small when the bounding box is
        mostly empty (a long skewed bridge, scans far apart), the first when the first
        chunk is sparser than the rest.
        """
        halo = math.ceil(config.neighbourhood / config.spacing) + 1 if config.neighbourhood else 0
        extent = np.maximum(bounds[1, :2] - bounds[0, :2], config.density_cell)
        mean_density = max(count, 1) / float(extent[0] * extent[1])  # points per m^2
        cells = np.unique(np.floor(sample[:, :2] / config.density_cell).astype(np.int64), axis=0)
        sample_density = len(sample) / (max(len(cells), 1) * config.density_cell**2)
        edge = math.sqrt(config.tile_points / max(mean_density, sample_density))
        voxels = max(math.ceil(edge / config.spacing), 2 * halo, 1)
        return TileGrid(config.spacing, voxels, halo)

    def tile_of(self, keys: np.ndarray) -> np.ndarray:
        """(N, 2) int64 tile index of voxel keys (N, 3)."""
        return np.floor_divide(keys[:, :2], self.voxels_per_tile)

    def assign(self, keys: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Every (tile, point) pair of core and halo membership, grouped by tile with the
        points in their input order: (P, 2) int64 tiles and (P,) int64 point indices."""
        tiles = self.tile_of(keys)
        local = keys[:, :2] - tiles * self.voxels_per_tile
        near = {
            -1: local < self.halo,
            0: np.ones(local.shape, dtype=bool),
            1: local >= self.voxels_per_tile - self.halo,
        }
        parts_tile, parts_index = [], []
        for dx in (-1, 0, 1):
            for dy in (-1, 0, 1):
                selected = np.flatnonzero(near[dx][:, 0] & near[dy][:, 1])
                if len(selected):
                    parts_tile.append(tiles[selected] + (dx, dy))
                    parts_index.append(selected)
        tile = np.concatenate(parts_tile)
        index = np.concatenate(parts_index)
        order = np.lexsort((index, tile[:, 1], tile[:, 0]))
        return tile[order], index[order]


def _record_dtype(attributes: tuple[str, ...]) -> np.dtype:
    fields = [("xyz", "<f8", (3,))]
    fields += [_ATTRIBUTE_FIELDS[name] for name in attributes]
    return np.dtype(fields)


def _to_records(cloud: PointCloud, dtype: np.dtype, attributes: tuple[str, ...]) -> np.ndarray:
    records = np.zeros(len(cloud), dtype=dtype)
    records["xyz"] = cloud.xyz
    for name in attributes:
        value = getattr(cloud, name)
        if value is not None:  # a chunk may lack an all-zero attribute: it stays zero
            records[name] = value
    return records


def _from_records(records: np.ndarray, attributes: tuple[str, ...], meta: PointCloud) -> PointCloud:
    values = {name: records[name] for name in attributes}
    return PointCloud(
        records["xyz"],
        classes=meta.classes,
        origin=meta.origin,
        crs=meta.crs,
        source=meta.source,
        **values,
    )


def _prepare_streamed(
    in_path: Path,
    out_path: Path,
    config: PrepareConfig,
    progress: Progress | None,
    work_dir: str | Path | None,
) -> PrepareReport:
    from bridgetwin.io.las import las_info

    info = las_info(in_path)
    if info.count == 0:
        raise EmptyCloudError(f"{in_path}: the point cloud is empty; prepare needs points")
    attributes = tuple(name for name in _ATTRIBUTE_FIELDS if name in info.attributes)
    folder = Path(work_dir) if work_dir is not None else out_path.parent
    folder.mkdir(parents=True, exist_ok=True)
    if work_dir is not None:
        remove_leftovers(folder, out_path.stem)
    with tempfile.TemporaryDirectory(prefix=tiles_prefix(out_path), dir=folder) as tmp:
        tmp = Path(tmp)
        meta, cropped, tiles, layout = _distribute(in_path, info, attributes, config, tmp, progress)
        if cropped == 0:
            raise empty_crop_error(str(in_path), config)
        moments = _score_tiles(tiles, layout, config, tmp, progress)
        threshold = moments.threshold(config.sor_std_ratio) if config.sor_k > 0 else float("nan")
        counts = _write_tiles(tiles, layout, config, threshold, meta, tmp, out_path, progress)
    return PrepareReport(
        points_in=info.count,
        points_cropped=cropped,
        points_subsampled=counts["subsampled"],
        statistical_outliers=counts["statistical"],
        radius_outliers=counts["radius"],
        points_out=counts["out"],
        sor_threshold=threshold,
        streamed=True,
        tiles=len(tiles),
        out_path=out_path,
    )


@dataclass(frozen=True)
class _Layout:
    grid: TileGrid
    attributes: tuple[str, ...]
    dtype: np.dtype


def _tile_path(folder: Path, tile: tuple[int, int]) -> Path:
    return folder / f"points_{tile[0]}_{tile[1]}.bin"


def _scored_path(folder: Path, tile: tuple[int, int]) -> Path:
    return folder / f"scored_{tile[0]}_{tile[1]}.npy"


def _distribute(
    in_path: Path,
    info: LasInfo,
    attributes: tuple[str, ...],
    config: PrepareConfig,
    folder: Path,
    progress: Progress | None,
) -> tuple[PointCloud, int, list[tuple[int, int]], _Layout]:
    """Pass 1: crop each chunk and append its points to their tile files (core + halo).

    Returns the first chunk (for the class table, origin and CRS), the number of points
    left after the crop, the tiles that received points (sorted) and the tile layout,
    chosen from the first chunk.
    """
    from bridgetwin.io.las import iter_las_chunks

    meta = None
    layout = None
    cropped = 0
    read = 0
    tiles: set[tuple[int, int]] = set()
    for chunk in iter_las_chunks(in_path, config.chunk_size):
        if meta is None:
            meta = chunk
            grid = TileGrid.for_scan(info.count, info.bounds, chunk.xyz, config)
            layout = _Layout(grid, attributes, _record_dtype(attributes))
        read += len(chunk)
        mask = crop_mask(chunk.xyz, config.crop_box, config.crop_polygon)
        if mask is not None:
            chunk = chunk.subset(mask)
        cropped += len(chunk)
        if len(chunk):
            records = _to_records(chunk, layout.dtype, layout.attributes)
            tile, index = layout.grid.assign(voxel_keys(chunk.xyz, config.spacing))
            starts = np.flatnonzero(np.r_[True, (tile[1:] != tile[:-1]).any(axis=1)])
            ends = np.r_[starts[1:], len(tile)]
            for start, end in zip(starts, ends):
                key = (int(tile[start, 0]), int(tile[start, 1]))
                with open(_tile_path(folder, key), "ab") as handle:
                    records[index[start:end]].tofile(handle)
                tiles.add(key)
        _report(progress, "read", read, info.count)
    if meta is None:
        raise EmptyCloudError(f"{in_path}: the point cloud is empty; prepare needs points")
    return meta, cropped, sorted(tiles), layout


def _score_tiles(
    tiles: list[tuple[int, int]],
    layout: _Layout,
    config: PrepareConfig,
    folder: Path,
    progress: Progress | None,
) -> MomentSum:
    """Pass 2: subsample each tile with its halo, score its core points, store them with
    their scores and accumulate the statistical test's moments."""
    moments = MomentSum()
    scored_dtype = np.dtype(layout.dtype.descr + [("score", "<f8"), ("radius_ok", "?")])
    for done, tile in enumerate(tiles, start=1):
        path = _tile_path(folder, tile)
        records = np.fromfile(path, dtype=layout.dtype)
        path.unlink()
        records = records[voxel_subsample_index(records["xyz"], config.spacing)]
        keys = voxel_keys(records["xyz"], config.spacing)
        core = np.flatnonzero((layout.grid.tile_of(keys) == tile).all(axis=1))
        scores = score_points(records["xyz"], core, config)
        scored = np.zeros(len(core), dtype=scored_dtype)
        for name in layout.dtype.names:
            scored[name] = records[name][core]
        if config.sor_k > 0:
            scored["score"] = scores.mean_distance
            moments = moments + MomentSum.of(scores.mean_distance)
        scored["radius_ok"] = scores.radius_ok
        np.save(_scored_path(folder, tile), scored)
        _report(progress, "score", done, len(tiles))
    return moments


def _write_tiles(
    tiles: list[tuple[int, int]],
    layout: _Layout,
    config: PrepareConfig,
    threshold: float,
    meta: PointCloud,
    folder: Path,
    out_path: Path,
    progress: Progress | None,
) -> dict[str, int]:
    """Pass 3: apply the global cut tile by tile and append the kept points."""
    from bridgetwin.io.las import LasChunkWriter

    counts = {"subsampled": 0, "statistical": 0, "radius": 0, "out": 0}
    with LasChunkWriter(
        out_path, meta.classes, meta.origin, meta.crs, extra=layout.attributes
    ) as writer:
        for done, tile in enumerate(tiles, start=1):
            scored = np.load(_scored_path(folder, tile))
            mean = scored["score"] if config.sor_k > 0 else np.zeros(0)
            keep = inlier_mask(Scores(mean, scored["radius_ok"]), threshold)
            writer.write(_from_records(scored[keep], layout.attributes, meta))
            counts["subsampled"] += len(scored)
            counts["statistical"] += int((mean > threshold).sum())
            counts["radius"] += int((~scored["radius_ok"]).sum())
            counts["out"] += int(keep.sum())
            _report(progress, "write", done, len(tiles))
        if counts["out"] == 0:
            raise EmptyCloudError(
                f"{out_path}: the outlier tests removed every point; raise sor_std_ratio "
                "or lower ror_min_neighbours"
            )
    return counts


def _report(progress: Progress | None, step: str, done: int, total: int) -> None:
    if progress is not None:
        progress(step, done, total)
