"""Fixtures of the segment tests: a small seeded synthetic bridge and its templates."""

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))

from synthetic import design_templates, make_bridge  # noqa: E402


@pytest.fixture(scope="module")
def straight_bridge():
    import numpy as np

    return make_bridge(np.random.default_rng(7), length=60.0, piers=(20.0, 40.0))


@pytest.fixture(scope="module")
def templates():
    return design_templates()
