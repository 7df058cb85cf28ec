"""Fixtures of the prepare tests."""

import pytest
from prepare_scenes import plant_strays, small_bridge

from bridgetwin.core.types import PointCloud


@pytest.fixture
def bridge_cloud(rng) -> PointCloud:
    return small_bridge(rng)


@pytest.fixture
def dirty_bridge(rng) -> PointCloud:
    return plant_strays(rng, small_bridge(rng))
