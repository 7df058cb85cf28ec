import numpy as np
import pytest
from io_samples import CLASSES

from bridgetwin.core.types import PointCloud
from bridgetwin.io import CloudIOConfig, write_cloud
from bridgetwin.io.info import cloud_info, cloud_spacing, sample_spacing, spacing_sample


def grid_cloud(step=0.05, side=200, origin=(2_600_000.0, 1_200_000.0, 400.0)):
    """A flat square grid of side x side points ``step`` metres apart, labeled in halves."""
    i, j = np.meshgrid(np.arange(side), np.arange(side), indexing="ij")
    xyz = np.column_stack([i.ravel() * step, j.ravel() * step, np.zeros(i.size)]) + origin
    label = np.where(i.ravel() < side // 2, 2, 3)
    instance = np.where(label == 2, 1 + (j.ravel() % 3), 1)
    return PointCloud(xyz, label=label, instance=instance, classes=CLASSES, origin=np.floor(origin))


@pytest.mark.parametrize("suffix", [".laz", ".ply", ".xyz"])
def test_info_counts_points_per_class_name_and_instances_per_class(tmp_path, suffix):
    cloud = grid_cloud()
    info = cloud_info(write_cloud(cloud, tmp_path / f"grid{suffix}"))
    assert info.count == 40_000
    assert info.label_counts == {"pier": 20_000, "bearing": 20_000}
    assert info.instance_counts == {"pier": 3, "bearing": 1}
    assert info.attributes == ("label", "instance")
    np.testing.assert_allclose(info.bounds, [cloud.xyz.min(0), cloud.xyz.max(0)], atol=0.001)


def test_the_spacing_of_a_grid_is_its_step(tmp_path):
    info = cloud_info(write_cloud(grid_cloud(step=0.05), tmp_path / "grid.laz"))
    assert info.spacing == pytest.approx(0.05, abs=0.001)


@pytest.mark.parametrize("order", ["as drawn", "sorted along x"])
@pytest.mark.parametrize("block", [3_000, 100_000])
def test_the_blocked_spacing_of_a_streamed_cloud_equals_the_one_of_one_tree(rng, order, block):
    xyz = np.column_stack([rng.uniform(0, 30, 30_000), rng.uniform(0, 30, 30_000), np.zeros(30_000)])
    xyz[:20] = rng.uniform(-200, 200, (20, 3))  # a few isolated points, metres from the rest
    if order == "sorted along x":  # chunks of a voxel-sorted file are compact slabs
        xyz = xyz[np.argsort(xyz[:, 0])]
    config = CloudIOConfig(spacing_sample=5_000)
    whole = cloud_spacing(xyz, config)
    picks = spacing_sample(len(xyz), config)
    blocks = ((start, xyz[start : start + block]) for start in range(0, len(xyz), block))
    assert sample_spacing(xyz[picks], picks, blocks) == whole
    assert 0.05 < whole < 0.2  # ~0.5 / sqrt(density) for uniform random points


def test_duplicate_points_give_a_spacing_of_zero(rng):
    xyz = np.repeat(rng.uniform(0, 1, (500, 3)), 2, axis=0)
    assert cloud_spacing(xyz) == 0.0
    picks = spacing_sample(len(xyz))
    assert sample_spacing(xyz[picks], picks, [(0, xyz[:300]), (300, xyz[300:])]) == 0.0


def test_a_streamed_las_summary_agrees_with_the_in_memory_one(tmp_path):
    path = write_cloud(grid_cloud(step=0.05), tmp_path / "grid.laz")
    config = CloudIOConfig(chunk_size=7_000, spacing_sample=10_000, info_memory_points=10_000)
    streamed = cloud_info(path, config)
    assert streamed.spacing == cloud_info(path, CloudIOConfig(spacing_sample=10_000)).spacing
    assert streamed.label_counts == {"pier": 20_000, "bearing": 20_000}
    assert streamed.instance_counts == {"pier": 3, "bearing": 1}
    assert streamed.spacing == pytest.approx(0.05, abs=1e-6)


def test_info_on_an_empty_file_reports_zero_points(tmp_path):
    for suffix in (".laz", ".ply", ".xyz"):
        info = cloud_info(write_cloud(PointCloud(np.zeros((0, 3))), tmp_path / f"empty{suffix}"))
        assert (info.count, info.bounds, info.spacing, info.label_counts) == (0, None, None, {})


def test_the_json_summary_names_the_las_version_and_point_format(tmp_path):
    summary = cloud_info(write_cloud(grid_cloud(side=20), tmp_path / "g.las")).to_json()
    assert (summary["las_version"], summary["point_format"], summary["compressed"]) == ("1.4", 6, False)
    assert summary["classes"]["2"] == "pier"
