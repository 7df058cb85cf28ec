"""Closed triangle meshes from cross-section profiles: a profile polygon (with voids) swept
along a bridge axis, and a plan footprint extruded vertically (piers).

Profiles are given in the axis frame of :mod:`bridgetwin.axis.frame`: offset ``t`` (right
of the direction of travel positive) and height ``h`` above the axis, metres. The profile
plane at a station is vertical and perpendicular to the local tangent in plan.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bridgetwin.axis.frame import AxisFrame
from bridgetwin.core.errors import ParameterError


@dataclass(frozen=True)
class SweepConfig:
    """Tolerances of profile cleaning.

    min_edge : profile edges shorter than this are merged away, metres
    min_area : a ring with a smaller area is rejected, square metres
    """

    min_edge: float = 1e-6
    min_area: float = 1e-8


def signed_area(ring: np.ndarray) -> float:
    """Signed area of a closed 2D ring (P, 2); positive when counter-clockwise."""
    x, y = ring[:, 0], ring[:, 1]
    return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


def _clean_ring(ring, name: str, ccw: bool, config: SweepConfig) -> np.ndarray:
    ring = np.asarray(ring, dtype=np.float64)
    if ring.ndim != 2 or ring.shape[1] != 2:
        raise ParameterError(f"sweep: {name} must be an (P, 2) array of (t, h), got {ring.shape}")
    if not np.isfinite(ring).all():
        raise ParameterError(f"sweep: {name} has NaN or infinite coordinates")
    if len(ring) > 1 and np.linalg.norm(ring[0] - ring[-1]) <= config.min_edge:
        ring = ring[:-1]
    keep = np.linalg.norm(ring - np.roll(ring, 1, axis=0), axis=1) > config.min_edge
    ring = ring[keep]
    if len(ring) < 3:
        raise ParameterError(f"sweep: {name} needs at least 3 distinct vertices")
    area = signed_area(ring)
    if abs(area) < config.min_area:
        raise ParameterError(f"sweep: {name} has (almost) zero area; check its vertices")
    if (area > 0) != ccw:
        ring = ring[::-1]
    return np.ascontiguousarray(ring)


def triangulate_profile(rings: list[np.ndarray]) -> np.ndarray:
    """(T, 3) int64 triangles over the concatenated vertices of ``rings``.

    rings : the outer ring counter-clockwise first, then holes clockwise, each (P, 2).
    Triangles are counter-clockwise in the plane (manifold3d's ear clipping).
    """
    import manifold3d

    triangles = manifold3d.triangulate([np.asarray(r, dtype=np.float64) for r in rings])
    return np.asarray(triangles, dtype=np.int64).reshape(-1, 3)


def _orient_outward(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Flip all faces if the enclosed volume is negative (divergence theorem)."""
    a, b, c = (vertices[faces[:, k]] - vertices.mean(axis=0) for k in range(3))
    volume = np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6.0
    return faces if volume > 0 else faces[:, ::-1].copy()


def sweep_profile(
    frame: AxisFrame,
    outer: np.ndarray,
    holes: list[np.ndarray] | None,
    stations: np.ndarray,
    config: SweepConfig = SweepConfig(),
    shifts: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Sweep a profile polygon with voids along the axis; a closed, outward mesh.

    frame : the axis frame; the profile plane at station s is spanned by the right
        vector and the vertical there (``frame.from_sth``)
    outer : (P, 2) float64, (t, h) metres, the outline; any orientation
    holes : list of (Q, 2) float64, (t, h) metres, voids strictly inside ``outer``
    stations : (S,) float64, metres, strictly increasing, S >= 2; the ends get caps
    shifts : (S, 2) float64, (t, h) metres the profile is moved by at each station (an
        element that runs a few centimetres off the axis here and there); None = none
    Returns vertices (V, 3) float64 in the project CRS and faces (F, 3) int64,
    counter-clockwise seen from outside (positive volume), watertight.
    """
    stations = np.asarray(stations, dtype=np.float64).reshape(-1)
    if len(stations) < 2 or not np.all(np.diff(stations) > 0):
        raise ParameterError("sweep: stations must be at least 2 strictly increasing values")
    rings = [_clean_ring(outer, "outer profile", True, config)]
    rings += [_clean_ring(hole, f"hole {k + 1}", False, config) for k, hole in enumerate(holes or [])]
    profile = np.concatenate(rings)
    n = len(profile)
    moved = np.zeros((len(stations), 2)) if shifts is None else np.asarray(shifts, dtype=np.float64)
    if moved.shape != (len(stations), 2) or not np.isfinite(moved).all():
        raise ParameterError(f"sweep: shifts must be a finite ({len(stations)}, 2) array, got {moved.shape}")
    sth = np.column_stack(
        [np.repeat(stations, n), np.tile(profile[:, 0], len(stations)) + np.repeat(moved[:, 0], n),
         np.tile(profile[:, 1], len(stations)) + np.repeat(moved[:, 1], n)]
    )
    vertices = frame.from_sth(sth)

    # side walls: every ring edge a->b between consecutive stations
    starts = np.cumsum([0] + [len(r) for r in rings[:-1]])
    a = np.concatenate([start + np.arange(len(r)) for start, r in zip(starts, rings)])
    b = np.concatenate([start + np.roll(np.arange(len(r)), -1) for start, r in zip(starts, rings)])
    k = np.arange(len(stations) - 1)[:, None] * n
    a0, b0, a1, b1 = (a + k).ravel(), (b + k).ravel(), (a + k + n).ravel(), (b + k + n).ravel()
    walls = np.concatenate([np.column_stack([b0, a0, a1]), np.column_stack([b0, a1, b1])])

    cap = triangulate_profile(rings)
    last = (len(stations) - 1) * n
    faces = np.concatenate([walls, cap, cap[:, ::-1] + last])
    return vertices, _orient_outward(vertices, faces)


def extrude_footprint(
    polygon_xy: np.ndarray, z_bottom: float, z_top: float, config: SweepConfig = SweepConfig()
) -> tuple[np.ndarray, np.ndarray]:
    """A vertical prism over a plan footprint; closed, outward, watertight.

    polygon_xy : (P, 2) float64, metres, project CRS (any orientation, no holes)
    z_bottom, z_top : heights of the horizontal bottom and top faces, metres, z_top > z_bottom
    Returns vertices (2P, 3) float64 and faces (F, 3) int64.
    """
    if not z_top > z_bottom:
        raise ParameterError(f"extrude: z_top ({z_top}) must be above z_bottom ({z_bottom})")
    ring = _clean_ring(polygon_xy, "footprint", True, config)
    n = len(ring)
    # triangulate on coordinates relative to the centroid, for precision in a CRS
    local = ring - ring.mean(axis=0)
    cap = triangulate_profile([local])
    vertices = np.concatenate(
        [np.column_stack([ring, np.full(n, z_bottom)]), np.column_stack([ring, np.full(n, z_top)])]
    )
    a = np.arange(n)
    b = np.roll(a, -1)
    walls = np.concatenate([np.column_stack([a, b, b + n]), np.column_stack([a, b + n, a + n])])
    faces = np.concatenate([walls, cap[:, ::-1], cap + n])
    return vertices, _orient_outward(vertices, faces)


def circle(radius: float, segments: int = 32, centre=(0.0, 0.0)) -> np.ndarray:
    """(segments, 2) float64 counter-clockwise polygon approximating a circle, metres."""
    if radius <= 0 or segments < 3:
        raise ParameterError(f"circle: radius must be > 0 and segments >= 3, got {radius}, {segments}")
    angle = np.linspace(0.0, 2.0 * np.pi, segments, endpoint=False)
    return np.column_stack([centre[0] + radius * np.cos(angle), centre[1] + radius * np.sin(angle)])


def union(parts: list[tuple[np.ndarray, np.ndarray]]) -> tuple[np.ndarray, np.ndarray]:
    """Boolean union of closed meshes (manifold3d, float64, about their common centroid).

    parts : list of (vertices (V, 3) float64, faces (F, 3) int64), each closed and outward
    Returns one closed, outward mesh (vertices, faces).
    """
    import manifold3d

    if not parts:
        raise ParameterError("union: no meshes given")
    centre = np.concatenate([v for v, _ in parts]).mean(axis=0)
    result = None
    for vertices, faces in parts:
        mesh = manifold3d.Mesh64(
            vert_properties=np.ascontiguousarray(vertices - centre, dtype=np.float64),
            tri_verts=np.ascontiguousarray(faces, dtype=np.uint64),
        )
        solid = manifold3d.Manifold(mesh)
        if solid.status() != manifold3d.Error.NoError:
            raise ParameterError(f"union: a part is not a closed manifold mesh ({solid.status()})")
        result = solid if result is None else result + solid
    out = result.to_mesh64()
    vertices = np.asarray(out.vert_properties, dtype=np.float64)[:, :3] + centre
    faces = np.asarray(out.tri_verts, dtype=np.int64)
    return vertices, _orient_outward(vertices, faces)
