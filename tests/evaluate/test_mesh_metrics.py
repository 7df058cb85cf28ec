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


def _sloped_ground(offset=(0.0, 0.0, 0.0), step=0.5) -> ElementMesh:
    """The plane z = 0.2 + 0.1 x as an open grid over [-5, 5]^2 (faces to the sky)."""
    g = np.arange(-5.0, 5.0 + step / 2, step)
    xx, yy = np.meshgrid(g, g, indexing="ij")
    vertices = np.column_stack([xx.ravel(), yy.ravel(), 0.2 + 0.1 * xx.ravel()]) + offset
    idx = np.arange(len(g) ** 2).reshape(len(g), len(g))
    a, b, c, d = idx[:-1, :-1].ravel(), idx[1:, :-1].ravel(), idx[1:, 1:].ravel(), idx[:-1, 1:].ravel()
    return ElementMesh(vertices, np.concatenate([np.column_stack([a, b, c]), np.column_stack([a, c, d])]), "ground")


def test_the_volume_above_a_sloped_ground_is_the_part_of_the_box_above_it():
    from bridgetwin.evaluate.mesh import volume_above_ground

    box = trimesh.creation.box((2.0, 2.0, 2.0))  # z from -1 to 1; the ground cuts it at 0.2 + 0.1 x
    assert volume_above_ground(element(box), _sloped_ground()) == pytest.approx(4.0 * 0.8, rel=1e-9)
    far = (500_000.0, 5_400_000.0, 300.0)  # a project CRS far from the origin
    moved = element(box.copy().apply_translation(far))
    assert volume_above_ground(moved, _sloped_ground(far)) == pytest.approx(3.2, rel=1e-6)
    lifted = element(box.copy().apply_translation((0, 0, 5.0)))  # wholly above the ground
    assert volume_above_ground(lifted, _sloped_ground()) == pytest.approx(8.0)


def test_a_mesh_of_the_seen_part_has_no_volume_error_above_the_ground():
    truth = element(trimesh.creation.box((2.0, 2.0, 2.0)))
    seen = trimesh.creation.box((2.0, 2.0, 0.8))
    seen.apply_translation((0, 0, 0.6))  # z from 0.2 to 1: a flat ground at z = 0.2
    ground = _sloped_ground()
    flat = ElementMesh(ground.vertices * [1, 1, 0] + [0, 0, 0.2], ground.faces, "ground")
    metrics = evaluate_mesh(element(seen), None, truth, terrain=flat)
    assert metrics.volume_error == pytest.approx(3.2 / 8.0 - 1)
    assert metrics.true_volume_above_ground == pytest.approx(3.2)
    assert metrics.volume_error_above_ground == pytest.approx(0.0, abs=1e-9)


def test_a_segmented_instance_is_compared_with_the_true_element_at_its_place():
    import trimesh

    from bridgetwin.core.types import ElementMesh
    from bridgetwin.evaluate.mesh import nearest_truth

    def box(x: float, number: int) -> ElementMesh:
        solid = trimesh.creation.box((0.8, 0.8, 0.3))
        solid.apply_translation((x, 0.0, 0.0))
        return ElementMesh(np.asarray(solid.vertices), np.asarray(solid.faces), "bearing", number)

    truths = {"bearing_1": box(0.0, 1), "bearing_2": box(40.0, 2)}
    # segment numbered the bearing at x = 40 first
    assert nearest_truth(truths, "bearing", np.array([39.9, 0.1, 0.0]), "bearing_1") == "bearing_2"
    assert nearest_truth(truths, "bearing", None, "bearing_1") == "bearing_1"
    assert nearest_truth(truths, "pier", np.zeros(3), "pier_1") is None
