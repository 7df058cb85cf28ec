import numpy as np
import pytest
import trimesh

from bridgetwin.core.errors import ParameterError
from bridgetwin.core.types import PointCloud
from bridgetwin.mesh.geometry import is_watertight, mesh_volume
from bridgetwin.mesh.partition import partition_mesh
from bridgetwin.mesh.frames import pca_frame
from bridgetwin.mesh.simplify import simplify_mesh
from bridgetwin.mesh.objects import instances, mesh_cloud


def labeled_cloud(rng, box_points):
    flat = np.column_stack([rng.random((200, 2)) + 10, np.full(200, 3.0)])
    three = rng.random((3, 3)) + 20
    xyz = np.vstack([box_points, flat, three])
    label = np.concatenate([np.full(len(box_points), 2), np.full(200, 3), np.full(3, 3)]).astype(np.uint8)
    instance = np.concatenate([np.full(len(box_points), 1), np.full(200, 1), np.full(3, 2)]).astype(np.int32)
    return PointCloud(xyz, label=label, instance=instance, source="test.laz")


def test_a_three_point_and_a_flat_instance_fail_alone_with_their_reason(rng, noisy_box):
    box, points = noisy_box
    results = mesh_cloud(labeled_cloud(rng, points), "partition")
    by_name = {r.name: r for r in results}
    assert set(by_name) == {"pier_1", "bearing_1", "bearing_2"}
    assert by_name["pier_1"].ok and mesh_volume(by_name["pier_1"].mesh) == pytest.approx(box.volume, rel=0.03)
    assert not by_name["bearing_1"].ok and "plane" in by_name["bearing_1"].error
    assert not by_name["bearing_2"].ok and "only 3 point" in by_name["bearing_2"].error


def test_ground_and_unlabeled_points_are_not_meshed(rng):
    xyz = rng.random((300, 3))
    cloud = PointCloud(xyz, label=np.repeat([0, 9, 2], 100).astype(np.uint8), instance=np.zeros(300, np.int32))
    assert [(n, i, len(m)) for n, i, m in instances(cloud)] == [("pier", 1, 100)]


def test_an_unknown_method_is_a_parameter_error(rng, noisy_box):
    with pytest.raises(ParameterError, match="unknown method"):
        mesh_cloud(labeled_cloud(rng, noisy_box[1]), "marching")


def test_simplified_meshes_stay_closed_and_within_tolerance(noisy_box):
    box, points = noisy_box
    mesh, _ = partition_mesh(points, pca_frame(points), "pier", 1)
    simple = simplify_mesh(mesh, 0.01)
    assert is_watertight(simple)
    assert len(simple.faces) <= len(mesh.faces)
    assert mesh_volume(simple) == pytest.approx(mesh_volume(mesh), rel=0.02)
    quadric = simplify_mesh(trimesh_mesh_of(box), 0.01, "quadric")
    assert is_watertight(quadric)


def trimesh_mesh_of(box: trimesh.Trimesh):
    from bridgetwin.core.types import ElementMesh

    fine = box.subdivide().subdivide()
    return ElementMesh(fine.vertices, fine.faces, "pier", 1)


def test_a_negative_or_nan_mesh_parameter_is_refused_by_name():
    from bridgetwin.core.errors import ParameterError
    from bridgetwin.mesh.config import AcrossConfig, BaselineConfig, MeshConfig, PartitionConfig

    with pytest.raises(ParameterError, match="across_side_band"):
        MeshConfig(across=AcrossConfig(across_side_band=-0.1))
    with pytest.raises(ParameterError, match="overlap_spacings"):
        MeshConfig(partition=PartitionConfig(overlap_spacings=float("nan")))
    with pytest.raises(ParameterError, match="bpa_radii_spacings"):
        MeshConfig(baseline=BaselineConfig(bpa_radii_spacings=(1.0, -2.0)))
