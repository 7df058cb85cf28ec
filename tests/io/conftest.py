"""Fixtures of the file format tests."""

import pytest
from io_samples import make_cloud

from bridgetwin.core.types import PointCloud


@pytest.fixture
def cloud(rng) -> PointCloud:
    return make_cloud(rng)
