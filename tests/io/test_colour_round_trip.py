"""Colour and intensity, the attributes people hand over with a scan, survive a write and
a read in every format, whatever their values."""

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from bridgetwin.core.types import PointCloud
from bridgetwin.io import read_cloud, write_cloud
from bridgetwin.io.ply import write_ply

SUFFIXES = [".las", ".laz", ".ply", ".xyz", ".txt", ".pts", ".e57"]


@st.composite
def coloured_clouds(draw):
    """1-40 points with intensity and/or RGB: 8-bit colours (x 257, as most scanners give
    them) or any 16-bit value, edge values included."""
    n = draw(st.integers(1, 40))
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    has_intensity, has_rgb = draw(st.sampled_from([(True, True), (True, False), (False, True)]))
    intensity = rgb = None
    if has_intensity:
        intensity = rng.integers(0, 65536, n)
        intensity[: draw(st.integers(0, n))] = draw(st.sampled_from([0, 1, 65535, 2047]))
    if has_rgb:
        depth = draw(st.sampled_from(["8-bit", "16-bit", "small 16-bit"]))
        if depth == "8-bit":
            rgb = rng.integers(0, 256, (n, 3)) * 257
        elif depth == "16-bit":
            rgb = rng.integers(0, 65536, (n, 3))
        else:  # 16-bit values that all look 8-bit (<= 255) but are not multiples of 257
            rgb = rng.integers(1, 256, (n, 3))
    xyz = rng.uniform([2_600_000, 1_200_000, 400], [2_600_100, 1_200_010, 420], (n, 3)).round(3)
    return PointCloud(xyz, intensity=intensity, rgb=rgb, crs="EPSG:2056")


def _same_colour(read: PointCloud, cloud: PointCloud) -> None:
    for name in ("intensity", "rgb"):
        expected = getattr(cloud, name)
        if expected is None:
            assert getattr(read, name) is None or name == "intensity", name  # LAS has intensity always
        else:
            np.testing.assert_array_equal(getattr(read, name), expected, err_msg=name)
    assert np.abs(read.xyz - cloud.xyz).max() <= 0.0011


@pytest.mark.parametrize("suffix", SUFFIXES)
@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(cloud=coloured_clouds())
def test_colour_and_intensity_survive_a_round_trip(tmp_path, suffix, cloud):
    first = read_cloud(write_cloud(cloud, tmp_path / f"a{suffix}"))
    _same_colour(first, cloud)
    again = read_cloud(write_cloud(first, tmp_path / f"b{suffix}"))
    _same_colour(again, cloud)


@pytest.mark.parametrize("rgb8", [True, False])
def test_an_ascii_ply_keeps_colour_and_intensity_too(tmp_path, rng, rgb8):
    rgb = rng.integers(0, 256, (50, 3)) * 257 if rgb8 else rng.integers(0, 65536, (50, 3))
    cloud = PointCloud(rng.uniform(0, 10, (50, 3)), intensity=rng.integers(0, 65536, 50), rgb=rgb)
    _same_colour(read_cloud(write_ply(cloud, tmp_path / "a.ply", binary=False)), cloud)


def test_a_cloud_that_goes_through_every_format_in_turn_keeps_its_colours(tmp_path, rng):
    n = 300
    cloud = PointCloud(
        rng.uniform(0, 50, (n, 3)), intensity=rng.integers(0, 65536, n), rgb=rng.integers(0, 65536, (n, 3)),
        label=rng.integers(0, 4, n), instance=rng.integers(0, 3, n),
    )
    current = cloud
    for step, suffix in enumerate(SUFFIXES + SUFFIXES[:1]):
        current = read_cloud(write_cloud(current, tmp_path / f"{step}{suffix}"))
        _same_colour(current, cloud)
