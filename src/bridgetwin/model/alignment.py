"""IfcAlignment from a fitted :class:`~bridgetwin.model.layout.Layout`, and elements placed
along it with IfcLinearPlacement.

The alignment is built with IfcOpenShell's ``ifcopenshell.api.alignment``: the business
logic (IfcAlignmentHorizontal / IfcAlignmentVertical of IfcAlignmentSegment, each closed
by a zero-length segment) and its geometry (IfcCompositeCurve of IfcCurveSegment for the
plan, IfcGradientCurve over it), plus the starting station (IfcReferent, Pset_Stationing).
No IfcAlignmentCant: a road axis read from a point cloud carries no cant.

Elements are placed on the horizontal curve (IfcCompositeCurve): DistanceAlong is the
station of the element's centre in the axis frame, OffsetLateral its offset (positive to
the left, as IFC counts it), OffsetVertical its height in the local frame. The placement
frame follows the plan tangent with z up; IfcOpenShell evaluates it (the same kernel the
validator uses) and the element's vertices are written in that frame, so the body lands
exactly where the mesh is. CartesianPosition carries the same frame as a fallback for
readers without linear referencing. Placing on the horizontal curve rather than the
gradient curve keeps the frame upright: web-ifc 0.0.78 does not tilt it with the
gradient as IfcOpenShell does, and would show a sloping bridge's elements displaced.

Example::

    from bridgetwin.model.alignment import add_alignment, linear_placement
    alignment, curve = add_alignment(model, layout, "Achse")
    placement, matrix = linear_placement(model, curve, station=40.0, lateral=0.0, vertical=2.5)
"""

from __future__ import annotations

import contextlib
import math
import os
import sys

import numpy as np

from bridgetwin.core.errors import ModelError
from bridgetwin.model.layout import HorizontalSegment, Layout


#: longest circular arc written as one alignment segment, metres. web-ifc 0.0.78 follows
#: an arc segment by a fixed number of chords, so a 350 m arc put elements up to 0.21 m
#: off; arcs of this length keep its chord error to millimetres. A longer arc is written
#: as equal consecutive arcs of the same radius (the same curve).
ARC_PIECE = 20.0


def _split_arc(segment: HorizontalSegment, longest: float) -> list[HorizontalSegment]:
    if segment.kind != "CIRCULARARC" or segment.length <= longest:
        return [segment]
    count = int(math.ceil(segment.length / longest))
    step = segment.length / count
    parts, start, direction = [], np.asarray(segment.start), segment.direction
    for _ in range(count):
        part = HorizontalSegment(segment.kind, (float(start[0]), float(start[1])), direction, segment.curvature, step)
        parts.append(part)
        start, direction = part.end
    return parts


class AlignmentCoverageError(ModelError):
    """An element lies beyond the ends of the alignment it is to be placed along."""


def add_alignment(file, layout: Layout, name: str):
    """Add an IfcAlignment (horizontal and vertical layouts, geometry, start station 0) of
    ``layout`` to ``file``, aggregated to its IfcProject.

    Returns (IfcAlignment, the horizontal IfcCompositeCurve elements are placed on).
    """
    import ifcopenshell.api.alignment as api

    alignment = api.create(file, name, include_vertical=True)
    horizontal = api.get_horizontal_layout(alignment)
    vertical = api.get_vertical_layout(alignment)
    pieces = list(layout.horizontal)
    if pieces[0].kind != "LINE":
        # web-ifc 0.0.78 evaluates a composite curve that opens with an arc about the
        # wrong point (every element lands a radius away); a zero-length line first
        # (the same point and heading) makes it read the arc correctly
        first = pieces[0]
        pieces.insert(0, HorizontalSegment("LINE", first.start, first.direction, 0.0, 0.0))
    pieces = [part for segment in pieces for part in _split_arc(segment, ARC_PIECE)]
    for segment in pieces:
        radius = float(segment.radius)
        parameters = file.createIfcAlignmentHorizontalSegment(
            StartPoint=file.createIfcCartesianPoint(tuple(float(v) for v in segment.start)),
            StartDirection=float(segment.direction),
            StartRadiusOfCurvature=radius,
            EndRadiusOfCurvature=radius,
            SegmentLength=float(segment.length),
            PredefinedType=segment.kind,
        )
        with quiet_kernel():
            api.create_layout_segment(file, horizontal, parameters)
    # ifcopenshell 0.9.0 sets the closing zero-length segment's StartDirection with
    # atan(dy / dx), a half turn off when the axis ends heading west; set the true heading
    end, heading = pieces[-1].end
    closing = api.get_layout_segments(horizontal)[-1].DesignParameters
    closing.StartDirection = float(math.atan2(math.sin(heading), math.cos(heading)))
    for segment in layout.vertical:
        radius = segment.radius
        parameters = file.createIfcAlignmentVerticalSegment(
            StartDistAlong=float(segment.start),
            HorizontalLength=float(segment.length),
            StartHeight=float(segment.start_height),
            StartGradient=float(segment.start_gradient),
            EndGradient=float(segment.end_gradient),
            RadiusOfCurvature=None if radius is None else float(radius),
            PredefinedType=segment.kind,
        )
        with quiet_kernel():
            api.create_layout_segment(file, vertical, parameters)
    start = float(layout.start_station)
    with quiet_kernel():
        api.add_stationing_referent(file, name=station_name(start), alignment=alignment, distance_along=0.0, station=start)
    return alignment, api.get_basis_curve(alignment)


def linear_placement(file, curve, station: float, lateral: float, vertical: float):
    """An IfcLinearPlacement on ``curve`` at ``station`` (metres along it), ``lateral``
    (metres, left positive) and ``vertical`` (metres), with its CartesianPosition.

    Returns (placement, (4, 4) float64 matrix of its frame in the local coordinates).
    """
    import ifcopenshell.api.alignment as api
    import ifcopenshell.util.placement

    placement = file.createIfcLinearPlacement(
        RelativePlacement=file.createIfcAxis2PlacementLinear(
            Location=file.createIfcPointByDistanceExpression(
                DistanceAlong=file.createIfcLengthMeasure(float(station)),
                OffsetLateral=float(lateral),
                OffsetVertical=float(vertical),
                OffsetLongitudinal=None,
                BasisCurve=curve,
            )
        )
    )
    with quiet_kernel():
        api.update_fallback_position(file, placement)
        matrix = np.asarray(ifcopenshell.util.placement.get_local_placement(placement), dtype=np.float64)
    return placement, matrix


def station_name(station: float) -> str:
    """"0+123.456" for 123.456 m, "-0+012.000" for -12 m (kilometre + metres)."""
    sign = "-" if station < 0 else ""
    kilometres, metres = divmod(abs(station), 1000.0)
    return f"{sign}{int(kilometres)}+{metres:07.3f}"


def covering(name_stations: list[tuple[str, float, float, float]], length: float, extension: float) -> tuple[float, float]:
    """How far to carry the alignment on before its start and after its end so that it
    covers every element, at most ``extension`` metres each way.

    name_stations : (element name, its lowest station, its centre's station, its highest
        station) in metres along the fitted axis (0 at its start, ``length`` at its end)
    Returns (before, after) in metres; raises :class:`AlignmentCoverageError` naming the
    first element whose centre lies more than ``extension`` beyond an end.
    """
    before = after = 0.0
    for name, low, centre, high in name_stations:
        if centre < -extension or centre > length + extension:
            raise AlignmentCoverageError(
                f"alignment: element {name} lies at station {centre:.2f} m, more than {extension:g} m beyond "
                f"the axis (0 to {length:.2f} m); give an axis that runs past every element (--axis), "
                "or build without one (--no-alignment)"
            )
        before = max(before, min(extension, -low))
        after = max(after, min(extension, high - length))
    return before, after


@contextlib.contextmanager
def quiet_kernel():
    """Silence the geometry kernel's own writes to the process's standard output while
    the block runs: IfcOpenShell 0.9.0 prints a debug line ("local z: ...") for every
    linear placement it evaluates, which would flood the command line's output."""
    sys.stdout.flush()
    try:
        saved = os.dup(1)
    except OSError:  # no file descriptor 1 (embedded interpreter): nothing to silence
        yield
        return
    try:
        with open(os.devnull, "w") as null:
            os.dup2(null.fileno(), 1)
            try:
                yield
            finally:
                os.dup2(saved, 1)
    finally:
        os.close(saved)
