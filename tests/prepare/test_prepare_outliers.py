import numpy as np
import pytest
from scipy.spatial.distance import cdist

from bridgetwin.core.errors import ParameterError
from bridgetwin.core.types import PointCloud
from bridgetwin.prepare import (
    PrepareConfig,
    mean_neighbour_distance,
    prepare_cloud,
    radius_outlier_mask,
    remove_radius_outliers,
    remove_statistical_outliers,
    statistical_outlier_mask,
    voxel_subsample,
)
from bridgetwin.prepare.outliers import MomentSum


def plane_with_strays(rng, n=4000, strays=40):
    plane = np.column_stack([rng.uniform(0, 4, n), rng.uniform(0, 4, n), rng.normal(0, 0.003, n)])
    far = np.column_stack([rng.uniform(0, 4, strays), rng.uniform(0, 4, strays), rng.uniform(0.5, 2, strays)])
    xyz = np.concatenate([plane, far])
    label = np.r_[np.ones(n, np.uint8), np.zeros(strays, np.uint8)]
    return PointCloud(xyz, label=label)


def test_mean_neighbour_distance_equals_a_brute_force_search(rng):
    xyz = rng.uniform(0, 1, (300, 3))
    distance = np.sort(cdist(xyz, xyz), axis=1)[:, 1:7]
    assert np.allclose(mean_neighbour_distance(xyz, 6), distance.mean(axis=1))
    capped = np.minimum(distance, 0.1).mean(axis=1)
    assert np.allclose(mean_neighbour_distance(xyz, 6, max_distance=0.1), capped)


def test_statistical_test_removes_planted_strays_and_keeps_the_plane(rng):
    cloud = plane_with_strays(rng)
    out = remove_statistical_outliers(cloud, k=8, std_ratio=2.0)
    assert (out.label == 0).sum() == 0
    assert (out.label == 1).sum() >= 0.99 * 4000


def test_statistical_test_cuts_at_mean_plus_ratio_times_std(rng):
    xyz = rng.uniform(0, 1, (500, 3))
    mean = np.sort(cdist(xyz, xyz), axis=1)[:, 1:5].mean(axis=1)
    expected = mean <= mean.mean() + 1.5 * mean.std()
    assert np.array_equal(statistical_outlier_mask(xyz, 4, 1.5, np.inf), expected)


def test_radius_test_counts_neighbours_like_a_brute_force_search(rng):
    xyz = rng.uniform(0, 1, (400, 3))
    counts = (cdist(xyz, xyz) <= 0.12).sum(axis=1) - 1
    for m in (1, 3, 5):
        assert np.array_equal(radius_outlier_mask(xyz, 0.12, m), counts >= m)


def test_radius_test_removes_planted_strays(rng):
    cloud = plane_with_strays(rng)
    out = remove_radius_outliers(cloud, radius=0.2, min_neighbours=3)
    assert (out.label == 0).sum() == 0
    assert len(out) == 4000


def test_moment_sums_of_parts_give_the_global_mean_and_std(rng):
    values = rng.gamma(2.0, 0.05, 10001)
    parts = np.array_split(values, 7)
    total = sum((MomentSum.of(p) for p in parts), MomentSum())
    assert total.count == len(values)
    assert total.mean == pytest.approx(values.mean(), rel=1e-12)
    assert total.std == pytest.approx(values.std(), rel=1e-12)


def test_prepare_removes_95_percent_of_strays_and_keeps_99_percent_of_the_surface(dirty_bridge):
    config = PrepareConfig(spacing=0.05)
    out, report = prepare_cloud(dirty_bridge, config)
    sub = voxel_subsample(dirty_bridge, config.spacing)
    strays_in, surface_in = int((sub.label == 0).sum()), int((sub.label > 0).sum())
    assert strays_in > 500
    assert 1 - (out.label == 0).sum() / strays_in >= 0.95
    assert (out.label > 0).sum() / surface_in >= 0.99
    assert report.points_out == len(out) and report.points_subsampled == len(sub)


@pytest.mark.parametrize(
    "options, name",
    [({"k": 0}, "k"), ({"std_ratio": 0.0}, "std_ratio")],
)
def test_bad_statistical_parameters_are_parameter_errors(options, name):
    with pytest.raises(ParameterError, match=name):
        statistical_outlier_mask(np.zeros((5, 3)), **options)
