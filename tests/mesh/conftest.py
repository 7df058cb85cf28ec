"""Fixtures of the mesh tests."""

import pytest
import trimesh

from mesh_shapes import scan_points


@pytest.fixture
def noisy_box(rng):
    box = trimesh.creation.box((4.0, 1.0, 2.0))
    return box, scan_points(box, 20000, 0.005, rng)
