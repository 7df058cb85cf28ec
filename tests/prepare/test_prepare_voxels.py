import numpy as np
import pytest

from bridgetwin.core.errors import ParameterError
from bridgetwin.core.types import PointCloud
from bridgetwin.prepare import voxel_subsample, voxel_subsample_index


def brute_force_winners(xyz: np.ndarray, spacing: float) -> dict[tuple, int]:
    """voxel -> index of the point nearest its centre (earlier point on ties)."""
    best: dict[tuple, tuple[float, int]] = {}
    for i, p in enumerate(xyz):
        key = tuple(np.floor(p / spacing).astype(int))
        centre = (np.asarray(key) + 0.5) * spacing
        d2 = float(((p - centre) ** 2).sum())
        if key not in best or d2 < best[key][0]:
            best[key] = (d2, i)
    return {key: i for key, (_, i) in best.items()}


def test_voxel_subsample_keeps_the_point_nearest_each_voxel_centre(rng):
    xyz = rng.uniform(-1.0, 1.0, (3000, 3))
    index = voxel_subsample_index(xyz, 0.25)
    assert sorted(index.tolist()) == sorted(brute_force_winners(xyz, 0.25).values())


def test_voxel_subsample_returns_only_original_points_at_most_one_per_voxel(bridge_cloud):
    spacing = 0.05
    out = voxel_subsample(bridge_cloud, spacing)
    index = voxel_subsample_index(bridge_cloud.xyz, spacing)
    assert len(np.unique(index)) == len(index) == len(out)
    assert np.array_equal(out.xyz, bridge_cloud.xyz[index])
    keys = np.floor(out.xyz / spacing).astype(np.int64)
    assert len(np.unique(keys, axis=0)) == len(out)
    occupied = np.unique(np.floor(bridge_cloud.xyz / spacing).astype(np.int64), axis=0)
    assert len(occupied) == len(out)


def test_labels_and_every_attribute_follow_the_kept_points(bridge_cloud):
    index = voxel_subsample_index(bridge_cloud.xyz, 0.1)
    out = voxel_subsample(bridge_cloud, 0.1)
    for name in ("intensity", "rgb", "label", "instance"):
        assert np.array_equal(getattr(out, name), getattr(bridge_cloud, name)[index])
    assert out.classes == bridge_cloud.classes


def test_a_voxel_keeps_the_same_point_whatever_other_points_are_loaded(rng):
    xyz = rng.uniform(0.0, 2.0, (5000, 3))
    full = set(map(tuple, xyz[voxel_subsample_index(xyz, 0.2)]))
    left = xyz[xyz[:, 0] < 1.0]  # 1.0 is a voxel boundary of the CRS-anchored grid
    part = set(map(tuple, left[voxel_subsample_index(left, 0.2)]))
    assert part == {p for p in full if p[0] < 1.0}


def test_ties_go_to_the_earlier_point():
    xyz = np.array([[0.2, 0.5, 0.5], [0.8, 0.5, 0.5], [0.2, 0.5, 0.5]])
    assert voxel_subsample_index(xyz, 1.0).tolist() == [0]


def test_far_apart_coordinates_still_subsample_correctly(rng):
    xyz = np.concatenate([rng.uniform(0, 1, (500, 3)), rng.uniform(0, 1, (500, 3)) + 1e7])
    index = voxel_subsample_index(xyz, 1e-4)  # index ranges too large for one int64 key
    assert sorted(index.tolist()) == sorted(brute_force_winners(xyz, 1e-4).values())


@pytest.mark.parametrize("spacing", [0.0, -0.05])
def test_a_spacing_not_above_zero_is_a_parameter_error_naming_spacing(spacing):
    with pytest.raises(ParameterError, match="spacing"):
        voxel_subsample(PointCloud(np.zeros((3, 3))), spacing)
