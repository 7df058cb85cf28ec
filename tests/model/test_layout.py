"""The alignment layout fitted to an axis polyline: lines and arcs in plan, gradients and
vertical curves in elevation, within the tolerance, continuous by construction."""

from __future__ import annotations

import numpy as np
import pytest

from bridgetwin.core.errors import AxisError
from bridgetwin.model.layout import fit_layout


def _line_then_arc(length_line=60.0, radius=350.0, length_arc=120.0, step=2.0):
    """(M, 2) a straight of ``length_line`` along +x, then a left arc of ``radius``."""
    s = np.arange(0.0, length_line + length_arc + step / 2, step)
    straight = s <= length_line
    u = np.clip(s - length_line, 0.0, None)
    x = np.where(straight, s, length_line + radius * np.sin(u / radius))
    y = np.where(straight, 0.0, radius * (1.0 - np.cos(u / radius)))
    return s, np.column_stack([x, y])


def test_a_straight_then_an_arc_becomes_a_line_and_an_arc_of_that_radius():
    s, plan = _line_then_arc()
    layout = fit_layout(np.column_stack([plan, 10.0 + 0.03 * s]), tolerance=0.02)
    kinds = [segment.kind for segment in layout.horizontal]
    assert kinds[0] == "LINE" and "CIRCULARARC" in kinds
    longest = max(layout.horizontal, key=lambda segment: segment.length)
    assert longest.kind == "CIRCULARARC" and longest.radius == pytest.approx(350.0, rel=0.02)
    assert layout.horizontal[0].length == pytest.approx(60.0, abs=6.0)  # the straight
    assert layout.plan_deviation <= 0.02
    assert layout.length == pytest.approx(s[-1], abs=0.05)
    (vertical,) = layout.vertical
    assert vertical.kind == "CONSTANTGRADIENT"
    assert vertical.start_gradient == pytest.approx(0.03, abs=1e-6)


def test_the_pieces_join_with_a_common_point_and_tangent():
    s, plan = _line_then_arc()
    layout = fit_layout(np.column_stack([plan, np.zeros_like(s)]), tolerance=0.02)
    for first, second in zip(layout.horizontal, layout.horizontal[1:]):
        end, heading = first.end
        assert np.allclose(end, second.start, atol=1e-9)
        assert heading == pytest.approx(second.direction, abs=1e-12)


def test_a_noisy_estimated_axis_gives_one_arc_within_the_tolerance_not_the_noise():
    rng = np.random.default_rng(3)
    radius = 600.0
    s = np.arange(0.0, 350.0, 2.0)
    plan = np.column_stack([radius * np.sin(s / radius), -radius * (1.0 - np.cos(s / radius))])
    normal = np.column_stack([np.sin(s / radius), np.cos(s / radius)])
    noisy = plan + normal * rng.normal(0.0, 0.04, len(s))[:, None]
    layout = fit_layout(np.column_stack([noisy, 480.0 - 0.02 * s]), tolerance=0.2)
    (arc,) = layout.horizontal
    assert arc.kind == "CIRCULARARC"
    assert arc.radius == pytest.approx(-radius, rel=0.02)  # turning right: negative (IFC)
    assert layout.plan_deviation <= 0.2


def test_a_crest_between_two_grades_becomes_a_vertical_curve():
    s = np.arange(0.0, 200.0, 2.0)
    # +3 % rising to a 40 m parabolic crest around s = 100, then -2 %
    g0, g1, a, b = 0.03, -0.02, 80.0, 120.0
    z = np.where(s < a, g0 * s, 0.0)
    inside = (s >= a) & (s <= b)
    u = s[inside] - a
    z[inside] = g0 * a + g0 * u + (g1 - g0) * u**2 / (2 * (b - a))
    top = g0 * a + (g0 + g1) / 2 * (b - a)
    z[s > b] = top + g1 * (s[s > b] - b)
    layout = fit_layout(np.column_stack([s, np.zeros_like(s), z]), tolerance=0.02)
    kinds = [segment.kind for segment in layout.vertical]
    assert "PARABOLICARC" in kinds
    assert layout.height_deviation <= 0.02
    assert layout.vertical[0].start_gradient == pytest.approx(g0, abs=0.003)
    assert layout.vertical[-1].end_gradient == pytest.approx(g1, abs=0.003)
    assert np.allclose(layout.height(s), z, atol=0.02)


def test_an_axis_without_length_in_plan_is_refused():
    with pytest.raises(AxisError, match="no length in plan"):
        fit_layout(np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 5.0]]))
