"""Elements that stand in the ground end at its surface.

A scanner sees a pier, an abutment or a wing wall down to the ground around it; its foot,
its foundation and the part behind the fill are never seen. A solid filled down to the
lowest point of the element is then neither the element above the ground nor the whole
element with its foundation, which no scan shows. The ground surface is taken from the
points labeled as terrain around the element, filled in under the element itself, and
the element's solid is cut there (the model's element is what stands above the ground,
as the quantities compare it)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bridgetwin.core.errors import MeshError
from bridgetwin.core.types import ElementMesh

#: at most this many ground cells per element: a coarser cell over a large element (a
#: wall of hundreds of metres, or an instance with a stray point far off)
MAX_GROUND_CELLS = 250_000


@dataclass(frozen=True)
class GroundPatch:
    """The ground surface on a grid of plan cells around one element.

    origin : (2,) float64 x, y of the centre of cell (0, 0), metres, project CRS
    cell : cell edge, metres
    height : (rows, cols) float64 ground height at each cell centre, metres (every cell
        filled: cells no terrain point fell in are interpolated from the others)
    seen : share of the cells that held terrain points
    """

    origin: np.ndarray
    cell: float
    height: np.ndarray
    seen: float


def ground_patch(ground_xyz: np.ndarray, lo: np.ndarray, hi: np.ndarray, cell: float) -> GroundPatch | None:
    """The :class:`GroundPatch` over the plan box ``lo``-``hi`` (2,) from the terrain
    points ``ground_xyz`` (N, 3): the lowest point of each cell (the ground where it meets
    a wall's foot, not the slope above it), the empty cells filled linearly between the
    others (nearest outside their hull). None with fewer than three cells holding points."""
    from scipy.interpolate import griddata

    shape = np.maximum(np.ceil((hi - lo) / cell).astype(np.int64), 1) + 1
    ij = np.floor((ground_xyz[:, :2] - lo) / cell + 0.5).astype(np.int64)
    inside = np.all((ij >= 0) & (ij < shape), axis=1)
    flat = ij[inside, 0] * shape[1] + ij[inside, 1]
    lowest = np.full(int(shape[0] * shape[1]), np.inf)
    np.minimum.at(lowest, flat, ground_xyz[inside, 2])
    known = np.isfinite(lowest)
    if known.sum() < 3:
        return None
    rows, cols = np.divmod(np.arange(len(lowest)), shape[1])
    grid = np.column_stack([rows, cols]).astype(np.float64)
    height = lowest.copy()
    try:
        height[~known] = griddata(grid[known], lowest[known], grid[~known], method="linear")
    except Exception:  # noqa: BLE001 - qhull refuses cells all on one line: nearest only
        height[~known] = np.nan
    gaps = ~np.isfinite(height)
    if gaps.any():
        height[gaps] = griddata(grid[known], lowest[known], grid[gaps], method="nearest")
    return GroundPatch(lo.astype(np.float64), cell, height.reshape(tuple(shape)), float(known.mean()))


def patch_surface(patch: GroundPatch) -> ElementMesh:
    """The patch as an open height-field surface facing the sky (two triangles a cell)."""
    rows, cols = patch.height.shape
    r, c = np.meshgrid(np.arange(rows), np.arange(cols), indexing="ij")
    vertices = np.column_stack([patch.origin[0] + r.ravel() * patch.cell, patch.origin[1] + c.ravel() * patch.cell,
                                patch.height.ravel()])
    corner = (r[:-1, :-1] * cols + c[:-1, :-1]).ravel()
    faces = np.concatenate([np.column_stack([corner, corner + cols, corner + cols + 1]),
                            np.column_stack([corner, corner + cols + 1, corner + 1])])
    return ElementMesh(vertices, faces, "ground")


def ground_solid(terrain: ElementMesh, bottom: float, centre: np.ndarray) -> ElementMesh:
    """The closed solid between the ground surface and height ``bottom``, metres.

    terrain : the ground as an open height-field surface (each vertical line meets it
    once, as ``synth`` writes it), project CRS; the solid is given in coordinates minus
    ``centre`` (3,), so booleans keep their precision far from the CRS origin.
    """
    import trimesh

    top = trimesh.Trimesh(terrain.vertices - centre, terrain.faces, process=True)
    faces = np.asarray(top.faces)
    if float(top.face_normals[:, 2] @ top.area_faces) < 0:  # the surface faces the sky
        faces = faces[:, ::-1]
    n = len(top.vertices)
    low = np.asarray(top.vertices).copy()
    low[:, 2] = bottom - centre[2]
    directed = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    _, inverse, counts = np.unique(np.sort(directed, axis=1), axis=0, return_inverse=True, return_counts=True)
    a, b = directed[counts[inverse.ravel()] == 1].T  # the rim, in the winding of the faces
    # a wall quad under each rim edge a -> b, facing away from the surface (to its right)
    walls = np.concatenate([np.column_stack([a, b + n, b]), np.column_stack([a, a + n, b + n])])
    solid = trimesh.Trimesh(np.vstack([top.vertices, low]), np.vstack([faces, faces[:, ::-1] + n, walls]),
                            process=False)
    if not solid.is_volume:
        raise MeshError("ground: the terrain surface is no height field with one rim; cannot close it into a solid")
    return ElementMesh(np.asarray(solid.vertices) + centre, np.asarray(solid.faces), "ground", terrain.instance)


@dataclass(frozen=True)
class GroundCut:
    """An element's solid cut at the ground surface.

    mesh : the cut solid, or the solid as it was when the cut was refused
    removed : share of the volume below the ground surface (cut off, or that would have been)
    seen : share of the ground patch's cells that held terrain points
    cell : the patch's cell edge, metres (coarser than asked over a large element)
    refused : why the cut was not made, or None
    """

    mesh: ElementMesh
    removed: float
    seen: float
    cell: float
    refused: str | None = None


def cut_at_ground(mesh: ElementMesh, ground_xyz: np.ndarray, cell: float, margin: float,
                  max_removed: float) -> GroundCut | None:
    """``mesh`` less what lies below the ground surface of the terrain points
    ``ground_xyz`` (N, 3) within ``margin`` metres of its plan box. None when no ground is
    seen there; refused (the solid kept) when the cut would take more than
    ``max_removed`` of its volume or leave it open."""
    from bridgetwin.mesh.geometry import is_watertight, manifold_to_arrays, to_manifold

    lo = mesh.vertices[:, :2].min(axis=0) - margin
    hi = mesh.vertices[:, :2].max(axis=0) + margin
    cell = max(cell, float(np.sqrt(np.prod(hi - lo) / MAX_GROUND_CELLS)))
    near = np.all((ground_xyz[:, :2] >= lo) & (ground_xyz[:, :2] <= hi), axis=1)
    patch = ground_patch(ground_xyz[near], lo, hi, cell) if near.any() else None
    if patch is None:
        return None
    centre = mesh.vertices.mean(axis=0)
    bottom = float(min(mesh.vertices[:, 2].min(), patch.height.min())) - 1.0
    try:
        below = ground_solid(patch_surface(patch), bottom, centre)
    except MeshError as error:
        return GroundCut(mesh, 0.0, patch.seen, cell, str(error))
    solid = to_manifold(ElementMesh(mesh.vertices - centre, mesh.faces, mesh.class_name, mesh.instance))
    kept = solid - to_manifold(ElementMesh(below.vertices - centre, below.faces, "ground"))
    volume = float(solid.volume())
    removed = 1.0 - float(kept.volume()) / volume if volume > 0 else 0.0
    if removed > max_removed or kept.is_empty():
        return GroundCut(mesh, removed, patch.seen, cell, f"it would take {removed:.0%} of the volume")
    vertices, faces = manifold_to_arrays(kept)
    cut = ElementMesh(vertices + centre, faces, mesh.class_name, mesh.instance)
    if len(faces) == 0 or not is_watertight(cut):
        return GroundCut(mesh, removed, patch.seen, cell, "the cut solid is not closed")
    return GroundCut(cut, removed, patch.seen, cell)
