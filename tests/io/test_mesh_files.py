import numpy as np
import trimesh

from bridgetwin.core import ElementMesh
from bridgetwin.io.mesh import read_mesh, write_mesh


def test_a_mesh_at_national_grid_coordinates_round_trips_exactly_with_its_identity(tmp_path):
    box = trimesh.creation.box((0.3, 0.2, 0.1))
    vertices = box.vertices + [2_600_123.456, 1_200_654.321, 432.1]
    path = write_mesh(ElementMesh(vertices, box.faces, "bearing", 4), tmp_path / "b.ply")
    back = read_mesh(path)
    assert (back.class_name, back.instance) == ("bearing", 4)
    np.testing.assert_array_equal(back.vertices, vertices)
    np.testing.assert_array_equal(back.faces, box.faces)
    assert back.to_trimesh().is_watertight
