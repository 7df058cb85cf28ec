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
    """True when every edge is shared by exactly two faces with consistent winding, both
    as indexed and by coordinates (:func:`shell_is_closed`, what IFC checks).

    Vertices are not merged by distance: two distinct vertices a few nanometres apart in a
    manifold union must stay distinct."""
    if len(mesh.faces) == 0:
        return False
    tm = mesh.to_trimesh()
    return bool(tm.is_watertight and tm.is_winding_consistent and shell_is_closed(mesh.vertices, mesh.faces))


def shell_is_closed(vertices: np.ndarray, faces: np.ndarray) -> bool:
    """Whether the triangles form a closed shell by coordinates, as IFC checks it
    (buildingSMART rule GEM001): with equal coordinates taken as one point, no triangle
    is degenerate and every edge is used exactly twice, once in each direction.

    vertices : (V, 3) float64; faces : (F, 3) int64, zero-based
    """
    points, count = _coordinate_ids(vertices)
    tri = points[faces]
    if ((tri[:, 0] == tri[:, 1]) | (tri[:, 1] == tri[:, 2]) | (tri[:, 2] == tri[:, 0])).any():
        return False
    start = np.concatenate([tri[:, 0], tri[:, 1], tri[:, 2]])
    end = np.concatenate([tri[:, 1], tri[:, 2], tri[:, 0]])
    directed = np.sort(start * count + end)
    if (directed[1:] == directed[:-1]).any():
        return False
    _, counts = np.unique(np.minimum(start, end) * count + np.maximum(start, end), return_counts=True)
    return bool((counts == 2).all())


def _coordinate_ids(vertices: np.ndarray) -> tuple[np.ndarray, int]:
    """(V,) int64 one id per distinct coordinate triple, and how many there are. One
    lexicographic sort: ``np.unique(axis=0)`` on the rows took 4 of curved-350's 30 s of
    meshing."""
    if len(vertices) == 0:
        return np.zeros(0, dtype=np.int64), 0
    order = np.lexsort(vertices.T[::-1])
    ordered = vertices[order]
    new = np.ones(len(vertices), dtype=bool)
    new[1:] = (ordered[1:] != ordered[:-1]).any(axis=1)
    ids = np.empty(len(vertices), dtype=np.int64)
    ids[order] = np.cumsum(new) - 1
    return ids, int(new.sum())


def mesh_volume(mesh: ElementMesh) -> float | None:
    """Enclosed volume, cubic metres, or None when the mesh is not watertight."""
    if not is_watertight(mesh):
        return None
    return float(abs(mesh.to_trimesh().volume))


def convex_hull_mesh(mesh: ElementMesh) -> ElementMesh:
    """The convex hull of ``mesh``'s vertices: always a closed shell by coordinates. The
    fallback for a union that pinches (two parts touching in one vertex or edge), which
    is topologically closed but not a valid closed shell for IFC."""
    from scipy.spatial import ConvexHull, QhullError

    centre = mesh.vertices.mean(axis=0)
    try:
        hull = ConvexHull(mesh.vertices - centre)
    except QhullError:
        raise MeshError(f"mesh {mesh.name}: the union pinches and its points are flat; no closed shell") from None
    used, faces = np.unique(hull.simplices, return_inverse=True)
    faces = faces.reshape(-1, 3)
    vertices = mesh.vertices[used]
    # qhull does not orient its facets: turn each one outward
    normals = np.cross(vertices[faces[:, 1]] - vertices[faces[:, 0]], vertices[faces[:, 2]] - vertices[faces[:, 0]])
    inward = np.einsum("ij,ij->i", normals, vertices[faces[:, 0]] - vertices.mean(axis=0)) < 0
    faces[inward] = faces[inward][:, ::-1]
    return ElementMesh(vertices, faces, mesh.class_name, mesh.instance)
