import numpy as np
import pytest
import trimesh
from mesh_shapes import scan_points

from bridgetwin.mesh.frames import pca_frame
from bridgetwin.mesh.geometry import is_watertight, mesh_volume
from bridgetwin.mesh.partition import partition_mesh


def pier_with_head():
    """A 1.2 m round column 6 m high under a 3.0 x 1.6 x 0.8 m head (a pier)."""
    shift = trimesh.transformations.translation_matrix
    column = trimesh.creation.cylinder(0.6, 6.05, sections=48, transform=shift((0, 0, 3.025)))
    head = trimesh.creation.box((3.0, 1.6, 0.8), shift((0, 0, 6.4)))
    return trimesh.boolean.union([column, head], engine="manifold")


def test_the_cells_under_a_pier_head_do_not_fill_in_a_cone(rng):
    pier = pier_with_head()
    # scanned from the sides and below, not on the column's bottom face
    points = scan_points(pier, 60000, 0.003, rng, keep=lambda normal, p: p[:, 2] > 0.01)
    mesh, params = partition_mesh(points, pca_frame(points), "pier", 1)
    assert 1 in params.steps or -1 in params.steps
    assert is_watertight(mesh)
    underside = points[(np.abs(points[:, 2] - 6.0) < 0.02) & (np.hypot(points[:, 0], points[:, 1]) > 0.7)]
    assert len(underside) > 100
    _, distance, _ = trimesh.proximity.closest_point(mesh.to_trimesh(), underside)
    # a hull across the step would put the mesh tens of centimetres below the underside
    assert np.mean(distance) < 0.01
    assert mesh_volume(mesh) == pytest.approx(pier.volume, rel=0.02)
