import numpy as np
import pytest
from prepare_scenes import plant_strays, small_bridge

from bridgetwin.core.errors import EmptyCloudError, ParameterError
from bridgetwin.core.types import PointCloud
from bridgetwin.io import read_cloud, write_cloud
from bridgetwin.prepare import PrepareConfig, prepare_cloud, prepare_file, should_stream


def millimetre_rows(cloud: PointCloud) -> np.ndarray:
    """Rows of mm coordinates and every attribute, sorted: a cloud as a set of points."""
    columns = [np.round(cloud.xyz * 1000).astype(np.int64)]
    columns += [np.asarray(getattr(cloud, name)).reshape(len(cloud), -1).astype(np.int64)
                for name in ("intensity", "rgb", "label", "instance")]
    rows = np.hstack(columns)
    return rows[np.lexsort(rows.T[::-1])]


@pytest.fixture
def scan_file(rng, tmp_path):
    cloud = PointCloud.concatenate(
        [small_bridge(rng, density=450), small_bridge(rng, density=300, offset=(12.0, 1.0, 0.5))]
    )
    path = tmp_path / "scan.laz"
    write_cloud(plant_strays(rng, cloud), path)
    return path


def test_streaming_gives_exactly_the_in_memory_points(scan_file, tmp_path):
    config = PrepareConfig(spacing=0.05, chunk_size=12000, tile_points=5000)
    steps = []
    report = prepare_file(
        scan_file, tmp_path / "streamed.laz", config, stream=True,
        progress=lambda step, done, total: steps.append((step, done, total)),
    )
    expected, expected_report = prepare_cloud(read_cloud(scan_file), config)
    streamed = read_cloud(tmp_path / "streamed.laz")
    assert report.streamed and report.tiles >= 6
    assert report.points_in > 3 * config.chunk_size
    assert sum(1 for step, _, _ in steps if step == "read") > 3
    assert np.array_equal(millimetre_rows(streamed), millimetre_rows(expected))
    assert report.points_out == expected_report.points_out == len(streamed)
    assert report.statistical_outliers == expected_report.statistical_outliers
    assert report.radius_outliers == expected_report.radius_outliers
    assert report.sor_threshold == pytest.approx(expected_report.sor_threshold, rel=1e-12)
    assert not list(tmp_path.glob(".bridgetwin-tiles-*"))


def test_streaming_with_a_crop_gives_the_in_memory_points(scan_file, tmp_path):
    config = PrepareConfig(
        crop_polygon=((-4, -2), (14, -2), (14, 3), (-4, 3)), crop_box=(-10, -10, 0.5, 30, 30, 10),
        chunk_size=15000, tile_points=5000,
    )
    prepare_file(scan_file, tmp_path / "streamed.laz", config, stream=True)
    expected, _ = prepare_cloud(read_cloud(scan_file), config)
    assert np.array_equal(millimetre_rows(read_cloud(tmp_path / "streamed.laz")), millimetre_rows(expected))


def test_in_memory_file_preparation_writes_the_prepared_cloud(scan_file, tmp_path):
    report = prepare_file(scan_file, tmp_path / "out.ply", PrepareConfig(), stream=False)
    expected, _ = prepare_cloud(read_cloud(scan_file), PrepareConfig())
    assert not report.streamed and report.out_path == tmp_path / "out.ply"
    assert len(read_cloud(tmp_path / "out.ply")) == len(expected)


def test_a_streamed_crop_that_removes_every_point_leaves_no_file(scan_file, tmp_path):
    config = PrepareConfig(crop_box=(500, 500, 0, 501, 501, 1), chunk_size=20000)
    with pytest.raises(EmptyCloudError, match="crop box"):
        prepare_file(scan_file, tmp_path / "out.laz", config, stream=True)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["scan.laz"]


def test_streaming_needs_las_or_laz_files(scan_file, tmp_path):
    with pytest.raises(ParameterError, match="out.ply"):
        prepare_file(scan_file, tmp_path / "out.ply", PrepareConfig(), stream=True)


def test_streaming_is_chosen_when_the_file_would_not_fit_in_memory(scan_file, tmp_path):
    assert not should_stream(scan_file, PrepareConfig())
    assert should_stream(scan_file, PrepareConfig(memory_bytes_per_point=10**15))
    write_cloud(read_cloud(scan_file), tmp_path / "scan.ply")
    assert not should_stream(tmp_path / "scan.ply", PrepareConfig(memory_bytes_per_point=10**15))
