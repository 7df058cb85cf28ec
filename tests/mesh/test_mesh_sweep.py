import numpy as np
import pytest

from bridgetwin.axis.frame import axis_frame
from bridgetwin.core.types import Alignment, Template
from bridgetwin.mesh.config import DesignConfig, MeshConfig, SweepConfig
from bridgetwin.mesh.geometry import is_watertight, mesh_volume
from bridgetwin.mesh.profile import profiles_from_points, profiles_from_template, sweep_mesh, sweep_stations
from bridgetwin.mesh.objects import SweepHint, mesh_instance


def curved_axis(radius=100.0, length=40.0):
    angle = np.linspace(0.0, length / radius, 50)
    return axis_frame(Alignment(np.column_stack([radius * np.sin(angle), radius * (1 - np.cos(angle)), np.zeros(50)])))


def hollow_box_template():
    mask = np.zeros((30, 60), bool)
    mask[5:25, 10:50] = True  # 4.0 m x 2.0 m
    mask[8:22, 14:46] = False  # void 3.2 m x 1.4 m
    return Template(mask.astype(np.uint8) * 255, mask, "box_girder", 0.1, anchor=(-3.0, 0.5), name="box")


def test_a_hollow_box_profile_sweeps_to_a_watertight_mesh_with_its_void():
    profiles = profiles_from_template(hollow_box_template(), 0.01)
    assert len(profiles) == 1 and len(profiles[0].holes) == 1
    area = 4.0 * 2.0 - 3.2 * 1.4
    assert profiles[0].area == pytest.approx(area, rel=0.01)
    mesh = sweep_mesh(profiles, curved_axis(), sweep_stations((0.0, 40.0), 1.0), "box_girder", 1)
    assert is_watertight(mesh)
    assert mesh_volume(mesh) == pytest.approx(area * 40.0, rel=0.01)


def test_the_mask_outline_lands_at_the_templates_anchor():
    outer = profiles_from_template(hollow_box_template(), 0.01)[0].outer
    assert outer[:, 0].min() == pytest.approx(-2.0) and outer[:, 0].max() == pytest.approx(2.0)
    assert outer[:, 1].max() == pytest.approx(0.0, abs=1e-9) and outer[:, 1].min() == pytest.approx(-2.0)


def test_the_sweep_runs_through_the_matched_stations_only():
    axis = curved_axis()
    # points on the box's two side faces, all along the axis
    s = np.linspace(0, 40, 400)
    points = axis.from_sth(np.column_stack([s, np.where(np.arange(400) % 2, 2.0, -2.0), -2.0 * (s % 1.0)]))
    hint = SweepHint(template=hollow_box_template(), stations=np.array([10.0, 15.0, 30.0]))
    as_drawn = MeshConfig(sweep=SweepConfig(template_shrinks=(0.0,)), design=DesignConfig(complete_from_design=False))
    result = mesh_instance(points, "box_girder", 1, "sweep", axis, hint, as_drawn)
    assert result.ok and result.params["stations"] == [10.0, 30.0]
    assert result.params["profile"].startswith("template box")
    assert mesh_volume(result.mesh) == pytest.approx((8.0 - 4.48) * 20.0, rel=0.01)


def test_without_a_template_the_profile_comes_from_the_points(rng):
    axis = curved_axis()
    # a solid 1.0 m x 0.6 m section seen on all four sides
    s = rng.uniform(0, 40, 60000)
    u = rng.uniform(-1, 1, len(s))
    side = rng.integers(0, 4, len(s))
    t = np.select([side == 0, side == 1], [np.full_like(u, -0.5), np.full_like(u, 0.5)], 0.5 * u)
    h = np.select([side == 0, side == 1, side == 2], [0.3 * u, 0.3 * u, np.full_like(u, 0.3)], np.full_like(u, -0.3))
    sth = np.column_stack([s, t, h + rng.normal(0, 0.003, len(s))])
    profiles = profiles_from_points(sth, MeshConfig())
    assert profiles and profiles[0].area == pytest.approx(0.6, rel=0.1)
    result = mesh_instance(axis.from_sth(sth), "road_divider", 1, "auto", axis)
    assert result.method == "sweep" and is_watertight(result.mesh)
    assert mesh_volume(result.mesh) == pytest.approx(0.6 * 40.0, rel=0.1)


def test_auto_partitions_classes_that_are_not_prismatic(noisy_box):
    _, points = noisy_box
    result = mesh_instance(points, "pier", 1, "auto", curved_axis())
    assert result.method == "partition" and result.ok


def test_a_generously_drawn_mask_is_fitted_back_to_the_scanned_outline(rng):
    axis = curved_axis()
    mask = np.zeros((30, 60), bool)
    mask[4:26, 9:51] = True  # the 4.0 m x 2.0 m box grown by one pixel all round
    mask[9:21, 15:45] = False  # its 3.2 m x 1.4 m void, also grown by one pixel
    grown = Template(mask.astype(np.uint8) * 255, mask, "box_girder", 0.1, anchor=(-3.0, 0.5), name="grown")
    # the scanner sees the outer faces only: t = +-2, h = 0 and h = -2
    s = rng.uniform(0, 40, 20000)
    u = rng.uniform(-1, 1, len(s))
    side = rng.integers(0, 4, len(s))
    t = np.select([side == 0, side == 1], [np.full_like(u, -2.0), np.full_like(u, 2.0)], 2.0 * u)
    h = np.select([side == 0, side == 1, side == 2], [-1 + u, -1 + u, np.zeros_like(u)], np.full_like(u, -2.0))
    points = axis.from_sth(np.column_stack([s, t, h]))
    result = mesh_instance(points, "box_girder", 1, "sweep", axis, SweepHint(template=grown))
    # registered onto the points first, the outline comes back by about its grown pixel
    shrink = float(result.params["profile"].split("moved ")[1].split(" px")[0])
    assert shrink == pytest.approx(1.0, abs=0.15)
    assert mesh_volume(result.mesh) == pytest.approx((8.0 - 4.48) * 40.0, rel=0.03)


def test_a_fragment_far_from_its_template_is_swept_from_its_own_points(rng):
    axis = curved_axis()
    # a 0.4 m x 0.4 m bar 5 m right of where the template puts the element
    s = rng.uniform(0, 10, 8000)
    u = rng.uniform(-1, 1, len(s))
    side = rng.integers(0, 4, len(s))
    t = np.select([side == 0, side == 1], [np.full_like(u, 4.8), np.full_like(u, 5.2)], 5.0 + 0.2 * u)
    h = np.select([side == 0, side == 1, side == 2], [0.2 * u, 0.2 * u, np.full_like(u, 0.2)], np.full_like(u, -0.2))
    points = axis.from_sth(np.column_stack([s, t, h]))
    result = mesh_instance(points, "guardrail", 3, "sweep", axis, SweepHint(template=hollow_box_template()))
    assert result.params["profile"].startswith("points (template box lies")
    assert mesh_volume(result.mesh) == pytest.approx(0.16 * 10.0, rel=0.15)


def test_points_of_another_element_do_not_widen_a_profile_from_points(rng):
    axis = curved_axis()
    s = rng.uniform(0, 20, 30000)
    angle = rng.uniform(0, 2 * np.pi, len(s))
    pipe = np.column_stack([s, 5.0 + 0.1 * np.cos(angle), -3.0 + 0.1 * np.sin(angle)])
    clump = np.column_stack([rng.uniform(0, 20, 3000), rng.uniform(1.0, 1.5, 3000), rng.uniform(-0.3, 0.0, 3000)])
    result = mesh_instance(axis.from_sth(np.vstack([pipe, clump])), "drain_pipe", 1, "sweep", axis)
    assert mesh_volume(result.mesh) == pytest.approx(np.pi * 0.01 * 20.0, rel=0.15)
