"""What makes a real bridge scan imperfect: vegetation that occludes, and parts of
elements that no station captured (traffic, vegetation, distance).

Plants are small closed meshes (class "vegetation"): bushes are lumpy ellipsoids, trees a
trunk with a lumpy crown. They are ray-cast with the bridge, so they hide what lies behind
them. Incompleteness removes contiguous parts of an element's measured points.
"""

from __future__ import annotations

from typing import Literal

import numpy as np

from bridgetwin.core.errors import ParameterError
from bridgetwin.core.types import ElementMesh

VEGETATION = "vegetation"


def lumpy_ellipsoid(
    centre: np.ndarray, radii: np.ndarray, rng: np.random.Generator, lumpiness: float = 0.15
) -> tuple[np.ndarray, np.ndarray]:
    """A closed, star-shaped blob: an icosphere scaled to ``radii`` with radial noise.

    centre : (3,) float64, metres; radii : (3,) float64, metres
    lumpiness : relative radial perturbation of the vertices, in [0, 0.5)
    Returns vertices (V, 3) float64 and faces (F, 3) int64, counter-clockwise outside.
    """
    import trimesh

    sphere = trimesh.creation.icosphere(subdivisions=2)
    scale = 1.0 + lumpiness * rng.uniform(-1.0, 1.0, len(sphere.vertices))
    vertices = sphere.vertices * scale[:, None] * np.asarray(radii)[None, :] + centre
    return vertices, np.asarray(sphere.faces, dtype=np.int64)


def _cylinder(base: np.ndarray, radius: float, height: float) -> tuple[np.ndarray, np.ndarray]:
    import trimesh

    trunk = trimesh.creation.cylinder(radius=radius, height=height, sections=8)
    vertices = trunk.vertices + base + np.array([0.0, 0.0, height / 2])
    return vertices, np.asarray(trunk.faces, dtype=np.int64)


def vegetation_meshes(
    sites: np.ndarray,
    is_tree: np.ndarray,
    rng: np.random.Generator,
    bush_radius: tuple[float, float] = (0.5, 1.5),
    tree_height: tuple[float, float] = (4.0, 10.0),
    crown_radius: tuple[float, float] = (1.5, 3.0),
) -> tuple[ElementMesh, ...]:
    """One closed mesh per plant, class "vegetation", instances 1..P.

    sites : (P, 3) float64, metres, project CRS: ground points the plants stand on
    is_tree : (P,) bool; False = bush
    bush_radius, tree_height, crown_radius : (min, max) metres, drawn uniformly
    A tree is a trunk and a crown in one mesh (two overlapping closed shells).
    """
    sites = np.asarray(sites, dtype=np.float64).reshape(-1, 3)
    plants = []
    for number, (site, tree) in enumerate(zip(sites, np.asarray(is_tree, dtype=bool)), start=1):
        if tree:
            height = rng.uniform(*tree_height)
            crown = rng.uniform(*crown_radius)
            trunk_top = max(height - 1.5 * crown, 1.0)
            trunk_v, trunk_f = _cylinder(site, rng.uniform(0.12, 0.3), trunk_top + 0.5 * crown)
            centre = site + np.array([0.0, 0.0, trunk_top + crown])
            crown_v, crown_f = lumpy_ellipsoid(centre, np.array([crown, crown, crown * 1.1]), rng)
            vertices = np.vstack([trunk_v, crown_v])
            faces = np.vstack([trunk_f, crown_f + len(trunk_v)])
        else:
            radius = rng.uniform(*bush_radius)
            radii = np.array([radius, radius * rng.uniform(0.7, 1.0), radius * 0.7])
            vertices, faces = lumpy_ellipsoid(site + np.array([0.0, 0.0, 0.5 * radii[2]]), radii, rng)
        plants.append(ElementMesh(vertices, faces, VEGETATION, number))
    return tuple(plants)


def plant_size(is_tree: np.ndarray, crown_radius: tuple[float, float], bush_radius: tuple[float, float]):
    """(P,) float64, metres: the largest plan radius a plant can reach, for clearances."""
    return np.where(np.asarray(is_tree, dtype=bool), crown_radius[1] * 1.15, bush_radius[1] * 1.15)


def remove_parts(
    xyz: np.ndarray,
    group: np.ndarray,
    chosen: np.ndarray,
    ratio: float,
    rng: np.random.Generator,
    parts: int = 1,
    mode: Literal["run", "blob"] = "run",
) -> np.ndarray:
    """Mask of the points to keep after removing contiguous parts of chosen groups.

    xyz : (N, 3) float64, metres, any frame
    group : (N,) int64, one id per element instance
    chosen : (N,) bool, True for points whose group may lose parts
    ratio : share of each chosen group's points to remove, in [0, 1)
    parts : number of separate parts removed per group (their sizes add up to the share)
    mode : "run" removes runs along the group's longest axis (a slab across the element,
        e.g. a road divider missing over some metres); "blob" grows each part from a random
        seed point by nearest neighbours.
    Returns (N,) bool, False for removed points.
    """
    if not 0.0 <= ratio < 1.0:
        raise ParameterError(f"incomplete: ratio must be in [0, 1), got {ratio}")
    if parts < 1:
        raise ParameterError(f"incomplete_parts must be >= 1, got {parts}")
    if mode not in ("run", "blob"):
        raise ParameterError(f"incomplete_mode must be 'run' or 'blob', got {mode!r}")
    keep = np.ones(len(xyz), dtype=bool)
    if ratio == 0.0:
        return keep
    for gid in np.unique(group[chosen]):
        members = np.flatnonzero((group == gid) & chosen)
        remove = int(round(ratio * len(members)))
        if remove == 0:
            continue
        sizes = np.full(parts, remove // parts)
        sizes[: remove % parts] += 1
        sizes = sizes[sizes > 0]
        points = xyz[members]
        if mode == "run":
            lost = _runs(points, sizes, rng)
        else:
            lost = _blobs(points, sizes, rng)
        keep[members[lost]] = False
    return keep


def _longest_axis(points: np.ndarray) -> np.ndarray:
    centred = points - points.mean(axis=0)
    covariance = np.einsum("ni,nj->ij", centred, centred) / max(len(points), 1)
    _, vectors = np.linalg.eigh(covariance)
    return vectors[:, -1]


def _runs(points: np.ndarray, sizes: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Indices of ``len(sizes)`` disjoint runs of the points sorted along the longest axis."""
    order = np.argsort(np.einsum("ni,i->n", points, _longest_axis(points)), kind="stable")
    free = len(points) - int(sizes.sum())
    # split the kept points into len(sizes) + 1 random gaps around the runs
    cuts = np.sort(rng.integers(0, free + 1, len(sizes)))
    gaps = np.diff(np.concatenate([[0], cuts]))
    starts = np.cumsum(gaps) + np.concatenate([[0], np.cumsum(sizes)[:-1]])
    runs = [order[start : start + size] for start, size in zip(starts, sizes)]
    return np.concatenate(runs)


def _blobs(points: np.ndarray, sizes: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Indices of blobs: each the ``size`` nearest remaining points of a random seed."""
    from scipy.spatial import cKDTree

    alive = np.ones(len(points), dtype=bool)
    lost = []
    for size in sizes:
        index = np.flatnonzero(alive)
        tree = cKDTree(points[index])
        seed = points[index[rng.integers(len(index))]]
        _, near = tree.query(seed, k=int(size))
        near = index[np.atleast_1d(near)]
        alive[near] = False
        lost.append(near)
    return np.concatenate(lost)
