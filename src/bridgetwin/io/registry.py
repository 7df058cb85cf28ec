"""The front door of point cloud files: :func:`read_cloud` and :func:`write_cloud`
pick a reader or writer from the file extension through a small registry."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from bridgetwin.core.errors import InputFileError, ParameterError
from bridgetwin.core.types import PointCloud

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
    _register_builtin()
    return tuple(sorted(_FORMATS))


def format_of(path: str | Path) -> CloudFormat:
    """The registered format of ``path`` by extension; InputFileError when unknown."""
    _register_builtin()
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
    return fmt.reader(path)


def write_cloud(cloud: PointCloud, path: str | Path) -> Path:
    """Write ``cloud`` in the format given by ``path``'s extension; returns the path.

    The file is written to a temporary name and renamed, so a failure leaves nothing
    behind; missing parent folders are created.
    """
    path = Path(path)
    fmt = format_of(path)
    if path.is_dir():
        raise ParameterError(f"{path}: is a folder; give a file name such as {path / 'cloud.laz'}")
    return fmt.writer(cloud, path)


def _register_builtin() -> None:
    if _FORMATS:
        return
    from bridgetwin.io import e57, las, ply, text

    register_format(CloudFormat("LAS", (".las", ".laz"), las.read_las, las.write_las))
    register_format(CloudFormat("E57", (".e57",), e57.read_e57, e57.write_e57))
    register_format(CloudFormat("PLY", (".ply",), ply.read_ply, ply.write_ply))
    register_format(
        CloudFormat("text", (".xyz", ".pts", ".txt"), text.read_text, text.write_text)
    )


def describe_error(error: BaseException) -> str:
    """``Type: first line of the message`` of a library error, for one-line messages."""
    lines = str(error).strip().splitlines()
    return f"{type(error).__name__}: {lines[0].strip() if lines else 'no details'}"
