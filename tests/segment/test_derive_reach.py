"""A section labeled at a back wall: the wing walls behind it are taken too, each from the
slice nearest the station that holds its section, not from one that only grazes it."""

import numpy as np

from bridgetwin.core.types import Alignment, PointCloud
from bridgetwin.segment.config import MatchConfig, SegmentConfig
from bridgetwin.segment.objects import segment_cloud
from bridgetwin.segment.templates import DeriveConfig, derive_templates


def _plane(s0, s1, t0, t1, h0, h1, step=0.05):
    """Points on an axis-aligned rectangle (one of the three ranges is a single value)."""
    axes = [np.arange(a, b + 1e-9, step) if b > a else np.array([a]) for a, b in ((s0, s1), (t0, t1), (h0, h1))]
    grid = np.meshgrid(*axes, indexing="ij")
    return np.column_stack([g.ravel() for g in grid])


def _abutment_cloud(deck_from=0.5, wall_top=-0.3, approach=False):
    """Deck top at h = 0 from s = ``deck_from`` on, resting on a back wall s 0-1.5 across
    t = -4.8..4.8 (its two faces and its top at h = ``wall_top``); wing walls at t = +-5
    from s = -6 to 0, h = -3.5..0; with ``approach`` an approach slab's top at h = 0
    before the wall. Axis along x."""
    parts = {
        1: [_plane(deck_from, 12.0, -5.0, 5.0, 0.0, 0.0)],
        2: [_plane(0.0, 0.0, -4.8, 4.8, -3.5, wall_top), _plane(1.5, 1.5, -4.8, 4.8, -3.5, wall_top),
            _plane(0.0, 1.5, -4.8, 4.8, wall_top, wall_top)],
        3: [_plane(-6.0, 0.0, t, t, -3.5, -0.3) for t in (-5.0, 5.0)],
        4: [_plane(-6.0, -0.05, -4.8, 4.8, 0.0, 0.0)] if approach else [],
    }
    parts = {k: v for k, v in parts.items() if v}
    xyz = np.vstack([np.vstack(p) for p in parts.values()])
    label = np.concatenate([np.full(sum(len(q) for q in p), k, np.uint8) for k, p in parts.items()])
    # (s, t, h) -> (x, y, z) for an axis along +x at z = 0: t is to the right, y = -t
    cloud = PointCloud(np.column_stack([xyz[:, 0], -xyz[:, 1], xyz[:, 2]]), label=label,
                       classes={1: "deck_slab", 2: "back_wall", 3: "wing_wall", 4: "approach_slab"}, source="abutment.laz")
    return cloud, Alignment(np.array([[-20.0, 0.0, 0.0], [20.0, 0.0, 0.0]]))


def test_wing_walls_behind_the_back_wall_station_get_whole_templates():
    cloud, axis = _abutment_cloud()
    templates = derive_templates(cloud, axis, 21.0, DeriveConfig())
    walls = [t for t in templates if t.class_name == "wing_wall"]
    # each side's wall (and, a slice farther back where the deck above has ended, its
    # look there: a variant)
    sides = {np.sign(t.anchor[0] + t.mask.shape[1] * t.pixel_size / 2) for t in walls}
    assert sides == {-1.0, 1.0}
    for wall in walls:
        assert np.ptp(np.flatnonzero(wall.mask.any(axis=0))) * wall.pixel_size < 1.0  # one side only
        rows = np.flatnonzero(wall.mask.any(axis=1))
        assert (rows[-1] - rows[0] + 1) * wall.pixel_size > 0.8 * 3.2  # its whole height
    assert {t.class_name for t in templates} == {"deck_slab", "back_wall", "wing_wall"}


def test_a_wall_across_the_axis_carries_how_deep_its_top_is_along_it_and_a_wall_along_it_does_not():
    cloud, axis = _abutment_cloud(deck_from=1.5, wall_top=0.0, approach=True)  # the wall's top is the road's
    templates = derive_templates(cloud, axis, 21.0, DeriveConfig())
    for depth in ({t.class_name: t.depth for t in templates}, {t.class_name: t.top_depth for t in templates}):
        assert abs(depth["back_wall"] - 1.5) < 0.1
        assert depth["wing_wall"] is None and depth["deck_slab"] is None


def test_a_wall_seen_only_from_the_front_carries_no_depth_and_its_template_reads_back(tmp_path):
    from bridgetwin.io.templates import read_template, write_template

    cloud, axis = _abutment_cloud(deck_from=1.5, wall_top=0.0, approach=True)
    keep = (cloud.label != 2) | (cloud.xyz[:, 0] > 1.49)  # of the wall, only its face at s = 1.5
    cloud = PointCloud(cloud.xyz[keep], label=cloud.label[keep], classes=cloud.classes, source=cloud.source)
    wall = next(t for t in derive_templates(cloud, axis, 21.0, DeriveConfig()) if t.class_name == "back_wall")
    assert wall.depth is None and wall.top_depth is None
    assert read_template(write_template(wall, tmp_path)).depth is None


def test_a_wall_whose_top_lies_below_the_road_carries_no_depth():
    cloud, axis = _abutment_cloud(deck_from=1.5, wall_top=-1.0, approach=True)  # a seat below the road
    wall = next(t for t in derive_templates(cloud, axis, 21.0, DeriveConfig()) if t.class_name == "back_wall")
    assert wall.top_depth is None and abs(wall.depth - 1.5) < 0.1


def test_without_reach_only_the_slice_at_the_station_counts():
    cloud, axis = _abutment_cloud()
    templates = derive_templates(cloud, axis, 21.0, DeriveConfig(reach=0.0))
    assert {t.class_name for t in templates} == {"deck_slab", "back_wall"}


def _segmented_walls(templates, cloud, axis):
    result = segment_cloud(PointCloud(cloud.xyz, source="scan.laz"), templates, axis,
                           SegmentConfig(match=MatchConfig(uncertain="accept")))
    names = np.array([result.cloud.classes.get(int(k), "") for k in range(256)], dtype=object)[result.cloud.label]
    left = (cloud.label == 3) & (cloud.xyz[:, 1] > 0)  # t = -y < 0
    right = (cloud.label == 3) & (cloud.xyz[:, 1] < 0)
    return float((names[left] == "wing_wall").mean()), float((names[right] == "wing_wall").mean())


def test_a_wing_wall_hidden_on_the_labeled_section_is_found_on_the_other_side_by_mirroring():
    cloud, axis = _abutment_cloud(deck_from=-6.0)  # the road goes on over the wing walls
    hidden = (cloud.label == 3) & (cloud.xyz[:, 1] > 0)  # the left wall: no points where labeled
    labeled = PointCloud(cloud.xyz[~hidden], label=cloud.label[~hidden], classes=cloud.classes, source="labeled.laz")
    found = {}
    for mirror in (False, True):
        templates = derive_templates(labeled, axis, 17.0, DeriveConfig(mirror=mirror))
        walls = [t for t in templates if t.class_name == "wing_wall"]
        assert walls and all(t.anchor[0] >= 0 for t in walls)  # the right wall's only
        found[mirror] = _segmented_walls(templates, cloud, axis)
    assert found[True][0] > 0.9 and found[True][1] > 0.9
    # without the mirror the right wall's template finds the hidden wall in a few sections
    # only (a thin wall's template ends a blank row below it, so it matches at all: 13 %)
    assert found[False][0] < 0.2 and found[False][1] > 0.9


def test_an_element_along_the_axis_covered_in_the_labeled_slice_gets_its_whole_section():
    cloud, axis = _abutment_cloud(deck_from=-6.0)
    s, t = cloud.xyz[:, 0] + 20.0, -cloud.xyz[:, 1]
    shadow = (cloud.label == 1) & (np.abs(s - 17.0) <= 0.6) & (t < 0)  # a car on the left half of the road
    shadowed = PointCloud(cloud.xyz[~shadow], label=cloud.label[~shadow], classes=cloud.classes, source="labeled.laz")
    (deck,) = [t for t in derive_templates(shadowed, axis, 17.0, DeriveConfig()) if t.class_name == "deck_slab"]
    cols = np.flatnonzero(deck.mask.any(axis=0))
    assert (cols[-1] - cols[0] + 1) * deck.pixel_size > 9.5  # the road's whole 10 m
    (narrow,) = [t for t in derive_templates(shadowed, axis, 17.0, DeriveConfig(reach=0.0)) if t.class_name == "deck_slab"]
    assert np.flatnonzero(narrow.mask.any(axis=0)).size * narrow.pixel_size < 6.0  # the slice alone: its right half
