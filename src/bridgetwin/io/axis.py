"""Axis polylines as CSV: a header line ``x,y,z`` then one point per line, metres, CRS."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from bridgetwin.core.errors import AxisError, InputFileError
from bridgetwin.core.types import Alignment, axis_problem
from bridgetwin.io.atomic import atomic_path


def read_axis_csv(path: str | Path) -> Alignment:
    """Read an axis polyline written by :func:`write_axis_csv` (or by hand)."""
    path = Path(path)
    if not path.is_file():
        raise InputFileError(f"{path}: axis file not found")
    try:
        points = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    except ValueError as error:
        raise InputFileError(f"{path}: not an axis CSV with columns x,y,z ({error})") from None
    if points.shape[1] != 3 or len(points) < 2:
        raise AxisError(f"{path}: the axis needs at least 2 rows of x,y,z, got shape {points.shape}")
    problem = axis_problem(points)
    if problem is not None:
        raise AxisError(f"{path}: {problem}; fix those rows")
    return Alignment(points)


def write_axis_csv(alignment: Alignment, path: str | Path) -> Path:
    """Write the axis polyline as CSV with a header ``x,y,z``."""
    path = Path(path)
    with atomic_path(path) as tmp:
        np.savetxt(tmp, alignment.points, delimiter=",", header="x,y,z", comments="", fmt="%.4f")
    return path
