import numpy as np
import pytest
import trimesh

from bridgetwin.axis.frame import axis_frame
from bridgetwin.core.errors import MeshError, ParameterError
from bridgetwin.core.types import Alignment
from bridgetwin.mesh.frames import axis_element_frame, pca_frame
from bridgetwin.mesh.geometry import is_watertight, mesh_volume
from bridgetwin.mesh.config import MeshConfig, PartitionConfig
from bridgetwin.mesh.partition import choose_partition, partition_mesh
from bridgetwin.mesh.robust import denoise_to_planes, estimate_spacing

from mesh_shapes import l_shape, scan_points


def test_a_noisy_box_gives_a_watertight_mesh_within_three_percent_of_its_volume(noisy_box):
    box, points = noisy_box
    mesh, params = partition_mesh(points, pca_frame(points), "pier", 1)
    assert is_watertight(mesh)
    assert mesh_volume(mesh) == pytest.approx(box.volume, rel=0.03)
    assert params.source == "auto" and params.hulls > 1


def test_the_partition_parameters_are_recorded_and_can_be_overridden(noisy_box):
    _, points = noisy_box
    given = MeshConfig(partition=PartitionConfig(cells=(3, 1, 1), overlap=0.1))
    mesh, params = partition_mesh(points, pca_frame(points), "pier", 1, given)
    assert params.cells == (3, 1, 1) and params.overlap == 0.1 and params.source == "given"
    assert params.to_dict()["spacing"] > 0


def test_an_l_shaped_element_is_not_filled_in(rng):
    solid = l_shape()
    points = scan_points(solid, 30000, 0.003, rng)
    mesh, _ = partition_mesh(points, pca_frame(points), "abutment", 1)
    volume = mesh_volume(mesh)
    assert is_watertight(mesh)
    assert volume < 0.8 * solid.convex_hull.volume
    assert volume == pytest.approx(solid.volume, rel=0.15)


def test_stray_points_do_not_inflate_the_volume(noisy_box, rng):
    box, points = noisy_box
    stray = rng.uniform(-3.0, 3.0, (200, 3))
    mesh, params = partition_mesh(np.vstack([points, stray]), pca_frame(points), "pier", 1)
    assert mesh_volume(mesh) == pytest.approx(box.volume, rel=0.04)
    assert params.stray + params.dropped >= 150  # off the surface, or isolated specks


def test_a_curved_element_stays_curved(rng):
    radius, length = 25.0, 20.0
    angle = np.linspace(0.0, length / radius, 60)
    axis = axis_frame(Alignment(np.column_stack([radius * np.sin(angle), radius * (1 - np.cos(angle)), np.zeros(60)])))
    # a 0.6 m x 0.4 m beam swept along the arc, sampled on its surface
    s = rng.uniform(0, length, 40000)
    side = rng.integers(0, 4, len(s))
    u = rng.uniform(-1, 1, len(s))
    t = np.select([side == 0, side == 1, side == 2], [np.full_like(u, -0.3), np.full_like(u, 0.3), 0.3 * u], 0.3 * u)
    h = np.select([side == 0, side == 1, side == 2], [0.2 * u, 0.2 * u, np.full_like(u, 0.2)], np.full_like(u, -0.2))
    points = axis.from_sth(np.column_stack([s, t, h])) + rng.normal(0, 0.003, (len(s), 3))
    mesh, params = partition_mesh(points, axis_element_frame(points, axis), "drain_pipe", 1)
    true_volume = 0.6 * 0.4 * length
    assert is_watertight(mesh)
    assert mesh_volume(mesh) == pytest.approx(true_volume, rel=0.05)
    # the chord between the two ends passes 2 m inside the arc, where the mesh must not be
    chord_middle = 0.5 * (axis.from_sth([[0.0, 0, 0]]) + axis.from_sth([[length, 0, 0]]))
    assert not mesh.to_trimesh().contains(chord_middle)[0]
    assert params.cells[0] > 5


def test_a_missing_face_still_gives_a_closed_mesh_of_the_full_volume(rng):
    box = trimesh.creation.box((4.0, 1.0, 2.0))
    points = scan_points(box, 20000, 0.003, rng, keep=lambda n, p: n[:, 2] > -0.5)  # no bottom
    mesh, _ = partition_mesh(points, pca_frame(points), "pier", 1)
    assert is_watertight(mesh)
    assert mesh_volume(mesh) == pytest.approx(box.volume, rel=0.05)


def test_denoising_pulls_noisy_points_onto_their_faces(rng):
    box = trimesh.creation.box((2.0, 2.0, 2.0))
    points = scan_points(box, 20000, 0.005, rng)
    before = np.abs(np.abs(points).max(axis=1) - 1.0).mean()
    after = np.abs(np.abs(denoise_to_planes(points)).max(axis=1) - 1.0).mean()
    assert after < 0.5 * before


def test_three_points_or_a_plane_raise_a_mesh_error(rng):
    with pytest.raises(MeshError, match="only 3 point"):
        partition_mesh(rng.random((3, 3)), pca_frame(rng.random((3, 3))), "bearing", 1)
    flat = np.column_stack([rng.random((100, 2)), np.zeros(100)])
    with pytest.raises(MeshError, match="plane"):
        partition_mesh(flat, pca_frame(flat), "bearing", 2)
    nan = rng.random((50, 3))
    nan[3, 1] = np.nan
    with pytest.raises(MeshError, match="NaN"):
        partition_mesh(nan, pca_frame(rng.random((50, 3))), "bearing", 3)


def test_cells_that_are_not_integers_above_zero_are_refused_naming_the_option():
    with pytest.raises(ParameterError, match="partition.cells"):
        MeshConfig(partition=PartitionConfig(cells=(0, 1, 1)))


def test_a_gap_along_the_element_is_bridged_by_the_cells_beside_it(rng):
    radius, length = 25.0, 20.0
    angle = np.linspace(0.0, length / radius, 60)
    axis = axis_frame(Alignment(np.column_stack([radius * np.sin(angle), radius * (1 - np.cos(angle)), np.zeros(60)])))
    s = rng.uniform(0, length, 40000)
    s = s[(s < 9.0) | (s > 11.0)]  # 2 m of the element hidden behind something
    side = rng.integers(0, 4, len(s))
    u = rng.uniform(-1, 1, len(s))
    t = np.select([side == 0, side == 1, side == 2], [np.full_like(u, -0.3), np.full_like(u, 0.3), 0.3 * u], 0.3 * u)
    h = np.select([side == 0, side == 1, side == 2], [0.2 * u, 0.2 * u, np.full_like(u, 0.2)], np.full_like(u, -0.2))
    points = axis.from_sth(np.column_stack([s, t, h]))
    mesh, params = partition_mesh(points, axis_element_frame(points, axis), "drain_pipe", 1)
    assert params.largest_gap == pytest.approx(2.0, abs=0.05) and params.completeness < 1.0
    assert is_watertight(mesh) and len(mesh.to_trimesh().split(only_watertight=False)) == 1
    assert mesh_volume(mesh) == pytest.approx(0.6 * 0.4 * length, rel=0.05)


def test_a_pier_cap_on_a_round_shaft_is_followed_without_a_cone(rng):
    from bridgetwin.evaluate.mesh import point_mesh_distance

    shaft = trimesh.creation.cylinder(radius=1.0, height=8.0, sections=48)
    cap = trimesh.creation.box((4.0, 4.0, 1.0), trimesh.transformations.translation_matrix((0, 0, 4.5)))
    pier = trimesh.boolean.union([shaft, cap], engine="manifold")
    points = scan_points(pier, 40000, 0.003, rng)
    mesh, _ = partition_mesh(points, pca_frame(points), "pier", 1)
    assert is_watertight(mesh)
    assert mesh_volume(mesh) == pytest.approx(pier.volume, rel=0.05)
    assert point_mesh_distance(points[::10], mesh.vertices, mesh.faces).mean() < 0.015


def test_a_sparsely_seen_far_face_of_a_small_element_is_not_taken_for_stray_points(rng):
    # a bearing (0.8 m x 0.8 m x 0.25 m) seen on its sides: 60 points on the near face,
    # 20 on a side face and a group of 3 on the far face, 0.8 m from the rest
    near = np.column_stack([rng.uniform(-0.4, 0.4, 60), np.full(60, -0.4), rng.uniform(0, 0.25, 60)])
    side = np.column_stack([np.full(20, 0.4), rng.uniform(-0.4, 0.4, 20), rng.uniform(0, 0.25, 20)])
    far = np.column_stack([[0.0, 0.04, 0.02], np.full(3, 0.4), [0.10, 0.12, 0.16]])
    points = np.vstack([near, side, far]) + rng.normal(0, 0.002, (83, 3))
    mesh, params = partition_mesh(points, pca_frame(points), "bearing", 1)
    distance = trimesh.proximity.ProximityQuery(mesh.to_trimesh()).signed_distance(far)
    assert params.stray <= 1
    assert np.all(np.abs(distance) < 0.01)  # the mesh reaches the far face


def test_a_small_element_keeps_its_points_where_they_were_scanned(rng):
    # too few points for local planes: they are not pulled across the element's faces
    box = trimesh.creation.box((0.8, 0.8, 0.25))
    points = scan_points(box, 120, 0.002, rng)
    mesh, _ = partition_mesh(points, pca_frame(points), "bearing", 1)
    distance = np.abs(trimesh.proximity.ProximityQuery(mesh.to_trimesh()).signed_distance(points))
    assert distance.mean() < 0.004


def test_an_element_seen_by_a_handful_of_points_still_gets_a_closed_hull(rng):
    # seven points on three side faces of a 0.8 m x 0.8 m x 0.25 m bearing
    points = np.array([[-0.4, -0.3, 0.05], [-0.4, 0.2, 0.20], [-0.1, -0.4, 0.10], [0.3, -0.4, 0.22],
                       [0.4, -0.2, 0.03], [0.4, 0.3, 0.15], [0.0, -0.4, 0.24]])
    points = points + rng.normal(0, 0.002, points.shape)
    mesh, params = partition_mesh(points, pca_frame(points), "bearing", 1)
    assert is_watertight(mesh) and params.hulls == 1
    assert mesh_volume(mesh) == pytest.approx(trimesh.convex.convex_hull(points).volume, rel=0.01)


def test_an_element_seen_by_few_points_is_cut_into_few_cells(rng):
    # 70 points on the faces of a 10 m x 0.4 m x 0.4 m bar: a cell of a few points gives a
    # flat hull or none, and its points would be left off the mesh
    bar = trimesh.creation.box((10.0, 0.4, 0.4))
    points = scan_points(bar, 70, 0.002, rng)
    local = pca_frame(points).to_local(points)
    params = choose_partition(local, estimate_spacing(points), MeshConfig())
    assert np.prod(params.cells) <= 70 // MeshConfig().partition.points_per_cell
    assert np.prod(choose_partition(local, estimate_spacing(points), MeshConfig(partition=PartitionConfig(points_per_cell=1))).cells) > 2
    mesh, _ = partition_mesh(points, pca_frame(points), "bearing", 1)
    distance = np.abs(trimesh.proximity.ProximityQuery(mesh.to_trimesh()).signed_distance(points))
    assert distance.max() < 0.01


def test_a_handful_of_points_is_meshed_whole_without_a_stray_test(rng):
    # seven points on a bearing's faces, one of them far from the others
    points = np.array([[-0.4, -0.3, 0.05], [-0.4, -0.2, 0.20], [-0.35, -0.4, 0.10], [-0.3, -0.4, 0.22],
                       [-0.4, -0.35, 0.15], [-0.38, -0.4, 0.03], [0.4, 0.3, 0.15]])
    points = points + rng.normal(0, 0.002, points.shape)
    mesh, params = partition_mesh(points, pca_frame(points), "bearing", 1)
    distance = np.abs(trimesh.proximity.ProximityQuery(mesh.to_trimesh()).signed_distance(points))
    assert params.stray == 0 and distance.max() < 0.005
