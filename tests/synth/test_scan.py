"""Simulated laser scans of a small box-girder bridge with known geometry."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
import trimesh
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from bridgetwin.core.errors import ParameterError
from bridgetwin.core.types import Alignment, ElementMesh
from bridgetwin.synth.bridge import SynthBridge
from bridgetwin.synth.coverage import class_coverage, surface_coverage
from bridgetwin.synth.scan import (
    ScanConfig,
    add_range_noise,
    sample_surface,
    scan_stations,
    simulate_scan,
)

ORIGIN = np.array([2_600_000.0, 1_200_000.0, 400.0])
LENGTH = 60.0
PIER_HEIGHT = 10.0
GIRDER = dict(centre=np.array([LENGTH / 2, 0.0, PIER_HEIGHT + 1.5]), outer=(LENGTH, 8.0, 3.0),
              inner=(LENGTH - 1.0, 6.0, 2.0))
PIER_X = (LENGTH / 3, 2 * LENGTH / 3)
PIER_SIZE = (1.5, 3.0)


def _box(centre, extents, class_name, instance) -> ElementMesh:
    mesh = trimesh.creation.box(extents=extents)
    return ElementMesh(mesh.vertices + centre + ORIGIN, mesh.faces, class_name, instance)


def small_bridge() -> SynthBridge:
    """A hollow box girder on two piers, pavement and two guardrails, over flat ground."""
    outer = trimesh.creation.box(extents=GIRDER["outer"])
    inner = trimesh.creation.box(extents=GIRDER["inner"])
    vertices = np.vstack([outer.vertices, inner.vertices]) + GIRDER["centre"] + ORIGIN
    faces = np.vstack([outer.faces, inner.faces[:, ::-1] + len(outer.vertices)])
    girder = ElementMesh(vertices, faces, "box_girder", 1)
    top = PIER_HEIGHT + 3.0
    piers = [_box((x, 0, PIER_HEIGHT / 2), (*PIER_SIZE, PIER_HEIGHT), "pier", i + 1)
             for i, x in enumerate(PIER_X)]
    pavement = _box((LENGTH / 2, 0, top + 0.05), (LENGTH, 7.0, 0.1), "pavement", 1)
    rails = [_box((LENGTH / 2, side * 3.8, top + 0.5), (LENGTH, 0.2, 1.0), "guardrail", i + 1)
             for i, side in enumerate((-1, 1))]
    xs, ys = np.arange(-40, LENGTH + 41, 5.0), np.arange(-40, 41, 5.0)
    gx, gy = np.meshgrid(xs, ys, indexing="ij")
    ground_vertices = np.column_stack([gx.ravel(), gy.ravel(), np.zeros(gx.size)]) + ORIGIN
    index = np.arange(gx.size).reshape(gx.shape)
    a, b = index[:-1, :-1].ravel(), index[1:, :-1].ravel()
    c, d = index[1:, 1:].ravel(), index[:-1, 1:].ravel()
    ground_faces = np.vstack([np.column_stack([a, b, c]), np.column_stack([a, c, d])])
    terrain = ElementMesh(ground_vertices, ground_faces, "ground", 1)
    axis = Alignment(np.array([[0, 0, top + 0.1], [LENGTH, 0, top + 0.1]]) + ORIGIN)
    return SynthBridge(params=None, alignment=axis, elements=(girder, *piers, pavement, *rails),
                       terrain=terrain)


CONFIG = ScanConfig(spacing=0.15, ground_station_spacing=20.0, under_station_spacing=20.0,
                    deck_station_spacing=30.0, ground_margin=8.0, vegetation_per_100m=8.0,
                    seed=7)


@pytest.fixture(scope="module")
def bridge() -> SynthBridge:
    return small_bridge()


@pytest.fixture(scope="module")
def cloud(bridge):
    return simulate_scan(bridge, CONFIG)


def _points_of(cloud, name, instance=None):
    key = {v: k for k, v in cloud.classes.items()}[name]
    mask = cloud.label == key
    if instance is not None:
        mask &= cloud.instance == instance
    return cloud.xyz[mask] - ORIGIN


def _distance_to(mesh: ElementMesh, points: np.ndarray) -> np.ndarray:
    local = trimesh.Trimesh(mesh.vertices - ORIGIN, mesh.faces, process=False)
    return trimesh.proximity.closest_point(local, points)[1]


def test_the_scan_holds_every_class_with_labels_instances_and_intensity(cloud):
    names = {cloud.classes[k] for k in np.unique(cloud.label)}
    assert {"box_girder", "pier", "pavement", "guardrail", "ground", "vegetation"} <= names
    assert set(np.unique(cloud.instance[cloud.label == 2])) == {1, 2}  # both piers
    assert cloud.intensity is not None and cloud.intensity.std() > 0
    assert cloud.crs == "EPSG:2056"
    assert np.abs(cloud.xyz - ORIGIN).max() < 200  # back in the project CRS


def test_the_inner_faces_of_the_hollow_box_girder_are_never_scanned(cloud):
    local = _points_of(cloud, "box_girder") - GIRDER["centre"]
    half_outer = np.array(GIRDER["outer"]) / 2
    # distance inside the outer box: smallest gap to an outer face
    depth = (half_outer - np.abs(local)).min(axis=1)
    assert len(local) > 1000
    assert depth.max() < 0.03  # inner walls are 0.5 m inside


def test_faces_in_contact_with_another_element_are_not_scanned(cloud):
    for instance, x in enumerate(PIER_X, start=1):
        local = _points_of(cloud, "pier", instance)
        on_top = ((np.abs(local[:, 0] - x) < PIER_SIZE[0] / 2 - 0.05)
                  & (np.abs(local[:, 1]) < PIER_SIZE[1] / 2 - 0.05)
                  & (local[:, 2] > PIER_HEIGHT - 0.05))
        assert len(local) > 500
        assert not on_top.any()


def test_every_point_lies_on_its_own_elements_surface_within_the_noise(bridge, cloud):
    rng = np.random.default_rng(1)
    noise = CONFIG.sigma(CONFIG.max_range)
    meshes = [*bridge.elements, bridge.terrain]
    for mesh in meshes:
        points = _points_of(cloud, mesh.class_name, mesh.instance)
        points = points[rng.choice(len(points), min(len(points), 400), replace=False)]
        own = _distance_to(mesh, points)
        assert np.quantile(own, 0.999) < 5 * noise, mesh.name
        others = np.min([_distance_to(other, points) for other in meshes if other is not mesh], axis=0)
        # where two elements touch, a point may be as close to both
        assert (own <= others + 3 * noise).all(), mesh.name


def test_noise_along_the_ray_grows_with_range():
    config = ScanConfig(noise_a=0.002, noise_b=0.0001)
    rng = np.random.default_rng(3)
    for distance in (10.0, 250.0):
        stations = np.zeros((20000, 3))
        exact = np.tile([distance, 0.0, 0.0], (20000, 1))
        noisy, ranges, direction = add_range_noise(exact, stations, config, rng)
        error = noisy - exact
        assert np.allclose(error[:, 1:], 0.0)  # only along the ray
        assert np.allclose(ranges, distance) and np.allclose(direction[:, 0], 1.0)
        assert error[:, 0].std() == pytest.approx(0.002 + 0.0001 * distance, rel=0.05)


def test_no_point_is_farther_than_the_maximum_range_from_every_station(bridge):
    sparse = replace(CONFIG, ground_station_spacing=60.0, under_station_spacing=0.0,
                     deck_station_spacing=0.0, vegetation_per_100m=0.0)
    stations = scan_stations(bridge, sparse)
    full = simulate_scan(bridge, sparse)
    assert cKDTree(stations).query(full.xyz)[0].max() > 25.0
    short = simulate_scan(bridge, replace(sparse, max_range=20.0))
    assert len(short) < len(full)
    assert cKDTree(stations).query(short.xyz)[0].max() <= 20.0 + 5 * sparse.sigma(20.0)


def test_stations_stand_on_the_ground_and_deck_outside_every_element(bridge):
    stations = scan_stations(bridge, CONFIG) - ORIGIN
    heights = np.round(stations[:, 2] - CONFIG.scanner_height, 3)
    assert set(heights) <= {0.0, PIER_HEIGHT + 3.1}  # the ground, the pavement top
    assert (heights == 0.0).sum() >= 8 and (heights > 0).sum() >= 2
    for x in PIER_X:  # under-deck stations keep clear of the piers
        near = np.abs(stations[:, 1]) < 2
        assert (np.abs(stations[near, 0] - x) > PIER_SIZE[0] / 2 + CONFIG.station_clearance - 0.01).all()


def test_the_same_seed_gives_the_same_cloud_and_another_seed_another(bridge, cloud):
    again = simulate_scan(bridge, CONFIG)
    assert np.array_equal(again.xyz, cloud.xyz)
    assert np.array_equal(again.label, cloud.label) and np.array_equal(again.intensity, cloud.intensity)
    other = simulate_scan(bridge, replace(CONFIG, seed=8))
    assert len(other) != len(cloud) or not np.array_equal(other.xyz, cloud.xyz)


@pytest.mark.parametrize("mode", ["run", "blob"])
def test_incompleteness_removes_the_asked_share_of_chosen_elements_in_one_piece(bridge, cloud, mode):
    config = replace(CONFIG, incomplete=0.3, incomplete_classes=("pier", "guardrail"), incomplete_mode=mode)
    partial = simulate_scan(bridge, config)
    for name in ("pier", "guardrail"):
        for instance in (1, 2):
            before = len(_points_of(cloud, name, instance))
            after = len(_points_of(partial, name, instance))
            assert after == before - round(0.3 * before)
    assert len(_points_of(partial, "box_girder")) == len(_points_of(cloud, "box_girder"))
    assert len(_points_of(partial, "ground")) == len(_points_of(cloud, "ground"))
    for instance in (1, 2):
        key = {v: k for k, v in cloud.classes.items()}["pier"]
        full_mask = (cloud.label == key) & (cloud.instance == instance)
        left_mask = (partial.label == key) & (partial.instance == instance)
        full = cloud.xyz[full_mask] - ORIGIN
        present = cKDTree(partial.xyz[left_mask] - ORIGIN).query(full)[0] < 1e-9
        lost = full[~present]
        graph = cKDTree(lost).sparse_distance_matrix(cKDTree(lost), 3 * CONFIG.spacing)
        pieces, _ = connected_components(graph, directed=False)
        assert pieces == 1
        if mode == "run":  # a slab across the pier (its longest axis is vertical)
            low, high = np.quantile(lost[:, 2], [0.25, 0.75])
            kept = full[present]
            assert not ((kept[:, 2] > low) & (kept[:, 2] < high)).any()


def test_the_scan_covers_outer_faces_but_not_the_inside_of_the_girder(bridge, cloud):
    coverage = surface_coverage(bridge, cloud, spacing=CONFIG.spacing, sample_spacing=0.3)
    outer, inner = np.array(GIRDER["outer"]), np.array(GIRDER["inner"])
    def area(e):
        return 2 * (e[0] * e[1] + e[0] * e[2] + e[1] * e[2])
    assert coverage[("box_girder", 1)] < area(outer) / (area(outer) + area(inner))
    assert coverage[("box_girder", 1)] > 0.25
    # a pier's four sides are seen; of its top and bottom (in contact with the girder and
    # the ground) only a band within the search radius of the side points counts
    radius = 2 * CONFIG.spacing
    (w, d), h = PIER_SIZE, PIER_HEIGHT
    total = 2 * (w + d) * h + 2 * w * d
    hidden = 2 * (w - 2 * radius) * (d - 2 * radius)
    for instance in (1, 2):
        assert 0.85 < coverage[("pier", instance)] <= 1 - hidden / total + 0.01
    per_class = class_coverage(bridge, coverage)
    assert per_class["pier"].instances == 2
    assert per_class["pier"].min <= per_class["pier"].mean <= 1.0


def test_the_grid_sampler_puts_one_point_per_spacing_squared(rng):
    mesh = trimesh.creation.box(extents=(4.0, 3.0, 2.0))
    points, face = sample_surface(mesh.vertices, mesh.faces, 0.05, rng)
    assert len(points) == pytest.approx(mesh.area / 0.05**2, rel=0.02)
    assert trimesh.proximity.closest_point(mesh, points[:2000])[1].max() < 1e-9
    nearest = cKDTree(points).query(points, k=2)[0][:, 1]
    assert np.median(nearest) == pytest.approx(0.05, rel=0.2)
    assert face.max() < len(mesh.faces)


@pytest.mark.parametrize(
    "field, value",
    [("spacing", 0.0), ("max_range", -1.0), ("incomplete", 1.0), ("max_incidence_deg", 95.0),
     ("incomplete_mode", "holes"), ("stations_per_point", 0)],
)
def test_a_bad_setting_names_its_field(field, value):
    with pytest.raises(ParameterError, match=field):
        ScanConfig(**{field: value})


def test_the_hidden_bottom_of_the_thin_pavement_does_not_count_as_seen(bridge, cloud):
    coverage = surface_coverage(bridge, cloud, spacing=CONFIG.spacing, sample_spacing=0.3)
    # top seen from the deck stations, bottom lies on the girder: at most half plus edges
    length, width, thickness = LENGTH, 7.0, 0.1
    top = length * width
    total = 2 * top + 2 * thickness * (length + width)
    assert coverage[("pavement", 1)] <= (top + 2 * thickness * (length + width)) / total + 0.01
    assert coverage[("pavement", 1)] > 0.3


def test_plants_hide_the_ground_behind_and_under_them(bridge):
    bare = simulate_scan(bridge, replace(CONFIG, vegetation_per_100m=0.0))
    planted = simulate_scan(bridge, replace(CONFIG, vegetation_per_100m=80.0))
    assert len(_points_of(bare, "vegetation")) == 0
    plants = np.unique(planted.instance[planted.label == 10])
    assert len(plants) >= 20
    # plants only cast shadows (the ground is sampled alike): sampling alone moves the
    # count by about 0.5 %
    assert len(_points_of(planted, "ground")) < 0.97 * len(_points_of(bare, "ground"))


def test_ground_points_stay_near_the_bridge(bridge, cloud):
    ground = _points_of(cloud, "ground")
    # the bridge spans x in [0, LENGTH], |y| <= 4 in plan; margin 8 m (+ 0.5 m raster)
    dx = np.maximum(np.maximum(-ground[:, 0], ground[:, 0] - LENGTH), 0)
    dy = np.maximum(np.abs(ground[:, 1]) - 4.0, 0)
    assert np.hypot(dx, dy).max() <= CONFIG.ground_margin + 0.75
    assert np.hypot(dx, dy).max() > CONFIG.ground_margin - 1.0


def test_a_coarse_scan_of_the_demo_preset_labels_points_with_the_element_they_lie_on():
    from bridgetwin.synth.bridge import build_bridge
    from bridgetwin.synth.params import preset

    demo = build_bridge(preset("demo"))
    config = ScanConfig(spacing=0.3, seed=2)
    scan = simulate_scan(demo, config)
    origin = scan.origin
    ids = {v: k for k, v in scan.classes.items()}
    meshes = [trimesh.Trimesh(m.vertices - origin, m.faces, process=False)
              for m in (*demo.elements, demo.terrain)]
    keys = [(ids[m.class_name], m.instance) for m in (*demo.elements, demo.terrain)]
    rng = np.random.default_rng(5)
    pick = rng.choice(len(scan), 600, replace=False)
    points = scan.xyz[pick] - origin
    distance = np.stack([trimesh.proximity.closest_point(m, points)[1] for m in meshes], axis=1)
    vegetation = scan.label[pick] == ids["vegetation"]
    own = np.array([keys.index((int(c), int(i))) if not v else -1
                    for c, i, v in zip(scan.label[pick], scan.instance[pick], vegetation)])
    rows = np.flatnonzero(~vegetation)
    own_distance = distance[rows, own[rows]]
    noise = config.sigma(config.max_range)
    assert np.quantile(own_distance, 0.999) < 5 * noise
    assert (own_distance <= distance[rows].min(axis=1) + 3 * noise).all()
    counts = {scan.classes[k]: int((scan.label == k).sum()) for k in np.unique(scan.label)}
    assert {"box_girder", "pier", "guardrail", "pavement", "road_divider", "ground"} <= set(counts)
