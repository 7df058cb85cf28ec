import numpy as np
import pytest
from io_samples import CLASSES, assert_same_attributes, make_cloud

from bridgetwin.core.errors import EmptyCloudError, InputFileError, ParameterError
from bridgetwin.core.types import PointCloud
from bridgetwin.io import read_cloud, write_cloud
from bridgetwin.io.e57 import E57Scan, rotation_matrix, write_e57_scans


def quaternion(axis, angle):
    axis = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    return np.concatenate([[np.cos(angle / 2)], np.sin(angle / 2) * axis])


@pytest.mark.parametrize("rgb8", [True, False])
def test_a_round_trip_keeps_every_attribute_and_the_class_names(tmp_path, rng, rgb8):
    cloud = make_cloud(rng, 1500, rgb8=rgb8)
    read = read_cloud(write_cloud(cloud, tmp_path / "scan.e57"))
    assert_same_attributes(read, cloud, xyz_tol=1e-9)
    assert read.crs == "EPSG:2056"
    np.testing.assert_array_equal(read.origin, cloud.origin)


def test_a_written_scan_has_an_identity_pose(tmp_path, cloud):
    import pye57

    path = write_cloud(cloud, tmp_path / "scan.e57")
    with pye57.E57(str(path)) as e57:
        header = e57.get_header(0)
        np.testing.assert_array_equal(header.rotation, [1, 0, 0, 0])
        np.testing.assert_array_equal(header.translation, [0, 0, 0])
        assert e57.scan_count == 1


def test_other_e57_readers_see_the_standard_fields(tmp_path, rng):
    import pye57

    cloud = make_cloud(rng, 300, rgb8=True)
    path = write_cloud(cloud, tmp_path / "scan.e57")
    with pye57.E57(str(path)) as e57:
        data = e57.read_scan(0, intensity=True, colors=True, ignore_missing_fields=True)
    np.testing.assert_allclose(data["cartesianX"], cloud.xyz[:, 0])
    np.testing.assert_array_equal(data["colorRed"], cloud.rgb[:, 0] // 257)
    np.testing.assert_array_equal(data["intensity"], cloud.intensity)


def test_scans_are_moved_by_their_poses_and_merged(tmp_path, rng):
    local = [rng.uniform(-20, 20, (800, 3)), rng.uniform(-5, 5, (300, 3)), rng.uniform(0, 1, (50, 3))]
    poses = [
        (quaternion([0, 0, 1], 0.7), np.array([2_600_100.0, 1_200_050.0, 410.0])),
        (quaternion([1, 2, 3], -1.1), np.array([2_600_000.0, 1_200_000.0, 400.0])),
        (np.array([1.0, 0, 0, 0]), np.zeros(3)),
    ]
    scans = [
        E57Scan(
            PointCloud(
                points,
                intensity=np.full(len(points), 100 * (i + 1)),
                label=np.full(len(points), i + 1),
                instance=np.arange(len(points)) % 4,
                classes=CLASSES,
            ),
            q,
            t,
            f"s{i}",
        )
        for i, (points, (q, t)) in enumerate(zip(local, poses))
    ]
    write_e57_scans(scans, tmp_path / "multi.e57")
    merged = read_cloud(tmp_path / "multi.e57")
    np.testing.assert_array_equal(merged.label, np.repeat([1, 2, 3], [800, 300, 50]))
    np.testing.assert_array_equal(merged.instance, np.concatenate([np.arange(len(p)) % 4 for p in local]))
    assert merged.classes == CLASSES
    expected = np.vstack(
        [np.einsum("ij,nj->ni", rotation_matrix(q), p) + t for p, (q, t) in zip(local, poses)]
    )
    assert len(merged) == 1150
    assert np.abs(merged.xyz - expected).max() < 1e-4
    np.testing.assert_array_equal(merged.intensity, np.repeat([100, 200, 300], [800, 300, 50]))


def test_the_rotation_matrix_turns_x_into_y_for_a_quarter_turn_about_z():
    np.testing.assert_allclose(rotation_matrix(quaternion([0, 0, 1], np.pi / 2)) @ [1, 0, 0], [0, 1, 0], atol=1e-12)


def test_a_scan_pose_must_be_a_unit_quaternion(rng):
    with pytest.raises(ParameterError, match="unit quaternion"):
        E57Scan(PointCloud(rng.uniform(0, 1, (5, 3))), rotation=[2.0, 0, 0, 0])


def test_an_empty_cloud_cannot_be_written_as_e57_and_leaves_nothing(tmp_path):
    with pytest.raises(EmptyCloudError):
        write_cloud(PointCloud(np.zeros((0, 3))), tmp_path / "empty.e57")
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("damage", ["cut in half", "overwritten"])
def test_a_truncated_or_corrupt_e57_is_an_input_file_error(tmp_path, rng, damage):
    cloud = PointCloud(rng.uniform(0, 10, (3000, 3)), intensity=rng.integers(0, 1000, 3000))
    path = write_cloud(cloud, tmp_path / "scan.e57")
    data = bytearray(path.read_bytes())
    if damage == "cut in half":
        data = data[: len(data) // 2]
    else:
        data[1100:1400] = bytes(300)
    path.write_bytes(bytes(data))
    with pytest.raises(InputFileError, match="scan.e57") as error:
        read_cloud(path)
    assert "\n" not in str(error.value)


def test_intensity_of_another_tool_is_stretched_from_its_limits_to_16_bit(tmp_path, rng):
    import pye57

    data = {
        "cartesianX": rng.uniform(0, 1, 50),
        "cartesianY": rng.uniform(0, 1, 50),
        "cartesianZ": rng.uniform(0, 1, 50),
        "intensity": np.linspace(0.25, 0.75, 50).astype(np.float32),
    }
    with pye57.E57(str(tmp_path / "other.e57"), mode="w") as e57:
        e57.write_scan_raw(data)  # intensity limits = data range 0.25 .. 0.75
    cloud = read_cloud(tmp_path / "other.e57")
    assert (cloud.intensity[0], cloud.intensity[-1]) == (0, 65535)
    assert np.all(np.diff(cloud.intensity.astype(int)) > 0)


def test_an_attribute_missing_from_one_scan_is_dropped_from_the_merge(tmp_path, rng):
    with_intensity = PointCloud(rng.uniform(0, 1, (20, 3)), intensity=np.arange(20))
    without = PointCloud(rng.uniform(0, 1, (10, 3)))
    write_e57_scans([E57Scan(with_intensity), E57Scan(without)], tmp_path / "mixed.e57")
    merged = read_cloud(tmp_path / "mixed.e57")
    assert len(merged) == 30 and merged.intensity is None
