"""Read a bridge axis from a CSV polyline or from the IfcAlignment of an IFC file."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from bridgetwin.core.errors import AxisError, InputFileError, ParameterError, describe_error
from bridgetwin.core.types import Alignment


# What a broken entity graph raises when read: ifcopenshell.Error for attributes of the
# wrong type, TypeError/AttributeError for None where a list or entity is due, ...
_GRAPH_ERRORS = (RuntimeError, ValueError, TypeError, AttributeError, IndexError, KeyError)


def _coordinates(rows, path: Path) -> np.ndarray:
    """(M, 3) float64 of 2D or 3D coordinate tuples, z = 0 for 2D; AxisError when the rows
    are not that (a point of 1 or 4 values, text, NaN)."""
    try:
        points = [tuple(float(v) for v in row) for row in rows]
    except _GRAPH_ERRORS:
        points = None
    if not points or len({len(p) for p in points}) != 1 or len(points[0]) not in (2, 3):
        raise AxisError(
            f"{path}: the IfcAlignment's curve has points that are not all (x, y) or all (x, y, z); "
            "export the axis again"
        )
    coords = np.array([p + (0.0,) * (3 - len(p)) for p in points], dtype=np.float64)
    if not np.isfinite(coords).all():
        raise AxisError(f"{path}: the IfcAlignment's curve has NaN or infinite coordinates; export the axis again")
    return coords


def _curve_points(curve, path: Path) -> np.ndarray | None:
    """(M, 3) points of an IfcPolyline or IfcIndexedPolyCurve; None for other curves."""
    if curve is None:
        return None
    if curve.is_a("IfcPolyline"):
        return _coordinates([p.Coordinates for p in curve.Points], path)
    if curve.is_a("IfcIndexedPolyCurve"):
        return _coordinates(curve.Points.CoordList, path)
    return None


def _geometry_points(model, product) -> np.ndarray | None:
    """Points of the alignment's evaluated body/axis geometry via ifcopenshell.geom."""
    import ifcopenshell
    import ifcopenshell.geom

    settings = ifcopenshell.geom.settings()
    try:
        shape = ifcopenshell.geom.create_shape(settings, product)
    except (ifcopenshell.Error, *_GRAPH_ERRORS):
        return None
    verts = np.array(shape.geometry.verts, dtype=np.float64).reshape(-1, 3)
    return verts if len(verts) >= 2 and np.isfinite(verts).all() else None


def _representation_points(alignment, path: Path) -> np.ndarray | None:
    """The points of the first polyline (or composite curve of polylines) among the
    alignment's representation items, or None when it has none."""
    representation = alignment.Representation
    if representation is None:
        return None
    for rep in representation.Representations or ():
        for item in rep.Items or ():
            points = _curve_points(item, path)
            if points is not None and len(points) >= 2:
                return points
            if item.is_a("IfcCompositeCurve") or item.is_a("IfcGradientCurve"):
                segments = [_curve_points(getattr(s, "ParentCurve", None), path) for s in item.Segments or ()]
                if segments and all(s is not None for s in segments):
                    return np.concatenate(segments)
    return None


def read_alignment_ifc(path: str | Path) -> Alignment:
    """The first IfcAlignment of an IFC file as a polyline (its axis representation: a
    polyline or indexed poly curve read directly; other curves evaluated by IfcOpenShell).

    A file that is not IFC is an InputFileError; an IFC file whose alignment is missing,
    broken (attributes of the wrong type, a point of 1 value, NaN) or too short is an
    AxisError naming the file.
    """
    import ifcopenshell

    path = Path(path)
    if not path.is_file():
        raise InputFileError(f"{path}: axis file not found")
    try:
        model = ifcopenshell.open(str(path))
    except (ifcopenshell.Error, *_GRAPH_ERRORS, OSError) as error:
        raise InputFileError(f"{path}: not a readable IFC file ({describe_error(error)}); export it again") from None
    try:
        alignments = model.by_type("IfcAlignment")
        if not alignments:
            raise AxisError(f"{path}: holds no IfcAlignment; give the axis as CSV or let it be estimated")
        points = _representation_points(alignments[0], path)
        if points is None:
            points = _geometry_points(model, alignments[0])
    except (ifcopenshell.Error, *_GRAPH_ERRORS) as error:
        raise AxisError(
            f"{path}: the IfcAlignment cannot be read ({describe_error(error)}); "
            "export the axis again or as CSV (x,y,z)"
        ) from None
    if points is None:
        raise AxisError(
            f"{path}: the IfcAlignment has no polyline representation that can be read; "
            "export the axis as CSV (x,y,z)"
        )
    return _alignment(points, path)


def _alignment(points: np.ndarray, path: Path) -> Alignment:
    """The axis of ``points`` read from ``path``; AxisError when it is no line in plan."""
    try:
        alignment = Alignment(points)
    except ParameterError as error:
        raise AxisError(f"{path}: {error}; export the axis again") from None
    if not alignment.length > 0:
        raise AxisError(f"{path}: the axis has no length in plan (all its points at one x, y); export the axis again")
    return alignment


def read_alignment(path: str | Path) -> Alignment:
    """An axis from ``.csv`` (x,y,z polyline) or ``.ifc`` (IfcAlignment)."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix == ".ifc":
        return read_alignment_ifc(path)
    if suffix in (".csv", ".txt"):
        from bridgetwin.io.axis import read_axis_csv

        return _alignment(read_axis_csv(path).points, path)
    raise InputFileError(f"{path}: unknown axis file type '{suffix}'; give a .csv or .ifc file")
