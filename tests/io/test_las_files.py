import json

import laspy
import numpy as np
import pytest
from io_samples import CLASSES, assert_same_attributes, make_cloud

from bridgetwin.core.errors import InputFileError, ParameterError
from bridgetwin.core.types import PointCloud
from bridgetwin.io import (
    CloudIOConfig,
    LasChunkWriter,
    iter_las_chunks,
    las_info,
    read_cloud,
    write_cloud,
    write_las,
)


@pytest.mark.parametrize(
    ("suffix", "version", "point_format"),
    [(".las", "1.4", 7), (".laz", "1.4", 7), (".las", "1.2", 3), (".laz", "1.2", 3)],
)
def test_a_round_trip_keeps_points_to_a_millimetre_and_every_attribute(
    tmp_path, cloud, suffix, version, point_format
):
    path = write_las(cloud, tmp_path / f"cloud{suffix}", version=version)
    read = read_cloud(path)
    assert_same_attributes(read, cloud, xyz_tol=0.0005 + 1e-9)
    np.testing.assert_allclose(read.normals, cloud.normals, atol=1e-6)
    assert read.crs == "EPSG:2056"
    np.testing.assert_array_equal(read.origin, cloud.origin)
    info = las_info(path)
    assert (info.version, info.point_format, info.compressed) == (version, point_format, suffix == ".laz")


def test_a_cloud_without_colour_is_written_as_point_format_6(tmp_path, rng):
    cloud = PointCloud(rng.uniform(0, 10, (100, 3)), label=rng.integers(0, 3, 100))
    path = write_cloud(cloud, tmp_path / "plain.las")
    assert las_info(path).point_format == 6
    read = read_cloud(path)
    assert read.attributes() == ["label"]
    np.testing.assert_array_equal(read.label, cloud.label)


def test_other_tools_see_the_class_table_in_a_json_vlr_and_the_crs_in_a_standard_vlr(tmp_path, cloud):
    path = write_cloud(cloud, tmp_path / "cloud.laz")
    header = laspy.read(path).header
    vlr = next(v for v in header.vlrs if v.user_id == "bridgetwin" and v.record_id == 1)
    payload = json.loads(bytes(vlr.record_data))
    assert payload["classes"] == {str(k): v for k, v in CLASSES.items()}
    assert header.parse_crs().to_epsg() == 2056


def test_class_labels_above_31_are_refused_for_las_1_2(tmp_path, rng):
    cloud = PointCloud(rng.uniform(0, 1, (10, 3)), label=np.full(10, 40), classes={40: "arch"})
    with pytest.raises(ParameterError, match="1.2"):
        write_las(cloud, tmp_path / "old.las", version="1.2")
    assert list(tmp_path.iterdir()) == []
    read = read_cloud(write_las(cloud, tmp_path / "new.las", version="1.4"))
    assert read.label.tolist() == [40] * 10 and read.classes == {40: "arch"}


def test_an_unknown_las_version_is_a_parameter_error(tmp_path, cloud):
    with pytest.raises(ParameterError, match="version"):
        write_las(cloud, tmp_path / "x.las", version="1.3")


def test_las_info_reads_count_bounds_and_classes_from_the_header(tmp_path, cloud):
    path = write_cloud(cloud, tmp_path / "cloud.laz")
    info = las_info(path)
    assert info.count == len(cloud)
    np.testing.assert_allclose(info.bounds, [cloud.xyz.min(0), cloud.xyz.max(0)], atol=0.001)
    assert info.classes == CLASSES and info.crs == "EPSG:2056"
    assert set(info.attributes) == {"intensity", "rgb", "normals", "label", "instance"}


@pytest.mark.parametrize("suffix", [".las", ".laz"])
def test_chunks_concatenated_equal_the_whole_file(tmp_path, cloud, suffix):
    path = write_cloud(cloud, tmp_path / f"cloud{suffix}")
    chunks = list(iter_las_chunks(path, chunk_size=700))
    assert [len(c) for c in chunks] == [700, 700, 600]
    assert all(c.classes == CLASSES and c.crs == "EPSG:2056" for c in chunks)
    whole = read_cloud(path)
    joined = PointCloud.concatenate(chunks)
    assert_same_attributes(joined, whole, xyz_tol=0.0)
    np.testing.assert_array_equal(joined.normals, whole.normals)


@pytest.mark.parametrize("origin_set", [True, False])
def test_the_chunk_writer_output_equals_write_cloud_output(tmp_path, rng, origin_set):
    cloud = make_cloud(rng, 3000)
    if not origin_set:
        cloud = PointCloud(cloud.xyz, label=cloud.label, instance=cloud.instance, classes=CLASSES)
    write_cloud(cloud, tmp_path / "whole.laz")
    with LasChunkWriter(tmp_path / "chunks.laz", cloud.classes, cloud.origin, cloud.crs) as writer:
        for start in range(0, len(cloud), 1000):
            writer.write(cloud.subset(np.arange(start, start + 1000)))
    whole, chunked = read_cloud(tmp_path / "whole.laz"), read_cloud(tmp_path / "chunks.laz")
    assert chunked.attributes() == whole.attributes() == cloud.attributes()
    assert np.abs(chunked.xyz - whole.xyz).max() < 1e-6
    for name in cloud.attributes():
        np.testing.assert_array_equal(getattr(chunked, name), getattr(whole, name))
    assert las_info(tmp_path / "chunks.laz").count == 3000
    np.testing.assert_allclose(las_info(tmp_path / "chunks.laz").bounds, las_info(tmp_path / "whole.laz").bounds)


def test_the_chunk_writer_leaves_nothing_when_the_block_fails(tmp_path, cloud):
    with pytest.raises(RuntimeError):
        with LasChunkWriter(tmp_path / "out.laz", cloud.classes, cloud.origin) as writer:
            writer.write(cloud)
            raise RuntimeError("stopped")
    assert list(tmp_path.iterdir()) == []


def test_the_chunk_writer_refuses_a_chunk_missing_a_declared_attribute(tmp_path, cloud):
    bare = PointCloud(cloud.xyz[:10])
    with pytest.raises(ParameterError, match="lacks"):
        with LasChunkWriter(tmp_path / "out.las", CLASSES, cloud.origin, extra=("label",)) as writer:
            writer.write(bare)
    assert list(tmp_path.iterdir()) == []


def test_the_chunk_writer_with_no_chunks_writes_an_empty_file(tmp_path):
    with LasChunkWriter(tmp_path / "empty.laz", CLASSES) as writer:
        assert writer.count == 0
    assert las_info(tmp_path / "empty.laz").count == 0
    assert list(iter_las_chunks(tmp_path / "empty.laz")) == []


def test_a_file_with_zero_points_reads_as_an_empty_cloud(tmp_path):
    path = write_cloud(PointCloud(np.zeros((0, 3))), tmp_path / "empty.laz")
    cloud = read_cloud(path)
    assert len(cloud) == 0
    with pytest.raises(Exception, match="empty"):
        cloud.require_points("segmentation")


def test_a_las_file_from_another_tool_gets_asprs_class_names(tmp_path, rng):
    header = laspy.LasHeader(point_format=3, version="1.2")
    las = laspy.LasData(header)
    las.x, las.y, las.z = rng.uniform(0, 10, (3, 50))
    las.classification = np.full(50, 2)
    las.write(tmp_path / "foreign.las")
    cloud = read_cloud(tmp_path / "foreign.las")
    assert cloud.classes[2] == "ground" and cloud.label.tolist() == [2] * 50
    assert cloud.attributes() == ["intensity", "rgb", "label"]
    assert list(las_info(tmp_path / "foreign.las").attributes) == cloud.attributes()
    chunks = list(iter_las_chunks(tmp_path / "foreign.las", chunk_size=20))
    assert all(chunk.attributes() == cloud.attributes() for chunk in chunks)


@pytest.mark.parametrize("suffix", [".las", ".laz"])
@pytest.mark.parametrize("damage", ["cut in half", "header only", "overwritten"])
def test_a_truncated_or_corrupt_file_is_an_input_file_error(tmp_path, cloud, suffix, damage):
    path = write_cloud(cloud, tmp_path / f"cloud{suffix}")
    data = bytearray(path.read_bytes())
    if damage == "cut in half":
        data = data[: len(data) // 2]
    elif damage == "header only":
        data = data[:100]
    else:
        data[:4] = b"XXXX"
    path.write_bytes(bytes(data))
    with pytest.raises(InputFileError, match=path.name):
        read_cloud(path)
    with pytest.raises(InputFileError, match=path.name):
        list(iter_las_chunks(path, chunk_size=500))


def test_a_chunk_size_of_zero_is_a_parameter_error(tmp_path, cloud):
    path = write_cloud(cloud, tmp_path / "cloud.las")
    with pytest.raises(ParameterError, match="chunk_size"):
        list(iter_las_chunks(path, chunk_size=0))


def test_the_scale_comes_from_the_config(tmp_path, cloud):
    path = write_las(cloud, tmp_path / "coarse.las", config=CloudIOConfig(las_scale=0.01))
    assert np.abs(read_cloud(path).xyz - cloud.xyz).max() <= 0.005 + 1e-9
    assert np.abs(read_cloud(path).xyz - cloud.xyz).max() > 0.001
