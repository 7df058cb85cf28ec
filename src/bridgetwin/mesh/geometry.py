"""Conversions between ElementMesh, manifold3d and trimesh, and closure checks."""

from __future__ import annotations

import numpy as np

from bridgetwin.core.errors import MeshError
from bridgetwin.core.types import ElementMesh


def manifold_to_arrays(manifold) -> tuple[np.ndarray, np.ndarray]:
    """(V, 3) float64 vertices and (F, 3) int64 faces of a manifold3d.Manifold."""
    if manifold.is_empty():
        raise MeshError("mesh: the solid is empty")
    mesh = manifold.to_mesh64()
    vertices = np.asarray(mesh.vert_properties, dtype=np.float64)[:, :3]
    faces = np.asarray(mesh.tri_verts, dtype=np.int64)
    return vertices, faces


def to_manifold(mesh: ElementMesh):
    """A manifold3d.Manifold of ``mesh``; raises :class:`MeshError` if it is not closed."""
    import manifold3d

    data = manifold3d.Mesh64(
        vert_properties=np.ascontiguousarray(mesh.vertices, dtype=np.float64),
        tri_verts=np.ascontiguousarray(mesh.faces, dtype=np.uint64),
    )
    data.merge()
    solid = manifold3d.Manifold(data)
    if solid.status() != manifold3d.Error.NoError or solid.is_empty():
        raise MeshError(f"mesh {mesh.name}: not a closed manifold ({solid.status()})")
    return solid


def is_watertight(mesh: ElementMesh) -> bool:
    """True when every edge is shared by exactly two faces with consistent winding.

    The mesh is taken as indexed (vertices are not merged by distance: two distinct
    vertices a few nanometres apart in a manifold union must stay distinct)."""
    if len(mesh.faces) == 0:
        return False
    tm = mesh.to_trimesh()
    return bool(tm.is_watertight and tm.is_winding_consistent)


def mesh_volume(mesh: ElementMesh) -> float | None:
    """Enclosed volume, cubic metres, or None when the mesh is not watertight."""
    if not is_watertight(mesh):
        return None
    return float(abs(mesh.to_trimesh().volume))
