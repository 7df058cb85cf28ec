"""Exact distances from points to a triangle mesh.

The mesh is subdivided until no edge is longer than ``max_edge`` (the surface is
unchanged), the ``candidates`` triangles whose centroids are nearest to a point are found
with a KD-tree, and the closest point on each is computed (trimesh.triangles.closest_point).
It lives below both ``mesh`` (which checks a design solid against the points) and
``evaluate`` (which reads mesh folders), so neither imports the other for it.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from bridgetwin.core.errors import MeshError


def _fine_triangles(vertices: np.ndarray, faces: np.ndarray, max_edge: float) -> np.ndarray:
    """(T, 3, 3) float64 triangles of the mesh subdivided to edges <= ``max_edge``."""
    import trimesh

    if len(faces) == 0:
        raise MeshError("deviation: the mesh has no triangles")
    v, f = trimesh.remesh.subdivide_to_size(vertices, faces, max_edge=max_edge, max_iter=30)
    return np.asarray(v)[np.asarray(f)]


def point_mesh_distance(
    points: np.ndarray,
    vertices: np.ndarray,
    faces: np.ndarray,
    max_edge: float | None = None,
    candidates: int = 16,
) -> np.ndarray:
    """(N,) float64 distance, metres, from each point (N, 3) to the triangle mesh.

    vertices (V, 3) float64 and faces (F, 3) int64 in the same frame as ``points``.
    max_edge : subdivision edge, metres; default 1/100 of the mesh's bounding-box diagonal
    """
    centre = vertices.mean(axis=0)
    v = vertices - centre
    p = np.asarray(points, dtype=np.float64) - centre
    if max_edge is None:
        diagonal = float(np.linalg.norm(v.max(axis=0) - v.min(axis=0)))
        max_edge = max(diagonal / 100.0, 0.02)
    import trimesh

    triangles = _fine_triangles(v, faces, max_edge)
    k = min(candidates, len(triangles))
    _, index = cKDTree(triangles.mean(axis=1)).query(p, k=k, workers=-1)
    index = index.reshape(len(p), k)
    best = np.full(len(p), np.inf)
    for j in range(k):
        closest = trimesh.triangles.closest_point(triangles[index[:, j]], p)
        best = np.minimum(best, np.linalg.norm(closest - p, axis=1))
    return best
