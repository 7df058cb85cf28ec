import numpy as np
import pytest

from bridgetwin.axis import axis_frame
from bridgetwin.core import Alignment
from bridgetwin.core.errors import ParameterError


def curved_alignment(radius=300.0, angle=0.5, slope=0.02):
    a = np.linspace(0.0, angle, 60)
    return Alignment(
        np.column_stack([radius * np.sin(a), radius - radius * np.cos(a), 10 + slope * radius * a])
    )


def test_round_trip_on_a_curved_axis_is_exact_to_a_millimetre(rng):
    frame = axis_frame(curved_alignment())
    sth = rng.uniform([0, -12, -30], [frame.length, 12, 5], (5000, 3))
    assert np.abs(frame.to_sth(frame.from_sth(sth)) - sth).max() < 1e-3


def test_offset_is_positive_right_of_the_direction_of_travel():
    frame = axis_frame(Alignment(np.array([[0.0, 0, 0], [100.0, 0, 0]])))
    sth = frame.to_sth(np.array([[50.0, -3.0, 2.0]]))
    np.testing.assert_allclose(sth, [[50.0, 3.0, 2.0]], atol=1e-9)


def test_station_follows_the_arc_length_in_plan():
    frame = axis_frame(curved_alignment(radius=200.0, angle=1.0))
    assert frame.length == pytest.approx(200.0, rel=1e-4)


def test_a_zero_step_is_refused():
    with pytest.raises(ParameterError, match="step"):
        axis_frame(curved_alignment(), step=0)
