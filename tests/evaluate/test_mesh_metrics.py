import numpy as np
import pytest
import trimesh

from bridgetwin.core.types import ElementMesh
from bridgetwin.evaluate.mesh import evaluate_mesh, point_mesh_distance


def element(mesh: trimesh.Trimesh, name="pier") -> ElementMesh:
    return ElementMesh(mesh.vertices, mesh.faces, name, 1)


def test_point_to_mesh_distances_match_the_exact_closest_point(rng):
    mesh = trimesh.creation.box((40.0, 1.0, 2.0))
    points = rng.uniform(-21, 21, (3000, 3)) * [1, 0.1, 0.1]
    _, exact, _ = trimesh.proximity.closest_point(mesh, points)
    assert np.allclose(point_mesh_distance(points, mesh.vertices, mesh.faces), exact, atol=1e-3)


def test_points_a_known_distance_off_a_box_give_that_deviation(rng):
    box = trimesh.creation.box((2.0, 2.0, 2.0))
    points, face = trimesh.sample.sample_surface(box, 5000, seed=1)
    points = points + 0.02 * box.face_normals[face]
    metrics = evaluate_mesh(element(box), points, truth=element(trimesh.creation.box((2.1, 2.1, 2.1))))
    assert metrics.mean_deviation == pytest.approx(0.02, abs=1e-6)
    assert metrics.watertight and metrics.volume == pytest.approx(8.0)
    assert metrics.true_volume == pytest.approx(2.1**3)
    assert metrics.volume_error == pytest.approx(8.0 / 2.1**3 - 1)
    assert metrics.truth_mean == pytest.approx(0.05, abs=0.01)


def test_an_open_mesh_is_not_watertight_and_has_no_volume():
    box = trimesh.creation.box((1.0, 1.0, 1.0))
    open_box = ElementMesh(box.vertices, box.faces[:-2], "pier", 1)
    metrics = evaluate_mesh(open_box, None)
    assert not metrics.watertight and metrics.volume is None
    assert metrics.to_dict()["class"] == "pier"
