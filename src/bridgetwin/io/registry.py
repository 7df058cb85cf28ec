"""The front door of point cloud files: :func:`read_cloud` and :func:`write_cloud`
pick a reader or writer from the file extension through a small registry.

Each format module registers itself when it is imported (``register_format`` at its end);
importing :mod:`bridgetwin.io` imports them all, so the registry imports no format and no
format needs more of the registry than :func:`register_format`. A new format is one module
that ends with ``register_format(CloudFormat(...))`` and one import in ``io/__init__.py``.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from bridgetwin.core.errors import InputFileError, ParameterError
from bridgetwin.core.types import PointCloud

log = logging.getLogger(__name__)

Reader = Callable[[Path], PointCloud]
Writer = Callable[[PointCloud, Path], Path]


@dataclass(frozen=True)
class CloudFormat:
    """A point cloud file format: its extensions, reader and writer."""

    name: str
    extensions: tuple[str, ...]
    reader: Reader
    writer: Writer


_FORMATS: dict[str, CloudFormat] = {}


def register_format(fmt: CloudFormat) -> None:
    """Make ``fmt`` the handler of each of its extensions (lower case, with the dot)."""
    for extension in fmt.extensions:
        _FORMATS[extension.lower()] = fmt


def supported_extensions() -> tuple[str, ...]:
    """The registered extensions, sorted, e.g. ``(".e57", ".las", ...)``."""
    return tuple(sorted(_FORMATS))


def format_of(path: str | Path) -> CloudFormat:
    """The registered format of ``path`` by extension; InputFileError when unknown."""
    path = Path(path)
    fmt = _FORMATS.get(path.suffix.lower())
    if fmt is None:
        raise InputFileError(
            f"{path}: unknown point cloud extension '{path.suffix}'; "
            f"use one of {', '.join(supported_extensions())}"
        )
    return fmt


def read_cloud(path: str | Path) -> PointCloud:
    """Read a point cloud file (.las .laz .e57 .ply .xyz .pts .txt).

    Returns a :class:`PointCloud`: xyz (N, 3) float64 metres in the file's CRS, with the
    attributes the file holds. A file with 0 points gives an empty cloud; stages that need
    points call :meth:`PointCloud.require_points`.
    """
    path = Path(path)
    fmt = format_of(path)
    if not path.is_file():
        raise InputFileError(f"{path}: point cloud file not found; check the path")
    start = time.perf_counter()
    cloud = fmt.reader(path)
    log.info("read %s (%s): %d points, %s, in %.2f s", path, fmt.name, len(cloud),
             ", ".join(cloud.attributes()) or "xyz only", time.perf_counter() - start)
    return cloud


def write_cloud(cloud: PointCloud, path: str | Path) -> Path:
    """Write ``cloud`` in the format given by ``path``'s extension; returns the path.

    The file is written to a temporary name and renamed, so a failure leaves nothing
    behind; missing parent folders are created.
    """
    path = Path(path)
    fmt = format_of(path)
    if path.is_dir():
        raise ParameterError(f"{path}: is a folder; give a file name such as {path / 'cloud.laz'}")
    start = time.perf_counter()
    written = fmt.writer(cloud, path)
    log.info("wrote %s (%s): %d points in %.2f s", path, fmt.name, len(cloud), time.perf_counter() - start)
    return written
