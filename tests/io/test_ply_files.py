import numpy as np
import pytest
from io_samples import assert_same_attributes, make_cloud

from bridgetwin.core.errors import InputFileError, InvalidCloudError
from bridgetwin.core.types import PointCloud
from bridgetwin.io import read_cloud, write_cloud
from bridgetwin.io.ply import write_ply


@pytest.mark.parametrize("binary", [True, False])
@pytest.mark.parametrize("rgb8", [True, False])
def test_a_round_trip_keeps_every_attribute_and_the_class_names(tmp_path, rng, binary, rgb8):
    cloud = make_cloud(rng, 800, rgb8=rgb8)
    read = read_cloud(write_ply(cloud, tmp_path / "cloud.ply", binary=binary))
    assert_same_attributes(read, cloud, xyz_tol=1e-9)
    np.testing.assert_allclose(read.normals, cloud.normals, atol=1e-6)
    assert read.crs == "EPSG:2056"
    np.testing.assert_array_equal(read.origin, cloud.origin)


def test_the_class_table_is_a_header_comment(tmp_path, cloud):
    path = write_cloud(cloud, tmp_path / "cloud.ply")
    head = path.read_bytes()[:2000]
    assert b'comment bridgetwin_classes {"0": "unlabeled", "1": "box_girder"' in head


def test_a_ply_from_another_tool_with_uchar_colour_and_faces_is_read(tmp_path):
    text = (
        "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
        "property float z\nproperty uchar red\nproperty uchar green\nproperty uchar blue\n"
        "property int scalar_classification\nelement face 1\nproperty list uchar int vertex_indices\n"
        "end_header\n0 0 0 255 0 0 2\n1 0 0 0 255 0 2\n0 1 0 0 0 255 9\n3 0 1 2\n"
    )
    (tmp_path / "other.ply").write_text(text)
    cloud = read_cloud(tmp_path / "other.ply")
    assert len(cloud) == 3
    assert cloud.rgb.tolist()[0] == [65535, 0, 0]
    assert cloud.label.tolist() == [2, 2, 9]


def test_a_big_endian_binary_ply_is_read(tmp_path, rng):
    xyz = rng.uniform(0, 5, (20, 3))
    header = b"ply\nformat binary_big_endian 1.0\nelement vertex 20\nproperty double x\nproperty double y\nproperty double z\nend_header\n"
    (tmp_path / "be.ply").write_bytes(header + xyz.astype(">f8").tobytes())
    np.testing.assert_array_equal(read_cloud(tmp_path / "be.ply").xyz, xyz)


@pytest.mark.parametrize("binary", [True, False])
def test_a_truncated_ply_is_an_input_file_error(tmp_path, cloud, binary):
    path = write_ply(cloud, tmp_path / "cloud.ply", binary=binary)
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])
    with pytest.raises(InputFileError, match="truncated"):
        read_cloud(path)


def test_a_ply_with_an_overwritten_header_is_an_input_file_error(tmp_path, cloud):
    path = write_cloud(cloud, tmp_path / "cloud.ply")
    data = bytearray(path.read_bytes())
    data[:3] = b"\x00\x01\x02"
    path.write_bytes(bytes(data))
    with pytest.raises(InputFileError, match="cloud.ply"):
        read_cloud(path)


def test_nan_coordinates_are_an_invalid_cloud_error_naming_the_file_and_count(tmp_path, rng):
    xyz = rng.uniform(0, 5, (10, 3))
    xyz[[2, 7], 1] = np.nan
    xyz[4, 0] = np.inf
    header = b"ply\nformat binary_little_endian 1.0\nelement vertex 10\nproperty double x\nproperty double y\nproperty double z\nend_header\n"
    (tmp_path / "nan.ply").write_bytes(header + xyz.astype("<f8").tobytes())
    with pytest.raises(InvalidCloudError, match=r"nan\.ply: 3 point"):
        read_cloud(tmp_path / "nan.ply")


def test_an_empty_ply_reads_as_an_empty_cloud(tmp_path):
    for binary in (True, False):
        path = write_ply(PointCloud(np.zeros((0, 3))), tmp_path / f"empty{binary}.ply", binary=binary)
        assert len(read_cloud(path)) == 0
