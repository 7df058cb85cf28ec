"""Seeded synthetic point clouds with every attribute, for the file format tests."""

import numpy as np

from bridgetwin.core.types import PointCloud

CLASSES = {0: "unlabeled", 1: "box_girder", 2: "pier", 3: "bearing", 7: "pavement"}


def make_cloud(rng, n=2000, *, far=True, rgb8=False, crs="EPSG:2056"):
    """A labeled cloud in Swiss coordinates (far from 0) with every attribute."""
    offset = np.array([2_600_000.0, 1_200_000.0, 400.0]) if far else np.zeros(3)
    normals = rng.normal(size=(n, 3))
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    rgb = rng.integers(0, 256, (n, 3)) * 257 if rgb8 else rng.integers(0, 65536, (n, 3))
    return PointCloud(
        rng.uniform([0, -6, -20], [120, 6, 2], (n, 3)) + offset,
        intensity=rng.integers(0, 65536, n),
        rgb=rgb,
        normals=normals,
        label=rng.choice(list(CLASSES), n),
        instance=rng.integers(0, 6, n),
        classes=CLASSES,
        origin=np.floor(offset),
        crs=crs,
    )


def assert_same_attributes(read: PointCloud, expected: PointCloud, xyz_tol: float) -> None:
    assert np.abs(read.xyz - expected.xyz).max() <= xyz_tol
    np.testing.assert_array_equal(read.label, expected.label)
    np.testing.assert_array_equal(read.instance, expected.instance)
    np.testing.assert_array_equal(read.intensity, expected.intensity)
    np.testing.assert_array_equal(read.rgb, expected.rgb)
    assert read.classes == expected.classes
