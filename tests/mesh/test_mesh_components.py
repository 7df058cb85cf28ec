import numpy as np
import pytest
import trimesh
from mesh_shapes import scan_points

from bridgetwin.mesh.config import MeshConfig
from bridgetwin.mesh.frames import pca_frame
from bridgetwin.mesh.geometry import is_watertight, mesh_volume
from bridgetwin.mesh.partition import partition_mesh, split_components
from bridgetwin.mesh.robust import point_components
from bridgetwin.mesh.objects import mesh_instance


def bearing_with_far_clusters(rng):
    """A 1.0 x 0.8 x 0.2 m bearing seen by 300 points, plus three clusters of a dozen
    points metres away (points of other elements given the bearing's label) and a speck."""
    box = trimesh.creation.box((1.0, 0.8, 0.2))
    own = scan_points(box, 300, 0.003, rng)
    far = [rng.normal(0.0, 0.05, (12, 3)) + c for c in [(6.0, 0.0, 0.0), (0.0, 9.0, 3.0), (-7.0, -5.0, 1.0)]]
    speck = np.array([[3.0, 3.0, 3.0], [3.01, 3.0, 3.0]])
    return box, own, np.vstack([own, *far, speck])


def test_points_closer_than_the_gap_are_one_component_and_far_ones_are_not(rng):
    a = rng.uniform(0, 1, (500, 3))
    b = rng.uniform(0, 1, (300, 3)) + (5.0, 0.0, 0.0)
    label = point_components(np.vstack([a, b]), 0.2)
    assert len(np.unique(label[:500])) == 1 and len(np.unique(label[500:])) == 1
    assert label[0] != label[500]


def test_a_bearing_with_far_off_clusters_stays_near_its_true_volume(rng):
    box, _, points = bearing_with_far_clusters(rng)
    whole = mesh_instance(points, "bearing", 1, "partition")
    assert whole.ok and is_watertight(whole.mesh)
    # one hull over all the clusters would hold hundreds of cubic metres
    assert mesh_volume(whole.mesh) == pytest.approx(box.volume, rel=0.1)
    assert whole.params["components"] == 4 and whole.params["dropped"] == 2


def test_a_good_instance_is_meshed_as_before(rng):
    box, own, _ = bearing_with_far_clusters(rng)
    parts, dropped, apart = split_components(own, 0.04, MeshConfig())
    assert len(parts) == 1 and len(parts[0]) == len(own) and dropped == 0 and not apart
    mesh, params = partition_mesh(own, pca_frame(own), "bearing", 1)
    assert params.components == 1 and params.dropped == 0
    assert mesh_volume(mesh) == pytest.approx(box.volume, rel=0.05)


def test_a_scan_gap_across_an_element_does_not_split_it(rng):
    # a 6 m beam with a 0.6 m stretch never scanned: one element, the gap bridged
    beam = trimesh.creation.box((6.0, 0.6, 0.4))
    points = scan_points(beam, 30000, 0.003, rng)
    points = points[np.abs(points[:, 0]) > 0.3]
    mesh, params = partition_mesh(points, pca_frame(points), "pier", 1)
    assert params.components == 1
    assert mesh_volume(mesh) == pytest.approx(beam.volume, rel=0.05)


def test_a_bearing_seen_on_two_opposite_sides_only_stays_one_element(rng):
    # the two long sides, 0.8 m apart (more than the cluster gap), nothing else seen
    box = trimesh.creation.box((1.0, 0.8, 0.2))
    points = scan_points(box, 1500, 0.003, rng, keep=lambda normal, p: np.abs(normal[:, 1]) > 0.9)
    points = points[::5]
    parts, dropped, apart = split_components(points, 0.04, MeshConfig())
    assert not apart and dropped == 0 and len(parts[0]) == len(points)
    result = mesh_instance(points, "bearing", 2, "partition")
    assert result.params["components"] == 1 and result.params["dropped"] == 0
    _, distance, _ = trimesh.proximity.closest_point(result.mesh.to_trimesh(), points)
    assert distance.mean() < 0.01  # both sides are on the mesh


def test_a_far_flat_patch_becomes_a_thin_plate_on_its_points(rng):
    box, own, _ = bearing_with_far_clusters(rng)
    patch = np.column_stack([rng.uniform(8.0, 8.5, 60), rng.uniform(0.0, 0.5, 60), np.full(60, 2.0)])
    result = mesh_instance(np.vstack([own, patch]), "bearing", 3, "partition")
    assert result.params["components"] == 2 and is_watertight(result.mesh)
    _, distance, _ = trimesh.proximity.closest_point(result.mesh.to_trimesh(), patch)
    assert distance.max() < 0.05
    assert mesh_volume(result.mesh) == pytest.approx(box.volume, rel=0.1)
