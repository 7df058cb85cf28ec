"""Read a bridge axis from a CSV polyline or from the IfcAlignment of an IFC file."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from bridgetwin.core.errors import AxisError, InputFileError
from bridgetwin.core.types import Alignment


def _curve_points(curve) -> np.ndarray | None:
    """(M, 3) points of an IfcPolyline or IfcIndexedPolyCurve; None for other curves."""
    if curve.is_a("IfcPolyline"):
        points = [tuple(p.Coordinates) + (0.0,) * (3 - len(p.Coordinates)) for p in curve.Points]
        return np.array(points, dtype=np.float64)
    if curve.is_a("IfcIndexedPolyCurve"):
        coords = np.array(curve.Points.CoordList, dtype=np.float64)
        if coords.shape[1] == 2:
            coords = np.column_stack([coords, np.zeros(len(coords))])
        return coords
    return None


def _geometry_points(model, product) -> np.ndarray | None:
    """Points of the alignment's evaluated body/axis geometry via ifcopenshell.geom."""
    import ifcopenshell.geom

    settings = ifcopenshell.geom.settings()
    try:
        shape = ifcopenshell.geom.create_shape(settings, product)
    except (RuntimeError, ValueError, TypeError):
        return None
    verts = np.array(shape.geometry.verts, dtype=np.float64).reshape(-1, 3)
    return verts if len(verts) >= 2 else None


def read_alignment_ifc(path: str | Path) -> Alignment:
    """The first IfcAlignment of an IFC file as a polyline (its axis representation: a
    polyline or indexed poly curve read directly; other curves evaluated by IfcOpenShell)."""
    import ifcopenshell

    path = Path(path)
    if not path.is_file():
        raise InputFileError(f"{path}: axis file not found")
    try:
        model = ifcopenshell.open(str(path))
    except (RuntimeError, OSError) as error:
        raise InputFileError(f"{path}: not a readable IFC file ({error})") from None
    alignments = model.by_type("IfcAlignment")
    if not alignments:
        raise AxisError(f"{path}: holds no IfcAlignment; give the axis as CSV or let it be estimated")
    alignment = alignments[0]
    representation = alignment.Representation
    if representation is not None:
        for rep in representation.Representations:
            for item in rep.Items:
                points = _curve_points(item)
                if points is not None and len(points) >= 2:
                    return Alignment(points)
                if item.is_a("IfcCompositeCurve") or item.is_a("IfcGradientCurve"):
                    segments = [_curve_points(getattr(s, "ParentCurve", None)) for s in item.Segments]
                    if all(s is not None for s in segments) and segments:
                        return Alignment(np.concatenate(segments))
    points = _geometry_points(model, alignment)
    if points is None:
        raise AxisError(
            f"{path}: the IfcAlignment has no polyline representation that can be read; "
            "export the axis as CSV (x,y,z)"
        )
    return Alignment(points)


def read_alignment(path: str | Path) -> Alignment:
    """An axis from ``.csv`` (x,y,z polyline) or ``.ifc`` (IfcAlignment)."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix == ".ifc":
        return read_alignment_ifc(path)
    if suffix in (".csv", ".txt"):
        from bridgetwin.io.axis import read_axis_csv

        return read_axis_csv(path)
    raise InputFileError(f"{path}: unknown axis file type '{suffix}'; give a .csv or .ifc file")
