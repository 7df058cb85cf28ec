"""Crop a point cloud to a box or to a plan polygon."""

from __future__ import annotations

import numpy as np
from matplotlib.path import Path as PlanPath

from bridgetwin.core.errors import ParameterError
from bridgetwin.core.types import PointCloud


def box_mask(xyz: np.ndarray, lower, upper) -> np.ndarray:
    """(N,) bool, True for points inside the axis-aligned box (faces included).

    xyz : (N, 3) float64, metres, project CRS
    lower, upper : (3,) box corners, metres, same frame; ``lower <= upper``
    """
    lower = np.asarray(lower, dtype=np.float64).reshape(-1)
    upper = np.asarray(upper, dtype=np.float64).reshape(-1)
    if lower.shape != (3,) or upper.shape != (3,):
        raise ParameterError("crop_box: lower and upper must each be 3 numbers (x, y, z)")
    if (lower > upper).any():
        raise ParameterError(f"crop_box: lower {lower.tolist()} is above upper {upper.tolist()}")
    return ((xyz >= lower) & (xyz <= upper)).all(axis=1)


def polygon_mask(xyz: np.ndarray, polygon_xy) -> np.ndarray:
    """(N,) bool, True for points whose (x, y) lies inside the plan polygon or on it.

    xyz : (N, 3) or (N, 2) float64, metres, project CRS
    polygon_xy : (M, 2) polygon vertices in plan, M >= 3, open or closed ring
    """
    polygon = np.asarray(polygon_xy, dtype=np.float64)
    if polygon.ndim != 2 or polygon.shape[1] != 2 or len(polygon) < 3:
        raise ParameterError(
            f"crop_polygon: needs at least 3 (x, y) vertices, got shape {polygon.shape}"
        )
    xy = np.asarray(xyz, dtype=np.float64)[:, :2]
    if len(xy) == 0:
        return np.zeros(0, dtype=bool)
    lo, hi = polygon.min(axis=0), polygon.max(axis=0)
    mask = ((xy >= lo) & (xy <= hi)).all(axis=1)
    candidates = np.flatnonzero(mask)
    if len(candidates):
        # a tiny positive radius counts boundary points in for either ring orientation
        tolerance = 1e-9 * max(1.0, float(np.abs(polygon).max()))
        path = PlanPath(polygon)
        inside = path.contains_points(xy[candidates], radius=tolerance)
        inside |= path.contains_points(xy[candidates], radius=-tolerance)
        mask[candidates] = inside
    return mask


def crop_box(cloud: PointCloud, lower, upper) -> PointCloud:
    """The points of ``cloud`` inside the box ``lower``..``upper`` (metres, CRS), with all
    their attributes. May be empty; the stage checks that (see ``prepare_cloud``)."""
    return cloud.subset(box_mask(cloud.xyz, lower, upper))


def crop_polygon(cloud: PointCloud, polygon_xy) -> PointCloud:
    """The points of ``cloud`` whose plan position lies in ``polygon_xy`` ((M, 2), metres,
    CRS), with all their attributes. May be empty."""
    return cloud.subset(polygon_mask(cloud.xyz, polygon_xy))


def crop_mask(xyz: np.ndarray, crop_box=None, crop_polygon=None) -> np.ndarray | None:
    """(N,) bool of the points kept by an optional box and an optional polygon, or None
    when neither is given. ``crop_box`` is (xmin, ymin, zmin, xmax, ymax, zmax)."""
    if crop_box is None and crop_polygon is None:
        return None
    mask = np.ones(len(xyz), dtype=bool)
    if crop_box is not None:
        mask &= box_mask(xyz, crop_box[:3], crop_box[3:])
    if crop_polygon is not None:
        keep = np.flatnonzero(mask)
        mask[keep] = polygon_mask(xyz[keep], crop_polygon)
    return mask


def describe_crop(crop_box=None, crop_polygon=None) -> str:
    """A short text naming the crop, for messages."""
    parts = []
    if crop_box is not None:
        parts.append("crop box " + ",".join(f"{v:g}" for v in crop_box))
    if crop_polygon is not None:
        parts.append(f"crop polygon of {len(crop_polygon)} vertices")
    return " and ".join(parts) if parts else "no crop"


def read_polygon(path) -> tuple[tuple[float, float], ...]:
    """Read a plan polygon: a text/CSV file of ``x,y`` (or ``x y``) rows, metres, CRS, with
    an optional header line; or a GeoJSON file (Polygon, its first ring; a Feature or the
    first feature of a FeatureCollection)."""
    import json
    from pathlib import Path

    from bridgetwin.core.errors import InputFileError

    path = Path(path)
    if not path.is_file():
        raise InputFileError(f"{path}: crop polygon file not found; check the path")
    text = path.read_text(encoding="utf-8", errors="replace")
    if path.suffix.lower() in (".json", ".geojson") or text.lstrip().startswith("{"):
        try:
            data = json.loads(text)
            if data.get("type") == "FeatureCollection":
                data = data["features"][0]
            if data.get("type") == "Feature":
                data = data["geometry"]
            if data.get("type") != "Polygon":
                raise InputFileError(
                    f"{path}: GeoJSON geometry is {data.get('type')!r}; give a Polygon"
                )
            ring = np.asarray(data["coordinates"][0], dtype=np.float64)[:, :2]
        except (ValueError, KeyError, IndexError, TypeError, AttributeError) as error:
            raise InputFileError(f"{path}: not a GeoJSON polygon ({error})") from None
    else:
        rows = []
        for number, line in enumerate(text.splitlines(), start=1):
            fields = line.replace(",", " ").replace(";", " ").split()
            if not fields or line.lstrip().startswith("#"):
                continue
            try:
                rows.append((float(fields[0]), float(fields[1])))
            except (ValueError, IndexError):
                if rows:
                    raise InputFileError(
                        f"{path}: line {number} is not 'x,y'; give one vertex per line"
                    ) from None
                continue  # a header line before the first vertex
        ring = np.asarray(rows, dtype=np.float64).reshape(-1, 2)
    if len(ring) < 3:
        raise InputFileError(f"{path}: a crop polygon needs at least 3 vertices, got {len(ring)}")
    return tuple(map(tuple, ring.tolist()))
