"""Mesh simplification to a tolerance, keeping meshes closed (the paper used Rhino's
ReduceMesh)."""

from __future__ import annotations

import numpy as np

from bridgetwin.core.errors import MeshError
from bridgetwin.core.types import ElementMesh
from bridgetwin.mesh.geometry import is_watertight, manifold_to_arrays, to_manifold


def simplify_mesh(
    mesh: ElementMesh, tolerance: float, method: str = "manifold", max_area_change: float = 0.05
) -> ElementMesh:
    """A mesh with fewer triangles whose surface moved by less than ``tolerance`` metres.

    method : "manifold" (manifold3d edge collapse; the result stays a closed manifold and
        every surface moves by less than ``tolerance``) or "quadric" (fast-simplification,
        for meshes that are not closed solids, e.g. baselines; the reduction is chosen so
        the volume changes by less than the tolerance times the surface area).
    A watertight input whose simplification is no longer watertight is returned unchanged,
    as is one whose surface area changes by more than ``max_area_change`` of it (parts of
    a sliver thinner than the tolerance collapsed, leaving its points far off the mesh).
    """
    if tolerance < 0 or not np.isfinite(tolerance):
        raise MeshError(f"simplify: tolerance must be >= 0 metres, got {tolerance}")
    if tolerance == 0 or len(mesh.faces) == 0:
        return mesh
    closed = is_watertight(mesh)
    if method == "manifold":
        if not closed:
            return simplify_mesh(mesh, tolerance, "quadric")
        centre = mesh.vertices.mean(axis=0)
        shifted = ElementMesh(mesh.vertices - centre, mesh.faces, mesh.class_name, mesh.instance)
        simplified = to_manifold(shifted).simplify(tolerance)
        if simplified.is_empty():  # a sliver thinner than the tolerance collapses
            return mesh
        vertices, faces = manifold_to_arrays(simplified)
        result = ElementMesh(vertices + centre, faces, mesh.class_name, mesh.instance)
        before = float(mesh.to_trimesh().area)
        if abs(float(result.to_trimesh().area) - before) > max_area_change * before:
            return mesh
    elif method == "quadric":
        result = _quadric(mesh, tolerance)
    else:
        raise MeshError(f"simplify: unknown method {method!r}; use 'manifold' or 'quadric'")
    if closed and not is_watertight(result):
        return mesh
    return result


def _quadric(mesh: ElementMesh, tolerance: float) -> ElementMesh:
    import fast_simplification

    tm = mesh.to_trimesh()
    budget = tolerance * tm.area
    volume = _signed_volume(mesh.vertices, mesh.faces)
    centre = mesh.vertices.mean(axis=0)
    for reduction in (0.9, 0.75, 0.5, 0.25):
        points, faces = fast_simplification.simplify(mesh.vertices - centre, mesh.faces, reduction)
        if len(faces) and abs(_signed_volume(points, faces) - volume) <= budget:
            return ElementMesh(points + centre, faces, mesh.class_name, mesh.instance)
    return mesh


def _signed_volume(vertices: np.ndarray, faces: np.ndarray) -> float:
    v = vertices - vertices.mean(axis=0)
    a, b, c = v[faces[:, 0]], v[faces[:, 1]], v[faces[:, 2]]
    return float(np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6.0)
