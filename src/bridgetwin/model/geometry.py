"""Element meshes prepared for IFC: cleaned, moved to the local origin, measured."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bridgetwin.core.errors import ModelError
from bridgetwin.mesh.geometry import shell_is_closed
from bridgetwin.core.types import ElementMesh
from bridgetwin.model.config import ModelSettings


@dataclass(frozen=True, eq=False)
class PreparedMesh:
    """One element's mesh as it goes into the IFC file.

    vertices : (V, 3) float64, metres, relative to the local origin
    faces : (F, 3) int64, zero-based, outward-facing when ``closed``
    closed : a closed shell by coordinates (GEM001): IfcTriangulatedFaceSet.Closed
    volume : enclosed volume, cubic metres (None unless watertight by vertex index)
    area : surface area, square metres
    length : longest edge of the minimum oriented bounding box, metres
    """

    vertices: np.ndarray
    faces: np.ndarray
    closed: bool
    volume: float | None
    area: float
    length: float


def local_origin(meshes: list[ElementMesh], settings: ModelSettings, georeferenced: bool = True) -> np.ndarray:
    """(3,) float64 local origin, metres, project CRS: the given one; else, for a
    georeferenced model, the centre of the meshes' plan bounding box rounded to
    ``settings.origin_step`` and their lowest point rounded down to
    ``settings.height_step`` (the model starts at z = 0, IfcMapConversion carries the
    height); a model in the scan's local frame keeps (0, 0, 0)."""
    if settings.origin is not None:
        return np.asarray(settings.origin, dtype=np.float64)
    if not georeferenced:
        return np.zeros(3)
    lows = np.min([m.vertices.min(axis=0) for m in meshes], axis=0)
    highs = np.max([m.vertices.max(axis=0) for m in meshes], axis=0)
    step = settings.origin_step
    plan = np.round((lows[:2] + highs[:2]) / 2.0 / step) * step
    height = np.floor(lows[2] / settings.height_step) * settings.height_step
    return np.array([plan[0], plan[1], height], dtype=np.float64)


def prepare_mesh(mesh: ElementMesh, origin: np.ndarray, settings: ModelSettings) -> PreparedMesh:
    """Move ``mesh`` to the local ``origin``, orient it outward and measure it. A mesh
    that is not closed as given is repaired first (split seams merged, degenerate and
    repeated triangles dropped); if it is still open it is written open, without volume.

    Raises :class:`ModelError` naming the mesh when nothing is left to write.
    """
    import trimesh

    if len(mesh.vertices) == 0 or len(mesh.faces) == 0:
        raise ModelError(f"mesh {mesh.name}: has no triangles; remove it or re-run the mesh stage")
    if mesh.faces.min() < 0 or mesh.faces.max() >= len(mesh.vertices):
        raise ModelError(f"mesh {mesh.name}: a face refers to a vertex that does not exist")
    tm = trimesh.Trimesh(mesh.vertices - origin, mesh.faces, process=False)
    if not (_is_solid(tm) and shell_is_closed(tm.vertices, tm.faces)):
        repaired = _repaired(tm, settings)
        if len(repaired.faces) == 0:
            raise ModelError(f"mesh {mesh.name}: only degenerate triangles; re-run the mesh stage")
        if _is_solid(repaired) or not _is_solid(tm):
            tm = repaired
    solid = _is_solid(tm)
    closed = solid and shell_is_closed(tm.vertices, tm.faces)
    volume = None
    if solid:
        if tm.volume < 0:
            tm.invert()
        volume = float(tm.volume)
    return PreparedMesh(
        vertices=np.asarray(tm.vertices, dtype=np.float64),
        faces=np.asarray(tm.faces, dtype=np.int64),
        closed=closed,
        volume=volume,
        area=float(tm.area),
        length=_length(np.asarray(tm.vertices)),
    )


def _is_solid(tm) -> bool:
    """Watertight with consistent winding by vertex index: the volume is defined."""
    return bool(tm.is_watertight and tm.is_winding_consistent)


def _repaired(tm, settings: ModelSettings):
    """``tm`` with vertices within ``merge_tolerance`` merged and degenerate or repeated
    triangles removed: closes meshes whose seams are split. A mesh that is already
    closed is left alone, since merging can pinch close but distinct vertices."""
    tm = tm.copy()
    tm.merge_vertices(digits_vertex=_digits(settings.merge_tolerance))
    keep = (tm.area_faces > settings.min_face_area) & tm.nondegenerate_faces()
    tm.update_faces(keep)
    tm.update_faces(tm.unique_faces())
    tm.remove_unreferenced_vertices()
    return tm


def _digits(tolerance: float) -> int:
    return int(max(0, np.ceil(-np.log10(tolerance)))) if tolerance > 0 else 12


def _length(vertices: np.ndarray) -> float:
    import trimesh
    from scipy.spatial import QhullError

    if len(vertices) < 4:
        return float(np.ptp(vertices, axis=0).max())
    try:
        _, extents = trimesh.bounds.oriented_bounds(vertices)
    except (QhullError, ValueError):  # flat point sets: the axis-aligned box is exact enough
        extents = np.ptp(vertices, axis=0)
    return float(np.max(extents))
