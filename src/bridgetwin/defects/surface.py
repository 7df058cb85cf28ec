"""Where a defect sits on its element: distance of a position to the element's surface and
the outward normal there. Arrays in, arrays out; metres, project CRS."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class SurfaceHit:
    """The surface point nearest a position."""

    point: np.ndarray  # (3,) float64, metres, project CRS
    normal: np.ndarray  # (3,) float64, unit, outward
    distance: float  # metres


class ElementSurfaces:
    """Closest-point queries on element meshes, built once per element (trimesh keeps a
    tree of triangles per mesh)."""

    def __init__(self, meshes: dict[str, tuple[np.ndarray, np.ndarray]]):
        import trimesh

        self._meshes = {}
        for global_id, (vertices, faces) in meshes.items():
            # Kept relative to the mesh's centre: at LV95 coordinates (2.6e6 m) the
            # triangle tests would lose millimetres.
            centre = vertices.mean(axis=0)
            tm = trimesh.Trimesh(vertices - centre, faces, process=True)
            trimesh.repair.fix_normals(tm)
            self._meshes[global_id] = (tm, centre)

    def __contains__(self, global_id: str) -> bool:
        return global_id in self._meshes

    def nearest(self, global_id: str, position: np.ndarray) -> SurfaceHit:
        """Nearest point of element ``global_id``'s surface to ``position`` (3,)."""
        tm, centre = self._meshes[global_id]
        query = np.asarray(position, dtype=np.float64).reshape(1, 3) - centre
        points, distances, triangles = tm.nearest.on_surface(query)
        return SurfaceHit(points[0] + centre, np.asarray(tm.face_normals[triangles[0]], dtype=np.float64), float(distances[0]))

    def ray_hit(self, global_id: str, origin: np.ndarray, direction: np.ndarray) -> SurfaceHit | None:
        """First hit of the ray ``origin + t * direction`` (t > 0) on element
        ``global_id``, or None when it misses."""
        tm, centre = self._meshes[global_id]
        direction = np.asarray(direction, dtype=np.float64)
        direction = direction / np.linalg.norm(direction)
        start = np.asarray(origin, dtype=np.float64) - centre
        points, _, triangles = tm.ray.intersects_location(start.reshape(1, 3), direction.reshape(1, 3), multiple_hits=True)
        if len(points) == 0:
            return None
        t = (points - start) @ direction
        first = int(np.argmin(np.where(t > 0, t, np.inf)))
        if t[first] <= 0:
            return None
        return SurfaceHit(points[first] + centre, np.asarray(tm.face_normals[triangles[first]], dtype=np.float64), 0.0)
