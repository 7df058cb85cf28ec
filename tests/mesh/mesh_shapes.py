"""Seeded synthetic element shapes and their scanned points, with known volumes."""

import numpy as np
import trimesh


def scan_points(mesh: trimesh.Trimesh, count: int, noise: float, rng: np.random.Generator, keep=None) -> np.ndarray:
    """Points sampled on ``mesh``'s surface with Gaussian noise; ``keep`` filters faces."""
    points, face = trimesh.sample.sample_surface(mesh, count, seed=int(rng.integers(1 << 31)))
    if keep is not None:
        points = points[keep(mesh.face_normals[face], points)]
    return points + rng.normal(0.0, noise, points.shape)


def l_shape(length: float = 3.0, size: float = 1.0, arm: float = 0.3) -> trimesh.Trimesh:
    """An L-section beam along x: arms of ``size`` x ``arm`` in (y, z)."""
    a = trimesh.creation.box((length, size, arm), trimesh.transformations.translation_matrix((0, 0, arm / 2)))
    b = trimesh.creation.box((length, arm, size), trimesh.transformations.translation_matrix((0, (arm - size) / 2, size / 2)))
    return trimesh.boolean.union([a, b], engine="manifold")


