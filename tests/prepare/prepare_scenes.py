"""Seeded synthetic scans for the prepare tests: boxes and planes with known labels."""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from bridgetwin.core.types import PointCloud


def sample_rectangle(rng, corner, u, v, density: float, noise: float = 0.003) -> np.ndarray:
    """(M, 3) points uniformly on the rectangle corner + a*u + b*v, ``density`` per m^2."""
    corner, u, v = (np.asarray(a, dtype=np.float64) for a in (corner, u, v))
    area = float(np.linalg.norm(np.cross(u, v)))
    m = int(rng.poisson(density * area))
    a, b = rng.random((2, m))
    return corner + a[:, None] * u + b[:, None] * v + rng.normal(0.0, noise, (m, 3))


def box_faces(lo, hi) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """The six faces (corner, u, v) of an axis-aligned box."""
    lo, hi = np.asarray(lo, dtype=np.float64), np.asarray(hi, dtype=np.float64)
    ex, ey, ez = np.diag(hi - lo)
    return [
        (lo, ey, ez), (lo + ex, ey, ez), (lo, ex, ez),
        (lo + ey, ex, ez), (lo, ex, ey), (lo + ez, ex, ey),
    ]


def small_bridge(rng, density: float = 800.0, offset=(0.0, 0.0, 0.0)) -> PointCloud:
    """A 6 m girder box on a pier over a 10 x 6 m ground patch; labels 1 girder, 2 pier,
    9 ground; the far half of the ground is scanned at a third of the density."""
    parts, labels = [], []
    for corner, u, v in box_faces((-3, -1.5, 3), (3, 1.5, 4.5)):
        parts.append(sample_rectangle(rng, corner, u, v, density))
        labels.append(1)
    for corner, u, v in box_faces((-0.5, -0.5, 0.02), (0.5, 0.5, 3))[:4]:
        parts.append(sample_rectangle(rng, corner, u, v, density))
        labels.append(2)
    parts.append(sample_rectangle(rng, (-5, -3, 0), (10, 0, 0), (0, 3, 0), density))
    parts.append(sample_rectangle(rng, (-5, 0, 0), (10, 0, 0), (0, 3, 0), density / 3))
    labels += [9, 9]
    label = np.concatenate([np.full(len(p), c, np.uint8) for p, c in zip(parts, labels)])
    xyz = np.concatenate(parts) + np.asarray(offset)
    n = len(xyz)
    return PointCloud(
        xyz,
        intensity=rng.integers(0, 60000, n).astype(np.uint16),
        rgb=rng.integers(0, 65535, (n, 3)).astype(np.uint16),
        label=label,
        instance=np.where(label == 9, 0, 1).astype(np.int32),
    )


def plant_strays(rng, cloud: PointCloud, fraction=0.01, near=0.3, far=3.0) -> PointCloud:
    """``cloud`` plus ``fraction`` x N points ``near``..``far`` metres from every point of
    it, label 0; shuffled."""
    want = int(round(fraction * len(cloud)))
    tree = cKDTree(cloud.xyz)
    found = np.zeros((0, 3))
    while len(found) < want:
        base = cloud.xyz[rng.integers(0, len(cloud), 4 * want)]
        step = rng.normal(size=base.shape)
        step *= rng.uniform(near, far, (len(base), 1)) / np.linalg.norm(step, axis=1, keepdims=True)
        candidate = base + step
        d = tree.query(candidate)[0]
        found = np.concatenate([found, candidate[(d >= near) & (d <= far)]])
    strays = found[:want]
    n = len(strays)
    extra = PointCloud(
        strays,
        intensity=np.zeros(n, np.uint16),
        rgb=np.zeros((n, 3), np.uint16),
        label=np.zeros(n, np.uint8),
        instance=np.zeros(n, np.int32),
    )
    joined = PointCloud.concatenate([cloud, extra])
    return joined.subset(rng.permutation(len(joined)))
