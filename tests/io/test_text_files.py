import numpy as np
import pytest
from io_samples import assert_same_attributes, make_cloud

from bridgetwin.core.errors import InputFileError, InvalidCloudError
from bridgetwin.core.types import PointCloud
from bridgetwin.io import read_cloud, write_cloud


@pytest.mark.parametrize("suffix", [".xyz", ".pts", ".txt"])
@pytest.mark.parametrize("rgb8", [True, False])
def test_a_round_trip_keeps_points_to_the_written_precision_and_every_attribute(
    tmp_path, rng, suffix, rgb8
):
    cloud = make_cloud(rng, 500, rgb8=rgb8)
    read = read_cloud(write_cloud(cloud, tmp_path / f"cloud{suffix}"))
    assert_same_attributes(read, cloud, xyz_tol=0.00005 + 1e-9)
    np.testing.assert_allclose(read.normals, cloud.normals, atol=1e-6)


def test_a_pts_file_starts_with_its_point_count(tmp_path, cloud):
    path = write_cloud(cloud, tmp_path / "cloud.pts")
    assert path.read_text().splitlines()[0] == str(len(cloud))


def test_an_unlabeled_cloud_is_written_as_a_plain_leica_pts(tmp_path, rng):
    cloud = PointCloud(
        rng.uniform(0, 50, (200, 3)), intensity=rng.integers(0, 4096, 200), rgb=rng.integers(0, 256, (200, 3)) * 257
    )
    path = write_cloud(cloud, tmp_path / "plain.pts")
    lines = path.read_text().splitlines()
    assert lines[0] == "200" and len(lines) == 201 and len(lines[1].split()) == 7
    read = read_cloud(path)
    assert np.abs(read.xyz - cloud.xyz).max() <= 0.00005 + 1e-9
    np.testing.assert_array_equal(read.intensity, cloud.intensity)
    np.testing.assert_array_equal(read.rgb, cloud.rgb)


def test_a_leica_pts_with_seven_unnamed_columns_is_read(tmp_path):
    (tmp_path / "scan.pts").write_text("2\n1.5 2.5 3.5 -2048 255 0 0\n4 5 6 2047 0 0 255\n")
    cloud = read_cloud(tmp_path / "scan.pts")
    np.testing.assert_allclose(cloud.xyz, [[1.5, 2.5, 3.5], [4, 5, 6]])
    assert cloud.intensity.tolist() == [0, 65520]
    assert cloud.rgb.tolist() == [[65535, 0, 0], [0, 0, 65535]]


def test_a_comma_separated_file_with_a_named_header_is_read(tmp_path):
    (tmp_path / "cc.txt").write_text("//X,Y,Z,R,G,B\n1,2,3,10,20,30\n4,5,6,40,50,60\n")
    cloud = read_cloud(tmp_path / "cc.txt")
    np.testing.assert_allclose(cloud.xyz, [[1, 2, 3], [4, 5, 6]])
    assert cloud.rgb.tolist() == [[2570, 5140, 7710], [10280, 12850, 15420]]


def test_unnamed_columns_are_taken_by_their_number(tmp_path):
    (tmp_path / "a.xyz").write_text("1 2 3 0.5\n4 5 6 0.25\n")
    cloud = read_cloud(tmp_path / "a.xyz")
    assert cloud.attributes() == ["intensity"]
    assert cloud.intensity.tolist() == [32768, 16384]


def test_a_pts_count_that_does_not_match_the_lines_is_an_input_file_error(tmp_path):
    (tmp_path / "short.pts").write_text("5\n1 2 3\n4 5 6\n")
    with pytest.raises(InputFileError, match="announces 5 points but 2"):
        read_cloud(tmp_path / "short.pts")


def test_a_line_with_a_missing_value_is_an_input_file_error(tmp_path):
    (tmp_path / "ragged.xyz").write_text("1 2 3\n4 5\n")
    with pytest.raises(InputFileError, match="ragged.xyz"):
        read_cloud(tmp_path / "ragged.xyz")


def test_text_in_the_middle_of_the_numbers_is_an_input_file_error(tmp_path):
    (tmp_path / "junk.xyz").write_text("1 2 3\n4 five 6\n")
    with pytest.raises(InputFileError, match="junk.xyz"):
        read_cloud(tmp_path / "junk.xyz")


def test_nan_and_inf_coordinates_are_an_invalid_cloud_error_naming_the_file_and_count(tmp_path):
    (tmp_path / "nan.xyz").write_text("1 2 3\nnan 5 6\n7 inf 9\n1 1 1\n")
    with pytest.raises(InvalidCloudError, match=r"nan\.xyz: 2 point"):
        read_cloud(tmp_path / "nan.xyz")


def test_an_empty_text_file_reads_as_an_empty_cloud(tmp_path):
    (tmp_path / "empty.xyz").write_text("")
    assert len(read_cloud(tmp_path / "empty.xyz")) == 0
    path = write_cloud(PointCloud(np.zeros((0, 3))), tmp_path / "written.txt")
    assert len(read_cloud(path)) == 0


def test_column_names_in_a_comment_line_are_used(tmp_path):
    (tmp_path / "named.txt").write_text("# X Y Z Classification\n1 2 3 7\n4 5 6 2\n")
    cloud = read_cloud(tmp_path / "named.txt")
    assert cloud.attributes() == ["label"] and cloud.label.tolist() == [7, 2]
