import numpy as np
import pytest

from bridgetwin.axis.frame import axis_frame
from bridgetwin.core.types import Alignment, Template
from bridgetwin.mesh.circle import circle_profile, fit_circle, mask_is_disk
from bridgetwin.mesh.geometry import is_watertight, mesh_volume
from bridgetwin.mesh.objects import SweepHint, mesh_instance


def straight_axis(length=40.0):
    x = np.linspace(0.0, length, 50)
    return axis_frame(Alignment(np.column_stack([x, np.zeros(50), np.zeros(50)])))


def pipe_template(offset=5.0, height=-3.0):
    """A grown 5 x 5 pixel disk mask (0.1 m pixels) around (offset, height)."""
    mask = np.zeros((9, 9), bool)
    mask[2:7, 2:7] = True
    mask[2, 2] = mask[6, 2] = mask[6, 6] = False
    anchor = (offset - 0.45, height + 0.45)
    return Template(mask.astype(np.uint8) * 255, mask, "drain_pipe", 0.1, anchor=anchor, name="pipe")


def pipe_points(rng, axis, radius=0.1, length=20.0, count=30000, centre=(5.0, -3.0)):
    """A pipe of ``radius`` along the axis, scanned on its upper and outer 3/4 circumference."""
    s = rng.uniform(0, length, count)
    angle = rng.uniform(-0.5 * np.pi, np.pi, count)
    t = centre[0] + radius * np.cos(angle) + rng.normal(0, 0.003, count)
    h = centre[1] + radius * np.sin(angle) + rng.normal(0, 0.003, count)
    return axis.from_sth(np.column_stack([s, t, h]))


def test_a_disk_mask_is_a_disk_and_polygonal_masks_are_not():
    assert mask_is_disk(pipe_template().mask)
    square = np.zeros((9, 9), bool)
    square[2:7, 2:7] = True
    assert not mask_is_disk(square)
    bar = np.zeros((9, 12), bool)
    bar[2:7, 1:11] = True
    assert not mask_is_disk(bar)


def test_a_circle_fitted_to_an_arc_finds_its_centre_and_radius(rng):
    angle = rng.uniform(0, np.pi, 2000)
    points = np.column_stack([1.0 + 0.15 * np.cos(angle), 2.0 + 0.15 * np.sin(angle)]) + rng.normal(0, 0.003, (2000, 2))
    fit = fit_circle(points, np.array([1.05, 1.95]), 0.25)
    assert fit.radius == pytest.approx(0.15, abs=0.002)
    assert np.linalg.norm(fit.centre - (1.0, 2.0)) < 0.003


def test_the_circle_polygon_has_the_circles_area():
    outer = circle_profile(np.zeros(2), 0.1, 32)
    assert outer.area == pytest.approx(np.pi * 0.01, rel=1e-9)


def test_a_pipe_with_a_disk_template_sweeps_to_its_true_volume(rng):
    axis = straight_axis()
    points = pipe_points(rng, axis)
    result = mesh_instance(points, "drain_pipe", 1, "sweep", axis, SweepHint(template=pipe_template()))
    assert result.params["profile"].startswith("circle fitted")
    assert is_watertight(result.mesh)
    assert mesh_volume(result.mesh) == pytest.approx(np.pi * 0.01 * 20.0, rel=0.02)


def test_points_of_a_neighbouring_face_do_not_move_the_circle(rng):
    axis = straight_axis()
    pipe = pipe_points(rng, axis)
    # a wall 0.3 m beside the pipe, labeled as pipe by mistake
    s = rng.uniform(0, 20, 6000)
    wall = axis.from_sth(np.column_stack([s, np.full_like(s, 5.45), rng.uniform(-3.4, -2.6, len(s))]))
    result = mesh_instance(np.vstack([pipe, wall]), "drain_pipe", 1, "sweep", axis, SweepHint(template=pipe_template()))
    assert mesh_volume(result.mesh) == pytest.approx(np.pi * 0.01 * 20.0, rel=0.03)


def test_a_pipe_away_from_its_templates_disk_is_still_fitted(rng):
    # the template is that of the pipe on the other side of the bridge
    axis = straight_axis()
    points = pipe_points(rng, axis, centre=(-5.0, -3.0))
    result = mesh_instance(points, "drain_pipe", 2, "sweep", axis, SweepHint(template=pipe_template()))
    assert result.params["profile"].startswith("circle fitted")
    assert mesh_volume(result.mesh) == pytest.approx(np.pi * 0.01 * 20.0, rel=0.02)


def test_a_pipe_swaying_off_the_axis_is_swept_along_its_points(rng):
    """An estimated axis sways 4 cm either way every 30 m off a 60 m pipe: one circle for
    the whole pipe lies up to 4 cm off it; circles refitted along it follow it."""
    from bridgetwin.evaluate.mesh import point_mesh_distance

    axis = straight_axis(60.0)
    sth = axis.to_sth(pipe_points(rng, axis, length=60.0, count=60000))
    sth[:, 1] += 0.04 * np.sin(2 * np.pi * sth[:, 0] / 30.0)
    xyz = axis.from_sth(sth)
    result = mesh_instance(xyz, "drain_pipe", 1, "sweep", axis, SweepHint(template=pipe_template()))
    assert result.ok and is_watertight(result.mesh) and "refitted" in result.params["profile"]
    pick = xyz[rng.choice(len(xyz), 5000, replace=False)]
    assert point_mesh_distance(pick, result.mesh.vertices, result.mesh.faces).mean() < 0.01
    assert mesh_volume(result.mesh) == pytest.approx(np.pi * 0.01 * 60.0, rel=0.03)


def test_a_pipe_with_its_design_section_keeps_the_design_radius(rng):
    """A 0.1 m pipe whose scanned arc comes out 3 mm wider (noise and a scan's bias): a
    template that carries the design section keeps the design's radius, one without it
    the fitted radius."""
    from dataclasses import replace

    axis = straight_axis()
    points = pipe_points(rng, axis, radius=0.103)
    ring = circle_profile(np.array([0.45, -0.45]), 0.1, 64).outer  # (right, up) from the top-left corner
    designed = replace(pipe_template(), section=((ring,),))
    exact = mesh_instance(points, "drain_pipe", 1, "sweep", axis, SweepHint(template=designed))
    fitted = mesh_instance(points, "drain_pipe", 1, "sweep", axis, SweepHint(template=pipe_template()))
    assert "design's radius" in exact.params["profile"]
    assert mesh_volume(exact.mesh) == pytest.approx(np.pi * 0.01 * 20.0, rel=0.01)
    assert mesh_volume(fitted.mesh) == pytest.approx(np.pi * 0.103**2 * 20.0, rel=0.01)
