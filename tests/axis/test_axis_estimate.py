import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).parents[1] / "segment"))

from synthetic import make_bridge  # noqa: E402

from bridgetwin.axis import axis_frame
from bridgetwin.axis.estimate import AxisConfig, check_axis_overlap, estimate_axis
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


def _grid(x0, x1, y0, y1, z, step=0.2):
    x, y = np.meshgrid(np.arange(x0, x1, step), np.arange(y0, y1, step))
    return np.column_stack([x.ravel(), y.ravel(), np.full(x.size, z)])


def test_a_deck_seen_from_one_side_at_its_end_does_not_bend_the_axis_and_the_embankment_extends_it():
    """A 10 m wide deck 10 m above the valley from x = 0 to 60; over its last 10 m a scan
    shadow hides the right half. Left of x = 0 the road goes on at deck height on an
    embankment for 12 m: the abutment and its approach, where the deck is no longer clear
    of the terrain."""
    deck = _grid(0.0, 50.0, -5.0, 5.0, 10.0)
    shadowed = _grid(50.0, 60.0, 0.0, 5.0, 10.0)
    embankment = _grid(-12.0, 0.0, -5.0, 5.0, 10.0)
    valley = _grid(-30.0, 90.0, -20.0, 20.0, 0.0, step=0.5)
    valley = valley[~((valley[:, 0] < 0) & (valley[:, 0] > -12) & (np.abs(valley[:, 1]) < 5))]
    cloud = PointCloud(np.vstack([deck, shadowed, embankment, valley]))
    points = estimate_axis(cloud, AxisConfig(max_extension=25.0)).points
    assert np.abs(points[:, 1]).max() < 0.3  # the half-seen end does not pull it aside
    assert points[:, 0].min() < -9.0 and points[:, 0].min() > -14.0  # carried over the embankment
    assert points[:, 0].max() < 62.0  # and not beyond the deck's end into the valley


def _wall(x0, x1, y, z0, z1, step=0.1):
    x, z = np.meshgrid(np.arange(x0, x1, step), np.arange(z0, z1, step))
    return np.column_stack([x.ravel(), np.full(x.size, y), z.ravel()])


def test_the_axis_reaches_the_ends_of_wing_walls_beside_an_unscanned_fill():
    """A 10 m wide deck 4 m above the valley from x = 0 to 60. Behind each end two wing
    walls 6 m long stand at the deck edges, their tops at deck height, the fill between
    them unscanned; the valley floor rises towards them. The sections must hold the walls."""
    deck = _grid(0.0, 60.0, -5.0, 5.0, 4.0)
    walls = [_wall(x0, x0 + 6.0, y, 0.5, 4.0) for x0 in (-6.0, 60.0) for y in (-5.0, 5.0)]
    valley = _grid(-30.0, 90.0, -20.0, 20.0, 0.0, step=0.5)
    points = estimate_axis(PointCloud(np.vstack([deck, *walls, valley]))).points
    assert -8.5 < points[:, 0].min() <= -6.0 and 66.0 <= points[:, 0].max() < 68.5
    assert np.abs(points[:, 1]).max() < 0.3


def _slope(x0, x1, y0, y1, z_of, step=0.2):
    x, y = np.meshgrid(np.arange(x0, x1, step), np.arange(y0, y1, step))
    return np.column_stack([x.ravel(), y.ravel(), z_of(x.ravel(), y.ravel())])


def test_an_embankment_slope_beside_the_deck_end_does_not_pull_the_axis_aside():
    """A 10 m wide deck 8 m above the valley from x = 0 to 40. Beside its near end, on
    the left only, the embankment falls away at 1:1.5 from deck height: a smooth surface
    standing higher above the foot of its slope than the deck's clearance, and joined to
    the deck. It is no deck: the axis stays on the deck's centreline."""
    deck = _grid(0.0, 40.0, -5.0, 5.0, 8.0)
    embankment = _slope(-2.0, 10.0, 5.2, 17.2, lambda x, y: 8.0 - (y - 5.2) / 1.5)
    valley = _grid(-20.0, 60.0, -25.0, 25.0, 0.0, step=0.5)
    valley = valley[~((valley[:, 0] > -2.0) & (valley[:, 0] < 10.0) & (valley[:, 1] > 5.2) & (valley[:, 1] < 17.2))]
    points = estimate_axis(PointCloud(np.vstack([deck, embankment, valley])), AxisConfig(max_extension=0.0)).points
    assert np.abs(points[:, 1]).max() < 0.3
    assert points[:, 0].min() < 3.0 and points[:, 0].max() > 37.0


def test_where_the_pavement_went_unscanned_the_axis_keeps_the_road_level():
    """A 10 m wide deck 10 m above the valley from x = 0 to 80, on a 2 % grade, with
    parapets and a middle divider. Over x = 20 to 60 its pavement is missing: the slab
    beside it lies 0.4 m lower, the inside of a box 2.5 m lower. The surface a bin sees
    most of there is the slab, which covers less than half the deck: the axis goes on at
    the road's height, not 0.4 m under it."""
    deck = _grid(0.0, 80.0, -5.0, 5.0, 0.0)
    x, across = deck[:, 0], np.abs(deck[:, 1])
    missing = (x > 20.0) & (x < 60.0)
    deck[:, 2] = np.select(
        [across >= 4.5, across < 0.5, missing & (across < 2.5), missing],
        [11.0, 10.9, 7.5, 9.6], 10.0,
    ) + 0.02 * x
    valley = _grid(-20.0, 100.0, -25.0, 25.0, 0.0, step=0.5)
    points = estimate_axis(PointCloud(np.vstack([deck, valley])), AxisConfig(max_extension=0.0)).points
    on_deck = (points[:, 0] > 2.0) & (points[:, 0] < 78.0)
    road = 10.0 + 0.02 * points[on_deck, 0]
    assert np.abs(points[on_deck, 2] - road).max() < 0.05
    assert np.abs(points[:, 1]).max() < 0.3



def test_a_flat_fill_beside_the_deck_end_does_not_pull_the_axis_down():
    """A 10 m wide deck 8 m above the valley from x = 0 to 50, on a 5 % grade. Beside its
    last 4 m, on both sides and 10 m out, the fill's flat top lies 1.5 m below the road:
    as smooth and as clear of the valley as the deck, joined to it, and more of those bins'
    cells than the deck. The axis keeps to the road, to the top of its grade."""
    deck = _grid(0.0, 50.0, -5.0, 5.0, 8.0)
    fills = [_grid(46.0, 50.0, y0, y0 + 10.0, 6.5) for y0 in (-15.2, 5.2)]
    valley = _grid(-20.0, 70.0, -25.0, 25.0, 0.0, step=0.5)
    valley = valley[~((valley[:, 0] >= 46.0) & (valley[:, 0] < 50.0) & (np.abs(valley[:, 1]) < 15.2))]
    xyz = np.vstack([deck, *fills, valley])
    xyz[:, 2] += 0.05 * xyz[:, 0]
    points = estimate_axis(PointCloud(xyz), AxisConfig(max_extension=0.0)).points
    road = 8.0 + 0.05 * points[:, 0]
    assert points[:, 0].max() > 45.0
    assert np.abs(points[:, 2] - road).max() < 0.15  # 1.2 m low when the fill counted
    assert np.abs(points[:, 1]).max() < 0.3
