"""One way from the columns a reader found in a file to a :class:`PointCloud`.

Every reader (LAS/LAZ, PLY, XYZ/PTS/TXT, E57) ends with :func:`cloud_from_columns`, so the
attribute types, their ranges and the defaults of the metadata a file lacks are decided
in one place.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from bridgetwin.core.types import PointCloud

_U16 = 65535


def _integers(values: np.ndarray | None, dtype, low: int, high: int) -> np.ndarray | None:
    """``values`` rounded and clipped into [low, high] as ``dtype``; arrays already of
    ``dtype`` are passed through untouched (no copy)."""
    if values is None:
        return None
    values = np.asarray(values)
    if values.dtype == dtype:
        return values
    if values.dtype.kind == "f":
        values = np.rint(values)
    return np.clip(values, low, high).astype(dtype)


def cloud_from_columns(
    path: str | Path,
    xyz: np.ndarray,
    *,
    intensity: np.ndarray | None = None,
    rgb: np.ndarray | None = None,
    normals: np.ndarray | None = None,
    label: np.ndarray | None = None,
    instance: np.ndarray | None = None,
    classes: Mapping[int, str] | None = None,
    origin: Sequence[float] | np.ndarray | None = None,
    crs: str | None = None,
) -> PointCloud:
    """The :class:`PointCloud` of the columns read from ``path``.

    xyz : (N, 3) float, metres, the file's CRS
    intensity : (N,) numbers, rounded and clipped to 0-65535 (uint16); scale it first
    rgb : (N, 3) numbers on the 16-bit scale (8-bit colours times 257), clipped to uint16
    normals : (N, 3) float; label : (N,) clipped to 0-255 (uint8); instance : (N,) int32
    classes : class id -> name; None = the default table
    origin : (3,) float64 local origin, metres; None = (0, 0, 0)
    crs : CRS identifier or None
    The file name becomes the cloud's ``source``, so later messages name it.

    >>> cloud = cloud_from_columns("a.xyz", [[0.0, 0.0, 0.0]], intensity=[70000.4], label=[3])
    >>> cloud.intensity.tolist(), cloud.label.tolist(), cloud.source
    ([65535], [3], 'a.xyz')
    """
    extra = {} if classes is None else {"classes": dict(classes)}
    return PointCloud(
        np.asarray(xyz, dtype=np.float64),
        intensity=_integers(intensity, np.uint16, 0, _U16),
        rgb=_integers(rgb, np.uint16, 0, _U16),
        normals=normals,
        label=_integers(label, np.uint8, 0, 255),
        instance=None if instance is None else np.asarray(instance).astype(np.int32, copy=False),
        origin=np.zeros(3) if origin is None else origin,
        crs=crs,
        source=str(path),
        **extra,
    )
