"""Synthetic solids: prisms swept along an axis, vertical prisms and unions are closed,
outward, of the right volume and where the axis frame puts them."""

import numpy as np
import pytest
import trimesh

from bridgetwin.axis.frame import axis_frame
from bridgetwin.core.errors import ParameterError
from bridgetwin.core.types import Alignment
from bridgetwin.synth.solids import circle, mesh, rectangle, swept, union, vertical


def _curved_frame(radius=80.0, angle=1.2):
    a = np.linspace(0.0, angle, 400)
    points = np.column_stack(
        [2_600_000 + radius * np.sin(a), 1_200_000 + radius * (1 - np.cos(a)), 480.0 + 3.0 * a]
    )
    return axis_frame(Alignment(points), step=0.25)


def _local(vertices, faces):
    return trimesh.Trimesh(vertices - vertices.mean(axis=0), faces, process=False)


def test_a_box_with_a_void_swept_along_a_curve_is_watertight_with_area_times_length():
    frame = _curved_frame()
    outer = np.array([[-2.0, -1.5], [2.0, -1.5], [2.0, 1.0], [-2.0, 1.0]])
    hole = np.array([[-1.0, -1.0], [-1.0, 0.5], [1.0, 0.5], [1.0, -1.0]])  # either orientation
    stations = np.linspace(0.0, frame.length, 200)
    solid = _local(*mesh(swept(outer, stations, [hole]), frame.from_sth))
    assert solid.is_watertight and solid.is_winding_consistent and solid.volume > 0
    # Pappus: the profile is symmetric about the axis (t = 0), so its centroid runs the
    # plan length of the axis
    assert solid.volume == pytest.approx((4.0 * 2.5 - 2.0 * 1.5) * frame.length, rel=0.005)


def test_a_swept_profile_has_a_ring_of_vertices_at_each_station_and_follows_the_frame():
    frame = _curved_frame()
    stations = np.array([2.0, 3.0, 7.5, 20.0, 50.0])  # uneven on purpose
    vertices, _ = mesh(swept(circle(0.5, 16, (3.0, -2.0)), stations), frame.from_sth)
    assert len(vertices) == 16 * len(stations)
    sth = frame.to_sth(vertices)
    assert np.allclose(np.hypot(sth[:, 1] - 3.0, sth[:, 2] + 2.0), 0.5, atol=1e-6)
    assert np.allclose(np.unique(np.round(sth[:, 0], 6)), stations, atol=1e-6)


def test_a_clockwise_profile_still_gives_an_outward_mesh():
    frame = _curved_frame()
    clockwise = rectangle(1.0, 0.5)[::-1]
    solid = _local(*mesh(swept(clockwise, [1.0, 5.0, 9.0]), frame.from_sth))
    assert solid.is_watertight and solid.volume == pytest.approx(2.0 * 1.0 * 8.0, rel=0.01)


def test_a_circular_column_under_a_head_unites_to_one_closed_solid_of_both_volumes():
    centre = np.array([2_600_010.0, 1_200_020.0, 400.0])
    column = vertical(circle(1.5, 48, phase=0.0), -25.0, 0.05)  # reaches 5 cm into the head
    head = vertical(rectangle(2.0, 3.0), 0.0, 1.5)
    vertices, faces = mesh(union([column, head]), lambda v: v + centre)
    solid = _local(vertices, faces)
    assert solid.is_watertight and solid.body_count == 1
    polygon = 0.5 * 48 * 1.5**2 * np.sin(2 * np.pi / 48)
    assert solid.volume == pytest.approx(polygon * 25.0 + 4.0 * 6.0 * 1.5, rel=1e-9)
    assert vertices[:, 2].min() == pytest.approx(375.0) and vertices[:, 2].max() == pytest.approx(401.5)


def test_circle_phase_puts_a_vertex_or_an_edge_on_the_x_axis():
    assert circle(1.0, 8, phase=0.0)[0] == pytest.approx([1.0, 0.0])
    assert circle(1.0, 8)[0][1] > 0 and circle(1.0, 8)[-1][1] < 0


def test_bad_stations_and_circles_raise_parameter_errors():
    with pytest.raises(ParameterError, match="stations"):
        swept(rectangle(1.0, 1.0), [3.0, 1.0])
    with pytest.raises(ParameterError, match="stations"):
        swept(rectangle(1.0, 1.0), [3.0])
    with pytest.raises(ParameterError, match="circle"):
        circle(0.0, 8)
    with pytest.raises(ParameterError, match="empty"):
        mesh(vertical(rectangle(1.0, 1.0), 0.0, 1.0) - vertical(rectangle(2.0, 2.0), -1.0, 2.0), lambda v: v)
