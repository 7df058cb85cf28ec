"""Closed solids for synthetic truth meshes, made with manifold3d and trimesh only.

A solid is built in a straight local frame with manifold3d (cross-sections extruded, then
united, subtracted, sheared) and meshed; a ``place`` function then maps its vertices to the
project CRS. For a deck swept along a curved, graded axis the local frame is
(σ, t, h) = (station, offset, height) and ``place`` is the axis frame's ``from_sth``: a
prism with a ring of vertices at every station becomes the swept solid, its end caps lie in
the vertical planes normal to the axis there.

None of this uses the bridgetwin stages the truth is meant to measure (``bridgetwin.mesh``
sweeps the result meshes; a bug there must not reappear in the truth).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from bridgetwin.core.errors import ParameterError

#: maps (N, 3) float64 local coordinates to (N, 3) float64 project coordinates, metres
Place = Callable[[np.ndarray], np.ndarray]


def ccw(polygon) -> np.ndarray:
    """(P, 2) float64 copy of ``polygon`` (P, 2) in counter-clockwise order."""
    p = np.asarray(polygon, dtype=np.float64)
    area = 0.5 * np.sum(p[:, 0] * np.roll(p[:, 1], -1) - np.roll(p[:, 0], -1) * p[:, 1])
    return p if area > 0 else p[::-1].copy()


def section(outline, holes: Sequence = ()):
    """A manifold3d CrossSection: polygon ``outline`` (P, 2) minus ``holes`` (each (Q, 2));
    any orientation."""
    from manifold3d import CrossSection

    result = CrossSection([ccw(outline)])
    for hole in holes:
        result = result - CrossSection([ccw(hole)])
    return result


def along(profile_th, s0: float, s1: float, holes: Sequence = ()):
    """A prism of the (t, h) profile (P, 2) from σ = s0 to s1, in the (σ, t, h) frame."""
    from manifold3d import Manifold

    solid = Manifold.extrude(section(profile_th, holes), float(s1 - s0))
    # (t, h, z) -> (σ = s0 + z, t, h)
    return solid.transform(np.array([[0.0, 0.0, 1.0, s0], [1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0]]))


def swept(profile_th, stations, holes: Sequence = ()):
    """The profile (P, 2) (t, h) as a prism in the (σ, t, h) frame with a ring of profile
    vertices at every station of ``stations`` (S,) (metres, strictly increasing, S >= 2)
    and flat caps at the first and last; mapped by an axis frame it is the profile swept
    along the axis.

    Example: ``swept(square, [0.0, 1.0, 3.0])`` has 3 rings of 4 vertices, 12 in all.
    """
    from manifold3d import Manifold

    stations = np.asarray(stations, dtype=np.float64).reshape(-1)
    if len(stations) < 2 or not np.all(np.diff(stations) > 0):
        raise ParameterError("synthetic sweep: stations must be at least 2 strictly increasing values")
    # n_divisions counts the rings between the caps: S - 2; the rings sit at z = k / (S - 1)
    solid = Manifold.extrude(section(profile_th, holes), 1.0, n_divisions=len(stations) - 2)
    layers = np.linspace(0.0, 1.0, len(stations))

    def to_stations(v: np.ndarray) -> np.ndarray:
        return np.column_stack([np.interp(v[:, 2], layers, stations), v[:, 0], v[:, 1]])

    return solid.warp_batch(to_stations)


def vertical(plan, h0: float, h1: float):
    """A prism of the plan polygon (P, 2) from height h0 to h1 (third coordinate)."""
    from manifold3d import Manifold

    return Manifold.extrude(section(plan), float(h1 - h0)).translate((0.0, 0.0, float(h0)))


def shear(solid, tan_skew: float):
    """σ += t tan(skew): a support line at σ = c becomes the skewed line."""
    if tan_skew == 0:
        return solid
    return solid.transform(np.array([[1.0, tan_skew, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0]]))


def union(solids):
    """Boolean union of manifold3d solids (one solid: itself)."""
    from manifold3d import Manifold, OpType

    solids = list(solids)
    if not solids:
        raise ParameterError("synthetic union: no solids given")
    return solids[0] if len(solids) == 1 else Manifold.batch_boolean(solids, OpType.Add)


def circle(radius: float, segments: int, centre=(0.0, 0.0), phase: float = 0.5) -> np.ndarray:
    """(segments, 2) float64 counter-clockwise polygon on a circle; vertex k at angle
    2π (k + phase) / segments (phase 0.5: an edge, not a vertex, crosses the +x axis)."""
    if radius <= 0 or segments < 3:
        raise ParameterError(f"circle: radius must be > 0 and segments >= 3, got {radius}, {segments}")
    a = 2 * np.pi * (np.arange(segments) + phase) / segments
    return np.column_stack([centre[0] + radius * np.cos(a), centre[1] + radius * np.sin(a)])


def rectangle(half_a: float, half_b: float) -> np.ndarray:
    """(4, 2) corners of the rectangle |x| <= half_a, |y| <= half_b, counter-clockwise."""
    return np.array([[-half_a, -half_b], [half_a, -half_b], [half_a, half_b], [-half_a, half_b]])


def stadium(half_length: float, radius: float, segments: int) -> np.ndarray:
    """A rectangle of half length ``half_length`` across with semicircular ends, in
    (along, across)."""
    a = np.linspace(0.0, np.pi, segments // 2 + 1)
    right = np.column_stack([radius * np.cos(a), half_length + radius * np.sin(a)])
    left = np.column_stack([radius * np.cos(a + np.pi), -half_length + radius * np.sin(a + np.pi)])
    return np.vstack([right, left])


def outward(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """``faces`` (F, 3) int64, flipped if the closed mesh encloses a negative volume (a
    ``place`` that mirrors, such as (σ, t, h) -> CRS with t to the right, turns it inside
    out); the volume is taken about the centroid, for precision in a CRS."""
    import trimesh

    centre = vertices.mean(axis=0)
    volume = trimesh.Trimesh(vertices - centre, faces, process=False).volume
    return faces if volume > 0 else faces[:, ::-1].copy()


def mesh(solid, place: Place, what: str = "solid") -> tuple[np.ndarray, np.ndarray]:
    """The closed triangle mesh of a manifold3d solid, vertices mapped by ``place``.

    Returns vertices (V, 3) float64, project CRS, metres, and faces (F, 3) int64,
    counter-clockwise seen from outside. ``what`` names the solid in the error.
    """
    if solid.is_empty():
        raise ParameterError(f"synthetic bridge: {what} came out empty; check its parameters")
    out = solid.to_mesh64()
    vertices = place(np.asarray(out.vert_properties, dtype=np.float64)[:, :3])
    faces = np.asarray(out.tri_verts, dtype=np.int64)
    return vertices, outward(vertices, faces)
