"""Synthetic bridges: closed elements, the right counts, no overlaps, piers on the axis."""

import numpy as np
import pytest
from shapely.geometry import Polygon
import trimesh

from bridgetwin.core.classes import DEFAULT_CLASSES
from bridgetwin.core.errors import ParameterError
from bridgetwin.synth.bridge import build_bridge, girder_profile
from bridgetwin.synth.params import PRESETS, BridgeParams, apply_overrides, preset

CLASSES = ["box_girder", "pier", "bearing", "abutment", "guardrail", "road_divider", "pavement", "drain_pipe"]


@pytest.fixture(scope="module")
def demo():
    return build_bridge(PRESETS["demo"], np.random.default_rng(7))


@pytest.fixture(scope="module")
def skewed():
    return build_bridge(PRESETS["skewed"], np.random.default_rng(7))


@pytest.fixture(scope="module")
def curved():
    return build_bridge(PRESETS["curved-350"], np.random.default_rng(7))


def _local(element, origin):
    return trimesh.Trimesh(element.vertices - origin, element.faces, process=False)


@pytest.mark.parametrize("name", list(PRESETS))
def test_every_element_of_every_preset_is_closed_watertight_and_outward(name, demo, skewed, curved):
    bridge = {"demo": demo, "skewed": skewed, "curved-350": curved}[name]
    origin = bridge.alignment.points[0]
    for element in bridge.elements:
        mesh = _local(element, origin)
        assert mesh.is_watertight, element.name
        assert mesh.is_winding_consistent, element.name
        assert mesh.volume > 0, element.name


@pytest.mark.parametrize(
    "name, piers", [("demo", 2), ("skewed", 2), ("curved-350", 6)]
)
def test_each_preset_has_every_class_with_the_expected_instance_counts(name, piers, demo, skewed, curved):
    bridge = {"demo": demo, "skewed": skewed, "curved-350": curved}[name]
    counts = bridge.counts()
    assert counts == {
        "box_girder": 1, "pier": piers, "bearing": 2 * (piers + 2), "abutment": 2,
        "guardrail": 2, "road_divider": 1, "pavement": 1, "drain_pipe": 2,
    }
    assert set(counts) <= set(DEFAULT_CLASSES.values())
    for class_name in CLASSES:
        assert [e.instance for e in bridge.of_class(class_name)] == list(range(1, counts[class_name] + 1))


def test_the_presets_have_the_sizes_they_promise(demo, curved):
    assert 100 <= PRESETS["demo"].length <= 150
    assert curved.params.spans == 7 and curved.params.span_length == 50
    assert curved.alignment.length == pytest.approx(PRESETS["curved-350"].length, rel=1e-4)
    tallest = max(np.ptp(p.vertices[:, 2]) for p in curved.of_class("pier"))
    assert 30 <= tallest <= 42


def test_the_bridge_sits_at_projected_coordinates_in_its_crs(demo):
    assert demo.params.crs == "EPSG:2056"
    assert np.allclose(demo.alignment.points[0, :2], [2_600_000, 1_200_000])
    assert all(e.vertices.dtype == np.float64 for e in demo.elements)


def test_guardrail_1_and_drain_pipe_1_are_on_the_left(demo):
    frame = demo.frame()
    for class_name in ("guardrail", "drain_pipe"):
        left, right = demo.of_class(class_name)
        assert np.all(frame.to_sth(left.vertices)[:, 1] < 0)
        assert np.all(frame.to_sth(right.vertices)[:, 1] > 0)


def test_piers_are_numbered_along_the_stations_and_stand_on_the_curved_axis(curved):
    frame = curved.frame()
    piers = curved.of_class("pier")
    for pier, station in zip(piers, curved.pier_stations):
        centre = pier.vertices.mean(axis=0)
        s, t, _ = frame.to_sth(centre[None])[0]
        assert s == pytest.approx(station, abs=0.01)
        assert t == pytest.approx(0.0, abs=0.01)
    assert list(curved.pier_stations) == sorted(curved.pier_stations)


def test_piers_stand_on_the_ground_and_reach_up_to_their_bearings(curved):
    for pier in curved.of_class("pier"):
        centre = pier.vertices.mean(axis=0)
        ray = trimesh.ray.ray_triangle.RayMeshIntersector(
            trimesh.Trimesh(curved.terrain.vertices - centre, curved.terrain.faces, process=False)
        )
        hits = ray.intersects_location([[0.0, 0.0, 1000.0]], [[0.0, 0.0, -1.0]])[0]
        ground = hits[:, 2].max() + centre[2]
        assert pier.vertices[:, 2].min() < ground < pier.vertices[:, 2].max()


def test_the_box_girder_is_hollow(demo):
    girder = demo.of_class("box_girder")[0]
    outer, cell = girder_profile(demo.params)
    full = Polygon(outer).area * demo.params.length
    volume = _local(girder, girder.vertices.mean(axis=0)).volume
    assert volume == pytest.approx(full - Polygon(cell).area * demo.params.length, rel=0.01)
    assert volume < 0.5 * full
    frame = demo.frame()
    centre_of_cell = frame.from_sth(np.array([[30.0, 0.0, -1.4]]))
    origin = girder.vertices.mean(axis=0)
    assert not _local(girder, origin).contains(centre_of_cell - origin)[0]


def _inner_points(element, origin, rng, count=400, depth=0.005):
    mesh = _local(element, origin)
    points, index = trimesh.sample.sample_surface(mesh, count, seed=int(rng.integers(1 << 30)))
    return points - depth * mesh.face_normals[index]


@pytest.mark.parametrize("name", ["demo", "skewed", "curved-350"])
def test_elements_do_not_overlap_by_more_than_5_mm(name, demo, skewed, curved, rng):
    bridge = {"demo": demo, "skewed": skewed, "curved-350": curved}[name]
    origin = bridge.alignment.points[0]
    meshes = [_local(e, origin) for e in bridge.elements]
    for i, element in enumerate(bridge.elements):
        points = _inner_points(element, origin, rng)
        assert meshes[i].contains(points).mean() > 0.95, element.name  # really inside it
        for j, other in enumerate(meshes):
            if i == j:
                continue
            lo, hi = other.bounds
            near = np.all((points > lo) & (points < hi), axis=1)
            if near.any():
                inside = other.contains(points[near])
                assert not inside.any(), f"{element.name} overlaps {bridge.elements[j].name}"


def test_bearings_touch_the_girder_soffit_and_their_support(demo):
    girder = _local(demo.of_class("box_girder")[0], demo.alignment.points[0])
    supports = [_local(e, demo.alignment.points[0]) for e in demo.of_class("pier") + demo.of_class("abutment")]
    for bearing in demo.of_class("bearing"):
        b = _local(bearing, demo.alignment.points[0])
        top = b.vertices[b.vertices[:, 2] > b.vertices[:, 2].mean()]
        bottom = b.vertices[b.vertices[:, 2] < b.vertices[:, 2].mean()]
        assert np.abs(trimesh.proximity.signed_distance(girder, top)).max() < 0.003
        gaps = [np.abs(trimesh.proximity.signed_distance(s, bottom)).max() for s in supports]
        assert min(gaps) < 0.003


def test_the_same_seed_builds_the_same_bridge_and_another_seed_another_terrain():
    a = build_bridge(PRESETS["demo"], np.random.default_rng(1))
    b = build_bridge(PRESETS["demo"], np.random.default_rng(1))
    c = build_bridge(PRESETS["demo"], np.random.default_rng(2))
    assert np.array_equal(a.terrain.vertices, b.terrain.vertices)
    assert not np.array_equal(a.terrain.vertices, c.terrain.vertices)


def test_a_straight_bridge_has_a_straight_axis():
    bridge = build_bridge(apply_overrides(PRESETS["demo"], ["radius=inf", "spans=2"]))
    points = bridge.alignment.points[:, :2]
    direction = (points[-1] - points[0]) / np.linalg.norm(points[-1] - points[0])
    off = (points - points[0]) @ np.array([-direction[1], direction[0]])
    assert np.abs(off).max() < 1e-6
    assert bridge.counts()["pier"] == 1


def test_overrides_are_parsed_with_the_field_types():
    params = apply_overrides(PRESETS["demo"], ["radius=500", "spans=5", "pier_shape=circular", "pier-width=4"])
    assert params.radius == 500.0 and params.spans == 5 and isinstance(params.spans, int)
    assert params.pier_shape == "circular" and params.pier_width == 4.0
    assert params.span_length == PRESETS["demo"].span_length


def test_an_unknown_or_unreadable_override_raises_a_parameter_error_naming_it():
    with pytest.raises(ParameterError, match="'colour'"):
        apply_overrides(PRESETS["demo"], ["colour=red"])
    with pytest.raises(ParameterError, match=r"spans: expected an integer"):
        apply_overrides(PRESETS["demo"], ["spans=2.5"])
    with pytest.raises(ParameterError, match="key=value"):
        apply_overrides(PRESETS["demo"], ["radius"])


def test_impossible_parameters_raise_a_parameter_error_naming_the_field():
    with pytest.raises(ParameterError, match="'spans'"):
        BridgeParams(spans=0)
    with pytest.raises(ParameterError, match="'pier_shape'"):
        BridgeParams(pier_shape="hexagonal")
    with pytest.raises(ParameterError, match="'drain_pipe_offset'"):
        BridgeParams(drain_pipe_offset=1.0)
    with pytest.raises(ParameterError, match="'radius'"):
        BridgeParams(radius=20.0)
    with pytest.raises(ParameterError, match="preset"):
        preset("suspension")


@pytest.mark.parametrize("name", list(PRESETS))
def test_every_support_carries_two_bearings_under_the_webs(name, demo, skewed, curved):
    bridge = {"demo": demo, "skewed": skewed, "curved-350": curved}[name]
    p = bridge.params
    frame = bridge.frame()
    centres = frame.to_sth(np.array([b.vertices.mean(axis=0) for b in bridge.of_class("bearing")]))
    assert len(centres) == 2 * len(bridge.support_stations)
    left, right = centres[0::2], centres[1::2]
    reach = p.bottom_width / 2 - p.web_thickness + 0.1 - p.bearing_size / 2  # 10 cm under a web
    assert np.all(left[:, 1] < -reach) and np.all(right[:, 1] > reach)
    assert np.all(np.abs(centres[:, 1]) < p.bottom_width / 2)
    assert np.all(np.diff(centres[0::2, 0]) > 0)  # numbered along the stations
