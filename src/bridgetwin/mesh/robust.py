"""Point cleaning before hulls: spacing, stray-point removal, pull-to-surface denoising.

Convex hulls take the outermost points, so one stray point inflates a hull and scanner
noise pushes every face outward by two or three standard deviations. These functions
remove what lies off the surface and project noisy points onto their local plane.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from bridgetwin.core.errors import MeshError


def estimate_spacing(xyz: np.ndarray, sample: int = 20000, seed: int = 0) -> float:
    """Median distance to the nearest neighbour, metres.

    xyz : (N, 3) float64, metres, any frame; N >= 2. A random subset of ``sample`` points
    is queried against all points, so the figure is that of the whole cloud.
    """
    if len(xyz) < 2:
        raise MeshError("spacing: needs at least 2 points")
    tree = cKDTree(xyz)
    rng = np.random.default_rng(seed)
    pick = xyz if len(xyz) <= sample else xyz[rng.choice(len(xyz), sample, replace=False)]
    distance, _ = tree.query(pick, k=2, workers=-1)
    nearest = distance[:, 1]
    nearest = nearest[nearest > 0]
    if len(nearest) == 0:
        raise MeshError("spacing: all points coincide")
    return float(np.median(nearest))


def stray_points(
    xyz: np.ndarray, neighbours: int = 8, std: float = 3.0, support: int = 0, support_radius: float = 0.0
) -> np.ndarray:
    """(N,) bool, True for points far off the surface (statistical outlier test).

    A point is stray when its mean distance to its ``neighbours`` nearest neighbours
    exceeds the median of that figure by ``std`` robust standard deviations (MAD based,
    so a few hundred outliers do not widen the threshold that should catch them), unless
    at least ``support`` other points lie within ``support_radius`` metres of it: then it
    is on a sparsely scanned face (a small element seen on a few sides, where a face of a
    dozen points has its nearest neighbours across the element), not off the surface.
    """
    k = min(neighbours, len(xyz) - 1)
    if k < 1:
        return np.zeros(len(xyz), dtype=bool)
    tree = cKDTree(xyz)
    distance, _ = tree.query(xyz, k=k + 1, workers=-1)
    mean = distance[:, 1:].mean(axis=1)
    median = np.median(mean)
    mad = 1.4826 * np.median(np.abs(mean - median))
    stray = mean > median + std * max(mad, 0.25 * median)
    if support > 0 and support_radius > 0 and stray.any():
        suspects = np.flatnonzero(stray)
        counts = tree.query_ball_point(xyz[suspects], support_radius, return_length=True, workers=-1)
        stray[suspects[np.asarray(counts) - 1 >= support]] = False
    return stray


def denoise_to_planes(
    xyz: np.ndarray, neighbours: int = 16, planarity: float = 0.02, pool: int = 48, chunk: int = 50000
) -> np.ndarray:
    """(N, 3) float64 points moved onto the faces they were sampled from.

    Each point's ``neighbours`` nearest neighbours give a local plane; a neighbourhood is
    flat when its smallest covariance eigenvalue is below ``planarity`` of the eigenvalue
    sum. A point of a flat neighbourhood is projected onto its plane; every other point
    is moved to the least-squares meeting point of the flat planes among its ``pool``
    nearest points, each plane weighted by how close the point already
    lies to it (a few noise standard deviations): on a face this is the projection onto
    the face, near an edge the point moves onto the edge line, near a corner onto the
    corner. Noise thus no longer pushes the hulls outward, while edges stay sharp.
    Work is done ``chunk`` points at a time to bound memory.
    """
    n = len(xyz)
    k = min(neighbours, n)
    if k < 4:
        return xyz.copy()
    tree = cKDTree(xyz)
    centre = np.empty_like(xyz)
    normal = np.empty_like(xyz)
    values = np.empty_like(xyz)
    for a in range(0, n, chunk):
        _, index = tree.query(xyz[a : a + chunk], k=k, workers=-1)
        near = xyz[index]
        c = near.mean(axis=1)
        d = near - c[:, None, :]
        w, v = np.linalg.eigh(np.einsum("nki,nkj->nij", d, d) / k)
        centre[a : a + chunk], normal[a : a + chunk], values[a : a + chunk] = c, v[:, :, 0], w
    flat = values[:, 0] <= planarity * np.maximum(values.sum(axis=1), 1e-300)
    if not flat.any():
        return xyz.copy()
    width = max(2.0 * float(np.sqrt(np.median(np.maximum(values[flat, 0], 0.0)))), 1e-6)
    flat_tree = cKDTree(centre[flat])
    flat_centre, flat_normal = centre[flat], normal[flat]
    kp = min(pool, int(flat.sum()))
    radius = np.sqrt(np.median(values.sum(axis=1))) * 3.0
    out = xyz.copy()
    # a point on a flat neighbourhood goes onto its own plane; only the others (edges and
    # corners, a small share) need the meeting point of the planes around them
    offset_own = np.einsum("ni,ni->n", xyz - centre, normal)
    own = flat & (np.abs(offset_own) <= 4 * width)
    out[own] -= offset_own[own, None] * normal[own]
    rest = np.flatnonzero(~own)
    for a in range(0, len(rest), chunk):
        pick = rest[a : a + chunk]
        p = xyz[pick]
        dist, index = flat_tree.query(p, k=kp, workers=-1)
        index = index.reshape(len(p), -1)
        dist = dist.reshape(len(p), -1)
        n_i, c_i = flat_normal[index], flat_centre[index]
        offset = np.einsum("nkj,nkj->nk", p[:, None, :] - c_i, n_i)
        weight = np.exp(-0.5 * (offset / width) ** 2) * (dist <= radius)
        total = weight.sum(axis=1)
        nn = np.einsum("nk,nki,nkj->nij", weight, n_i, n_i)
        rhs = np.einsum("nk,nki,nk->ni", weight, n_i, np.einsum("nkj,nkj->nk", c_i, n_i))
        damping = 0.1 * np.maximum(total, 1e-9)
        system = nn + damping[:, None, None] * np.eye(3)
        moved = np.linalg.solve(system, (rhs + damping[:, None] * p)[..., None])[..., 0]
        step = np.linalg.norm(moved - p, axis=1)
        ok = (total > 1e-6) & (step <= 4 * width)
        out[pick[ok]] = moved[ok]
    return out


def point_components(xyz: np.ndarray, gap: float) -> np.ndarray:
    """(N,) int64 component of each point: points closer than about ``gap`` metres are
    connected (through chains of points).

    xyz : (N, 3) float64, metres, any frame. The points are binned into cubes of edge
    ``gap``; occupied cubes that touch (26-neighbourhood) are one component, so two points
    in one component are at most about ``2 * sqrt(3) * gap`` apart per link and two points
    less than ``gap`` apart are always in the same component. Works on the occupied cubes
    only, so a long element needs no dense grid.
    """
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    if gap <= 0 or not np.isfinite(gap):
        raise MeshError(f"components: gap must be > 0 metres, got {gap}")
    if len(xyz) == 0:
        return np.zeros(0, dtype=np.int64)
    cube = np.floor((xyz - xyz.min(axis=0)) / gap).astype(np.int64) + 1
    span = cube.max(axis=0) + 2
    key = (cube[:, 0] * span[1] + cube[:, 1]) * span[2] + cube[:, 2]
    cubes, of_point = np.unique(key, return_inverse=True)
    rows, cols = [], []
    for dx in (-1, 0, 1):
        for dy in (-1, 0, 1):
            for dz in (-1, 0, 1):
                if (dx, dy, dz) <= (0, 0, 0):
                    continue  # each of the 13 forward offsets once
                shifted = cubes + (dx * span[1] + dy) * span[2] + dz
                at = np.clip(np.searchsorted(cubes, shifted), 0, len(cubes) - 1)
                hit = cubes[at] == shifted
                rows.append(np.flatnonzero(hit))
                cols.append(at[hit])
    rows, cols = np.concatenate(rows), np.concatenate(cols)
    graph = coo_matrix((np.ones(len(rows), dtype=np.int8), (rows, cols)), shape=(len(cubes), len(cubes)))
    _, label = connected_components(graph, directed=False)
    return label[of_point.reshape(-1)].astype(np.int64)
