import numpy as np
import pytest

from bridgetwin.core.errors import InputFileError, ParameterError
from bridgetwin.core.types import PointCloud
from bridgetwin.io import read_cloud, supported_extensions, write_cloud
from bridgetwin.io import text as text_module


def test_every_documented_extension_is_registered():
    assert supported_extensions() == (".e57", ".las", ".laz", ".ply", ".pts", ".txt", ".xyz")


def test_an_unknown_extension_names_the_file_and_the_supported_ones(tmp_path):
    (tmp_path / "scan.obj").write_text("v 0 0 0\n")
    with pytest.raises(InputFileError, match=r"scan\.obj.*\.las.*\.xyz"):
        read_cloud(tmp_path / "scan.obj")
    with pytest.raises(InputFileError, match="unknown point cloud extension"):
        write_cloud(PointCloud(np.zeros((1, 3))), tmp_path / "scan.obj")


def test_a_missing_file_is_an_input_file_error_naming_it(tmp_path):
    with pytest.raises(InputFileError, match=r"missing\.laz: point cloud file not found"):
        read_cloud(tmp_path / "missing.laz")


def test_extensions_are_matched_without_regard_to_case(tmp_path, rng):
    cloud = PointCloud(rng.uniform(0, 1, (10, 3)))
    path = write_cloud(cloud, tmp_path / "UPPER.XYZ")
    np.testing.assert_allclose(read_cloud(path).xyz, cloud.xyz, atol=1e-4)


@pytest.mark.parametrize("suffix", [".laz", ".ply", ".xyz", ".e57"])
def test_writing_into_a_folder_that_does_not_exist_creates_it(tmp_path, rng, suffix):
    cloud = PointCloud(rng.uniform(0, 1, (10, 3)))
    path = write_cloud(cloud, tmp_path / "a" / "b" / f"cloud{suffix}")
    assert path.is_file() and len(read_cloud(path)) == 10


def test_writing_onto_a_folder_is_a_parameter_error(tmp_path):
    (tmp_path / "out.laz").mkdir()
    with pytest.raises(ParameterError, match="is a folder"):
        write_cloud(PointCloud(np.zeros((1, 3))), tmp_path / "out.laz")


def test_a_failed_write_leaves_neither_the_file_nor_a_temporary_one(tmp_path, rng, monkeypatch):
    def broken(*args, **kwargs):
        raise OSError("disk full")

    monkeypatch.setattr(text_module, "format_rows", broken)
    with pytest.raises(OSError, match="disk full"):
        write_cloud(PointCloud(rng.uniform(0, 1, (10, 3))), tmp_path / "cloud.xyz")
    assert list(tmp_path.iterdir()) == []


def test_a_failed_write_keeps_the_previous_file(tmp_path, rng):
    first = PointCloud(rng.uniform(0, 1, (10, 3)), label=np.ones(10))
    path = write_cloud(first, tmp_path / "cloud.las")
    bad = PointCloud(rng.uniform(0, 1, (10, 3)), label=np.full(10, 99))
    from bridgetwin.io import write_las

    with pytest.raises(ParameterError):
        write_las(bad, path, version="1.2")
    np.testing.assert_allclose(read_cloud(path).xyz, first.xyz, atol=0.001)
    assert [p.name for p in tmp_path.iterdir()] == ["cloud.las"]


def test_a_written_file_gets_the_permissions_of_the_umask(tmp_path, rng):
    import os

    mask = os.umask(0o022)
    os.umask(mask)
    path = write_cloud(PointCloud(rng.uniform(0, 1, (5, 3))), tmp_path / "cloud.laz")
    assert path.stat().st_mode & 0o777 == 0o666 & ~mask
