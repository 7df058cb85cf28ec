"""Profile sweeps and footprint extrusions are closed, outward and of the right volume."""

import numpy as np
import pytest
import trimesh

from bridgetwin.axis.frame import axis_frame
from bridgetwin.core.errors import ParameterError
from bridgetwin.core.types import Alignment
from bridgetwin.mesh.sweep import circle, extrude_footprint, sweep_profile


def _curved_frame(radius=80.0, angle=1.2):
    a = np.linspace(0.0, angle, 400)
    points = np.column_stack(
        [2_600_000 + radius * np.sin(a), 1_200_000 + radius * (1 - np.cos(a)), 480.0 + 3.0 * a]
    )
    return axis_frame(Alignment(points), step=0.25)


def _local(vertices, faces):
    return trimesh.Trimesh(vertices - vertices.mean(axis=0), faces, process=False)


def test_a_rectangle_with_a_hole_swept_along_a_curve_is_watertight_with_area_times_length():
    frame = _curved_frame()
    outer = np.array([[-2.0, -1.5], [2.0, -1.5], [2.0, 1.0], [-2.0, 1.0]])
    hole = np.array([[-1.0, -1.0], [-1.0, 0.5], [1.0, 0.5], [1.0, -1.0]])  # either orientation
    stations = np.linspace(0.0, frame.length, 200)
    mesh = _local(*sweep_profile(frame, outer, [hole], stations))
    assert mesh.is_watertight and mesh.is_winding_consistent
    area = 4.0 * 2.5 - 2.0 * 1.5
    # the plan length of the centreline; the profile is vertical, the slope shears it
    assert mesh.volume == pytest.approx(area * frame.length, rel=0.005)


def test_a_clockwise_profile_still_gives_an_outward_mesh():
    frame = _curved_frame()
    outer = np.array([[-1.0, 0.0], [-1.0, 1.0], [1.0, 1.0], [1.0, 0.0]])
    mesh = _local(*sweep_profile(frame, outer, [], np.array([1.0, 5.0, 9.0])))
    assert mesh.is_watertight and mesh.volume > 0


def test_the_sweep_follows_the_axis_frame():
    frame = _curved_frame()
    outer = circle(0.5, 16, (3.0, -2.0))
    vertices, _ = sweep_profile(frame, outer, [], np.linspace(2.0, 50.0, 30))
    sth = frame.to_sth(vertices)
    assert np.allclose(np.hypot(sth[:, 1] - 3.0, sth[:, 2] + 2.0), 0.5, atol=1e-6)
    assert sth[:, 0].min() == pytest.approx(2.0, abs=1e-6)
    assert sth[:, 0].max() == pytest.approx(50.0, abs=1e-6)


def test_a_circular_footprint_extrudes_to_a_closed_cylinder():
    footprint = circle(1.5, 48, (2_600_010.0, 1_200_020.0))
    mesh = _local(*extrude_footprint(footprint, 400.0, 425.0))
    assert mesh.is_watertight and mesh.is_winding_consistent
    polygon_area = 0.5 * 48 * 1.5**2 * np.sin(2 * np.pi / 48)
    assert mesh.volume == pytest.approx(polygon_area * 25.0, rel=1e-9)


def test_bad_profiles_and_stations_raise_parameter_errors():
    frame = _curved_frame()
    square = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    with pytest.raises(ParameterError, match="stations"):
        sweep_profile(frame, square, [], np.array([3.0, 1.0]))
    with pytest.raises(ParameterError, match="outer profile"):
        sweep_profile(frame, square[:2], [], np.array([0.0, 1.0]))
    with pytest.raises(ParameterError, match="z_top"):
        extrude_footprint(square, 5.0, 5.0)
