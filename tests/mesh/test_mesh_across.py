"""Abutments are swept across the bridge: their L section from the points, over the deck width."""

import dataclasses

import numpy as np
import pytest

from bridgetwin.core.types import ElementMesh
from bridgetwin.evaluate.mesh import evaluate_mesh
from bridgetwin.mesh.across import across_frame
from bridgetwin.mesh.config import MeshConfig
from bridgetwin.mesh.geometry import is_watertight, mesh_volume, to_manifold
from bridgetwin.mesh.profile import stepped_profiles_from_points
from bridgetwin.mesh.objects import mesh_instance, resolve_method


@pytest.fixture(scope="module")
def one_span():
    """A one-span demo bridge, scanned at 10 cm without vegetation: (bridge, axis, scan)."""
    from bridgetwin.synth.bridge import build_bridge
    from bridgetwin.synth.params import PRESETS

    bridge = build_bridge(dataclasses.replace(PRESETS["demo"], spans=1, span_length=20.0))
    return bridge, bridge.frame()


def abutment_points(one_span, incomplete: float, number: int = 1):
    from bridgetwin.synth.scan import ScanConfig, simulate_scan

    bridge, _ = one_span
    config = ScanConfig(spacing=0.1, vegetation_per_100m=0.0, incomplete=incomplete, incomplete_classes=("abutment",))
    cloud = simulate_scan(bridge, config)
    ids = [k for k, v in cloud.classes.items() if v == "abutment"]
    truth = next(e for e in bridge.of_class("abutment") if e.instance == number)
    return cloud.xyz[np.isin(cloud.label, ids) & (cloud.instance == number)], truth


def volume_above(truth: ElementMesh, z: float) -> float:
    """True volume above height z (the buried foundation below the lowest point is never seen)."""
    centre = truth.vertices.mean(axis=0)
    local = ElementMesh(truth.vertices - centre, truth.faces, truth.class_name, truth.instance)
    return float(to_manifold(local).trim_by_plane((0.0, 0.0, 1.0), float(z - centre[2])).volume())


@pytest.mark.parametrize("incomplete", [0.0, 0.6])
def test_an_abutment_swept_across_is_watertight_keeps_its_volume_and_lies_on_its_points(one_span, incomplete):
    xyz, truth = abutment_points(one_span, incomplete)
    axis = one_span[1]
    result = mesh_instance(xyz, "abutment", 1, "auto", axis)
    assert result.ok and result.method == "sweep" and result.params["frame"]["kind"] == "across"
    assert is_watertight(result.mesh)
    above = volume_above(truth, float(xyz[:, 2].min()))
    assert abs(mesh_volume(result.mesh) - above) <= 0.05 * above
    assert evaluate_mesh(result.mesh, xyz).mean_deviation < 0.02
    # the sweep runs along the axis's right vector, across the whole deck width
    frame = result.params["frame"]
    right = axis.right(np.array([frame["station"]]))[0]
    assert np.allclose(frame["direction"], right, atol=1e-9)
    assert frame["width"] == pytest.approx(one_span[0].params.deck_width, abs=0.1)


def test_the_partition_of_the_same_points_loses_volume_the_sweep_keeps(one_span):
    xyz, truth = abutment_points(one_span, 0.4)
    above = volume_above(truth, float(xyz[:, 2].min()))
    swept = mesh_volume(mesh_instance(xyz, "abutment", 1, "sweep", one_span[1]).mesh)
    partitioned = mesh_volume(mesh_instance(xyz, "abutment", 1, "partition", one_span[1]).mesh)
    assert abs(swept - above) < abs(partitioned - above)


def test_with_both_side_faces_gone_the_section_is_the_region_behind_and_below_the_front(one_span):
    xyz, truth = abutment_points(one_span, 0.0, number=2)
    axis = one_span[1]
    full = across_frame(xyz, axis)
    s = full.axis.to_sth(xyz)[:, 0]
    cut = 0.3
    kept = xyz[(s > cut) & (s < full.width - cut)]
    result = mesh_instance(kept, "abutment", 2, "auto", axis)
    assert result.ok and result.method == "sweep"
    assert "no side face" in result.params["profile"]
    assert is_watertight(result.mesh)
    # the true element is a prism across the bridge: its share over the kept width
    width = result.params["frame"]["width"]
    expected = volume_above(truth, float(kept[:, 2].min())) * width / full.width
    assert abs(mesh_volume(result.mesh) - expected) <= 0.05 * expected
    assert evaluate_mesh(result.mesh, kept).mean_deviation < 0.02


def test_a_wing_wall_whose_section_no_side_face_shows_is_partitioned(one_span):
    xyz, _ = abutment_points(one_span, 0.0)
    axis = one_span[1]
    full = across_frame(xyz, axis)
    s = full.axis.to_sth(xyz)[:, 0]
    kept = xyz[(s > 0.3) & (s < full.width - 0.3)]
    result = mesh_instance(kept, "wing_wall", 1, "auto", axis)
    assert result.ok and result.method == "partition"
    assert "no side face" in result.params["across"]["profile"]


def test_without_an_axis_abutments_are_partitioned():
    assert resolve_method("auto", "abutment", None) == "partition"
    assert resolve_method("auto", "back_wall", object()) == "sweep"


@pytest.mark.parametrize("back", [1, -1])
def test_the_stepped_section_of_an_l_outline_is_the_whole_l(rng, back):
    # the outline an abutment shows without its side faces: seat front, back wall front,
    # back wall top and back face, in (t, h) with the back at t = 0 (larger t for back=+1)
    def line(a, b, n):
        return np.linspace(a, b, n) + rng.normal(0.0, 0.002, (n, 2))

    outline = np.vstack([
        line((-2.6, -5.0), (-2.6, -3.0), 200),  # seat front
        line((-1.0, -2.8), (-1.0, -0.3), 250),  # back wall front, its top hidden
        line((-1.0, 0.0), (0.0, 0.0), 100),  # back wall top
        line((0.0, 0.0), (0.0, -4.3), 400),  # back face, down to the ground behind
    ])
    outline[:, 0] *= back
    sth = np.column_stack([np.zeros(len(outline)), outline])
    profiles = stepped_profiles_from_points(sth, MeshConfig(), back)
    assert len(profiles) == 1
    area = 2.6 * 2.0 + 1.0 * 3.0  # seat block below -3.0 plus the back wall above it
    assert profiles[0].area == pytest.approx(area, rel=0.02)


def test_a_side_face_section_loses_an_overhang_and_goes_on_below_the_ground_line(rng):
    from bridgetwin.mesh.profile import profiles_from_points

    # a side face of an L: the seat block (t -2.6..-1, h -5..-3) and the back wall
    # (t -1..0, h -5..0), seen down to a ground line sloping from h -5 to -4.5
    t = rng.uniform(-2.6, 0.0, 60000)
    h = rng.uniform(-5.0, 0.0, len(t))
    ground = -5.0 + 0.5 * (t + 2.6) / 2.6
    keep = (h >= ground) & ((t >= -1.0) | (h <= -3.0))
    face = np.column_stack([t[keep], h[keep]])
    # the girder end lent by labeling: a plate over the seat, 0.4 m above it
    plate = np.column_stack([rng.uniform(-2.4, -1.05, 3000), rng.uniform(-0.3, 0.0, 3000)])
    # shifted by half a 2 cm pixel, so the faces run through pixel centres (as unaligned
    # faces do on average)
    th = np.vstack([face, plate]) + 0.01
    sth = np.column_stack([np.zeros(len(th)), th])
    config = MeshConfig()
    profiles = profiles_from_points(sth, config, fill_down=-4.99, overhangs=False)
    assert len(profiles) == 1
    assert profiles[0].area == pytest.approx(2.6 * 2.0 + 1.0 * 3.0, rel=0.01)
    kept = profiles_from_points(sth, config, fill_down=-4.99)  # an overhang is kept by default
    assert kept[0].area > profiles[0].area + 0.3


def test_a_lent_girder_top_reaching_beyond_the_seat_is_no_column_of_the_stepped_section(rng):
    from bridgetwin.mesh.profile import profiles_from_points

    # the L of the test above (the span at smaller t, the back at larger t), and the girder
    # end's top lent to it, reaching 0.3 m beyond the seat's front face over the span
    t = rng.uniform(-2.6, 0.0, 60000)
    h = rng.uniform(-5.0, 0.0, len(t))
    face = np.column_stack([t, h])[(t >= -1.0) | (h <= -3.0)]
    girder_top = np.column_stack([rng.uniform(-2.9, -1.05, 3000), rng.uniform(-0.25, 0.0, 3000)])
    sth = np.column_stack([np.zeros(len(face) + len(girder_top)), np.vstack([face, girder_top]) + 0.01])
    config = MeshConfig()
    l_area = 2.6 * 2.0 + 1.0 * 3.0
    stepped = profiles_from_points(sth, config, fill_down=-4.99, overhangs=False, back=1)
    assert len(stepped) == 1 and stepped[0].area == pytest.approx(l_area, rel=0.01)
    # without the rule, the girder's top beyond the seat is filled down as a 5 m column
    unstepped = profiles_from_points(sth, config, fill_down=-4.99, overhangs=False)
    assert sum(p.area for p in unstepped) > l_area + 1.0


def test_with_one_side_face_gone_the_other_still_gives_the_whole_l(one_span):
    xyz, truth = abutment_points(one_span, 0.0)
    axis = one_span[1]
    full = across_frame(xyz, axis)
    kept = xyz[full.axis.to_sth(xyz)[:, 0] > 1.0]  # a metre of the element missing at one side
    result = mesh_instance(kept, "abutment", 1, "auto", axis)
    assert result.ok and result.params["profile"].startswith("points of the side faces")
    assert is_watertight(result.mesh)
    width = result.params["frame"]["width"]
    expected = volume_above(truth, float(kept[:, 2].min())) * width / full.width
    assert abs(mesh_volume(result.mesh) - expected) <= 0.05 * expected
    assert evaluate_mesh(result.mesh, kept).mean_deviation < 0.02


def test_an_abutment_turned_a_degree_from_the_axis_is_swept_along_its_own_direction(one_span):
    # an estimated axis is a degree off at the bridge's end: swept along the axis's right
    # vector, a 13 m abutment's faces would smear over 0.2 m and its section grow by that
    xyz, truth = abutment_points(one_span, 0.0)
    axis = one_span[1]
    turn = np.radians(1.2)
    rotation = np.array([[np.cos(turn), -np.sin(turn)], [np.sin(turn), np.cos(turn)]])
    centre = xyz[:, :2].mean(axis=0)
    turned = xyz.copy()
    turned[:, :2] = (xyz[:, :2] - centre) @ rotation.T + centre
    result = mesh_instance(turned, "abutment", 1, "auto", axis)
    frame = result.params["frame"]
    right = axis.right(np.array([frame["station"]]))[0]
    angle = np.degrees(np.arccos(abs(float(np.dot(frame["direction"], right)))))
    assert abs(angle - 1.2) < 0.2
    above = volume_above(truth, float(xyz[:, 2].min()))
    assert abs(mesh_volume(result.mesh) - above) <= 0.05 * above
    assert evaluate_mesh(result.mesh, turned).mean_deviation < 0.02
