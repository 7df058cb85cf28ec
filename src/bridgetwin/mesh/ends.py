"""Skewed ends of elements swept along the axis.

A sweep runs from the first to the last station of an element's points, square to the
axis; the deck, the girders and the approach slabs of a skewed bridge end on a line at
the skew angle, so the square sweep carries a triangle beyond each end (a 20° skew on an
11 m wide, 5 m long approach slab: +80 % volume). Each end line is found from the points
(the first, or last, station of the points in strips across the element, a robust line
through them) and, where it is skewed, the swept mesh is cut there by a vertical plane.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bridgetwin.axis.frame import AxisFrame
from bridgetwin.core.types import ElementMesh
from bridgetwin.mesh.config import MeshConfig


@dataclass(frozen=True)
class EndLine:
    """An end of an element in the axis frame: station ``s = a + b t``.

    side : -1 at the element's start (the element lies at larger s), +1 at its end
    t_range : (t0, t1) offsets the line was found over, metres
    """

    a: float
    b: float
    side: int
    t_range: tuple[float, float]


def end_lines(sth: np.ndarray, config: MeshConfig) -> list[EndLine]:
    """The skewed ends of the points ``sth`` (N, 3) station/offset/height, metres.

    The points are cut into ``end_strips`` strips across the element; at each end, the
    strips' extreme stations (0.2 % quantiles) give a Theil-Sen line s(t). An end is
    skewed when that line moves more than ``end_min_shift`` along the axis over the
    element's width and at least ``end_fit_share`` of the strips lie within
    ``end_tolerance`` of it (a strip whose end was not seen lies inside). Elements
    narrower than ``end_min_width`` have no skewed ends (their end is a short cut)."""
    from scipy.stats import theilslopes

    t = sth[:, 1]
    t0, t1 = float(np.quantile(t, 0.005)), float(np.quantile(t, 0.995))
    if t1 - t0 < config.sweep.end_min_width:
        return []
    edges = np.linspace(t0, t1, config.sweep.end_strips + 1)
    strip = np.clip(np.searchsorted(edges, t) - 1, 0, config.sweep.end_strips - 1)
    lines = []
    for side, q in ((-1, 0.002), (1, 0.998)):
        mids, ends = [], []
        for k in range(config.sweep.end_strips):
            own = sth[strip == k, 0]
            if len(own) >= config.fit.fit_min_points:
                mids.append(0.5 * (edges[k] + edges[k + 1]))
                ends.append(float(np.quantile(own, q)))
        if len(mids) < 3:
            continue
        mids, ends = np.array(mids), np.array(ends)
        slope, intercept, _, _ = theilslopes(ends, mids)
        on_line = np.abs(ends - (intercept + slope * mids)) <= config.sweep.end_tolerance
        if abs(slope) * (t1 - t0) >= config.sweep.end_min_shift and on_line.mean() >= config.sweep.end_fit_share:
            lines.append(EndLine(float(intercept), float(slope), side, (t0, t1)))
    return lines


def trim_ends(mesh: ElementMesh, axis: AxisFrame, lines: list[EndLine]) -> ElementMesh:
    """``mesh`` cut at each skewed end line by the vertical plane through it."""
    from bridgetwin.mesh.geometry import manifold_to_arrays, to_manifold

    if not lines:
        return mesh
    centre = mesh.vertices.mean(axis=0)
    solid = to_manifold(ElementMesh(mesh.vertices - centre, mesh.faces, mesh.class_name, mesh.instance))
    for line in lines:
        t = np.array(line.t_range)
        ends = axis.from_sth(np.column_stack([line.a + line.b * t, t, np.zeros(2)]))
        along = ends[1, :2] - ends[0, :2]
        normal = np.array([-along[1], along[0]]) / np.hypot(*along)
        tangent = axis.tangent(np.array([line.a + line.b * t.mean()]))[0][:2]
        if (normal @ tangent) * line.side > 0:  # keep the side towards the element
            normal = -normal
        offset = float(normal @ (ends[0, :2] - centre[:2]))
        solid = solid.trim_by_plane((float(normal[0]), float(normal[1]), 0.0), offset)
    if solid.is_empty():
        return mesh
    vertices, faces = manifold_to_arrays(solid)
    return ElementMesh(vertices + centre, faces, mesh.class_name, mesh.instance)
