import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).parents[1] / "segment"))

from synthetic import make_bridge  # noqa: E402

from bridgetwin.axis import axis_frame
from bridgetwin.axis.estimate import check_axis_overlap, estimate_axis
from bridgetwin.core.errors import AxisError
from bridgetwin.core.types import Alignment, PointCloud


@pytest.mark.parametrize("radius, rms, worst", [(None, 0.01, 0.02), (150.0, 0.10, 0.30)])
def test_the_axis_of_a_straight_or_150_m_radius_deck_is_recovered(radius, rms, worst):
    cloud, truth = make_bridge(np.random.default_rng(3), length=80.0, radius=radius, step=0.5)
    estimate = estimate_axis(cloud)
    sth = axis_frame(truth).to_sth(estimate.points)
    offset = sth[:, 1]  # distance from the true centreline, metres
    assert np.sqrt(np.mean(offset**2)) < rms and np.abs(offset).max() < worst
    assert np.abs(sth[:, 2]).max() < 0.05  # height of the deck top
    assert sth[0, 0] < 3.0 and sth[-1, 0] > 77.0  # covers the deck


def test_a_cloud_without_a_deck_is_refused():
    rng = np.random.default_rng(1)
    ground = np.column_stack([rng.uniform(0, 100, 20000), rng.uniform(0, 40, 20000), rng.normal(0, 0.05, 20000)])
    with pytest.raises(AxisError, match="no deck"):
        estimate_axis(PointCloud(ground, source="ground.laz"))


def test_an_axis_away_from_the_cloud_is_refused():
    cloud, truth = make_bridge(np.random.default_rng(3), length=40.0, piers=(), step=1.0)
    far = Alignment(truth.points + [5000.0, 0.0, 0.0])
    with pytest.raises(AxisError, match="does not overlap"):
        check_axis_overlap(far, cloud.xyz, "axis.csv")
    check_axis_overlap(truth, cloud.xyz, "axis.csv")
