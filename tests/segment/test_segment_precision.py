"""Matches stay on the element: small elements beside look-alikes, filled faces, the
bridge's extent along the axis."""

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))

from synthetic import GIRDER, GUARD_LEFT, outline_points  # noqa: E402

from dataclasses import replace

from bridgetwin.axis import axis_frame
from bridgetwin.core.types import PointCloud, SectionImage, Template
from bridgetwin.segment.config import InstanceConfig, MatchConfig, SectionConfig, SegmentConfig
from bridgetwin.segment.match import is_small, match_section, offset_allowed, outline, prepare_section, variants
from bridgetwin.segment.instances import number_instances
from bridgetwin.segment.objects import _in_extent, deck_extent, segment_cloud
from bridgetwin.segment.sections import cross_sections


def _support_scene(bearing: bool, girder_row: int = 20) -> np.ndarray:
    """(60, 80) section: a girder soffit line, a pier (two walls and a top) and, when
    ``bearing``, a 6 x 5 pixel bearing outline between them."""
    image = np.zeros((60, 80), np.uint8)
    image[girder_row, 5:75] = 255  # girder soffit
    image[26, 30:50] = 255  # pier top
    image[26:58, 30] = image[26:58, 49] = 255  # pier walls
    if bearing:
        image[20:26, 34] = image[20:26, 39] = 255
        image[25, 34:40] = 255
    return image


def _bearing_template() -> Template:
    image = _support_scene(True)[12:36, 24:56].copy()
    mask = np.zeros(image.shape, bool)
    mask[8:14, 10:16] = True  # the bearing, rows 20-25 and columns 34-39 of the scene
    return Template(image, mask, "bearing", 0.1, name="bearing", expected_count=1)


def _matches(image, template, config=SegmentConfig()):
    found = variants(template, 0.1, config)
    section = prepare_section(image, max(template.image.shape), config.blur_pixels, config.pixels(config.match.support_reach))
    view = SectionImage(image, 0.1, 0.0, 0.0, 0.0, 1.0)
    return match_section(section, view, 0, found, config)


def test_a_small_element_is_found_in_its_context_and_not_where_only_its_context_is():
    template = _bearing_template()
    assert is_small(template.mask)
    (match,) = _matches(_support_scene(True), template)
    assert (match.row, match.col) == (12, 24)
    # the girder soffit and the pier are where they belong, the bearing is missing
    for girder_row in (19, 20, 21):
        assert _matches(_support_scene(False, girder_row), template) == []


def test_a_single_element_is_looked_for_near_its_design_offset_not_at_a_look_alike():
    template = _bearing_template()
    image = np.zeros((60, 200), np.uint8)
    image[:, 120:200] = _support_scene(True)  # the look-alike 12-20 m to the right
    anchored = replace(template, anchor=(2.4, 0.0))  # designed 2.4 m right of the image edge
    assert _matches(image, anchored) == []
    assert len(_matches(image, anchored, SegmentConfig(match=MatchConfig(offset_reach=None)))) == 1
    view = SectionImage(image, 0.1, 0.0, 0.0, 0.0, 1.0)
    mirrored = replace(template, anchor=(-17.6, 0.0))  # its mirror image across the axis is there
    allowed = offset_allowed(view, 0, mirrored, 32, 2.0)
    assert allowed[144] and not allowed[100] and not allowed[:50].any()
    assert len(_matches(image, mirrored)) == 1


def test_a_filled_face_outlines_as_its_border_despite_scan_holes():
    rng = np.random.default_rng(3)
    image = np.zeros((40, 60), np.uint8)
    image[10:30, 10:50] = 255
    rows, cols = np.mgrid[12:28:3, 12:48:3]  # isolated missing pixels inside the face
    pick = rng.random(rows.shape) < 0.7
    image[rows[pick] + rng.integers(0, 2, pick.sum()), cols[pick] + rng.integers(0, 2, pick.sum())] = 0
    edges = outline(image) > 0
    border = np.zeros_like(edges)
    border[10:30, 10:50] = True
    border[11:29, 11:49] = False
    assert (edges == border).all()


def test_clutter_beyond_the_bridge_ends_is_not_matched(straight_bridge, templates):
    cloud, axis = straight_bridge
    frame = axis_frame(axis)
    # a guardrail look-alike (a wall with a fence) 8-12 m before the start of the deck
    th = np.concatenate([outline_points(GUARD_LEFT, 0.08), outline_points(GIRDER, 0.08)])
    th = th[th[:, 0] < -4.5]
    s = np.repeat(np.arange(-12.0, -8.0, 0.25), len(th))
    fence = np.column_stack([s, np.tile(th[:, 0], 16), np.tile(th[:, 1], 16)])
    vegetation = {v: k for k, v in cloud.classes.items()}["vegetation"]
    xyz = np.concatenate([cloud.xyz, frame.from_sth(fence)])
    label = np.concatenate([cloud.label, np.full(len(fence), vegetation, np.uint8)])
    instance = np.concatenate([cloud.instance, np.zeros(len(fence), np.int32)])
    cluttered = PointCloud(xyz, label=label, instance=instance, classes=cloud.classes)
    def structure(result) -> np.ndarray:  # its foot on the terrain is labeled ground
        ground = {v: k for k, v in result.cloud.classes.items()}["ground"]
        return ~np.isin(result.cloud.label[len(cloud):], (0, ground))

    result = segment_cloud(cluttered, templates, axis)
    assert not structure(result).any()
    # without the extent, the guardrail look-alike is still no guardrail: no deck carries it
    unbounded = segment_cloud(cluttered, templates, axis, SegmentConfig(section=SectionConfig(extent_margin=None)))
    assert not structure(unbounded).any()
    loose = segment_cloud(cluttered, templates, axis, SegmentConfig(section=SectionConfig(extent_margin=None), match=MatchConfig(carried_classes=())))
    assert structure(loose).mean() > 0.3  # the look-alike does match


def test_the_deck_extent_spans_the_deck_and_bounds_the_matched_sections(straight_bridge):
    cloud, axis = straight_bridge
    sth = axis_frame(axis).to_sth(cloud.xyz)
    lo, hi = deck_extent(sth, SegmentConfig())
    assert abs(lo - 0.0) < 0.5 and abs(hi - 60.0) < 0.5  # ground runs 5 m beyond both ends
    # a deck scanned in pieces counts whole along the axis that follows it
    pieces = sth[(sth[:, 0] < 20.0) | (sth[:, 2] < -1.0)]
    assert deck_extent(pieces, SegmentConfig())[1] < 21.0
    lo, hi = deck_extent(pieces, SegmentConfig(), (0.0, 60.0))
    assert lo < 0.5 and hi == 60.0
    slicing = cross_sections(sth, 1.0, SegmentConfig())
    keep = _in_extent(slicing, (lo, hi), SegmentConfig(section=SectionConfig(extent_margin=2.0)))
    assert keep[(slicing.centres > lo) & (slicing.centres < hi)].all()
    assert not keep[(slicing.centres < lo - 3.0) | (slicing.centres > hi + 3.0)].any()


def test_fragments_of_one_element_join_one_instance_and_separate_elements_stay_apart():
    rng = np.random.default_rng(5)

    def blob(s0, s1, t, h, n=400):
        return np.column_stack([rng.uniform(s0, s1, n), rng.normal(t, 0.05, n), rng.normal(h, 0.05, n)])

    pipe = [blob(0, 10, -6.0, -0.8), blob(13, 30, -6.0, -0.8)]  # a 3 m hole in the scan
    piers = [blob(19, 21, 0.0, -8.0), blob(49, 51, 0.0, -8.0)]
    bearings = [blob(19.7, 20.3, -2.0, -3.0), blob(19.7, 20.3, 2.0, -3.0)]
    sth = np.concatenate([*pipe, *piers, *bearings])
    label = np.repeat(np.array([8, 8, 2, 2, 3, 3], np.uint8), 400)
    classes = {2: "pier", 3: "bearing", 8: "drain_pipe"}
    instance, infos = number_instances(sth, label, classes, SegmentConfig())
    count = {name: sum(i.class_name == name for i in infos) for name in classes.values()}
    assert count == {"drain_pipe": 1, "pier": 2, "bearing": 2}
    assert len(np.unique(instance[label == 8])) == 1
    apart = number_instances(sth, label, classes, SegmentConfig(instance=InstanceConfig(instance_merge_gap=1.0, instance_hole_ratio=0.1, instance_along_ratio=1e3, instance_continuous=False)))[1]
    assert sum(i.class_name == "drain_pipe" for i in apart) == 2


def _pipe_scene(shift: int) -> np.ndarray:
    """(50, 70) section: a deck line, a cantilever soffit with cross-beams between them,
    and a 3 x 3 pixel pipe under the soffit, ``shift`` pixels right of its design place."""
    image = np.zeros((50, 70), np.uint8)
    image[10, 5:65] = 255  # cantilever soffit
    image[4, 5:65] = 255  # deck surface
    for col in (20, 24, 36, 40):
        image[4:10, col] = 255  # cross-beams: they fix the template's place along the soffit
    image[11:14, 30 + shift : 33 + shift] = 255
    return image


def test_a_small_match_settles_where_its_own_outline_is():
    image = _pipe_scene(0)[2:20, 18:46].copy()
    mask = np.zeros(image.shape, bool)
    mask[9:12, 12:15] = True  # the pipe at rows 11-13, columns 30-32 of the scene
    template = Template(image, mask, "drain_pipe", 0.1, name="pipe", expected_count=1)
    assert is_small(mask)
    scene = _pipe_scene(1)  # built 10 cm off its design place
    (still,) = _matches(scene, template, SegmentConfig(match=MatchConfig(refine_reach=0)))
    assert (still.row, still.col) == (2, 18)  # the context holds the whole template in place
    (match,) = _matches(scene, template)
    assert (match.row, match.col) == (2, 19)
    labeled = np.zeros(scene.shape, bool)
    labeled[match.row : match.row + mask.shape[0], match.col : match.col + mask.shape[1]] = match.mask
    # the pipe where it is (its top row, touching the soffit, is left to the soffit)
    assert labeled[12:14, 31:34].all() and not labeled[:, 30].any()


def test_the_rotation_search_leaves_deck_wide_elements_square_to_the_section():
    image = np.zeros((20, 140), np.uint8)
    image[5, 5:135] = image[15, 5:135] = 255
    wide = np.zeros(image.shape, bool)
    wide[4:17, 5:135] = True  # 13 m across, like a girder
    narrow = np.zeros(image.shape, bool)
    narrow[4:17, 60:80] = True  # 2 m, like a pier
    config = SegmentConfig(match=MatchConfig(search=True))
    assert len(variants(Template(image, wide, "box_girder", 0.1), 0.1, config)) == 1
    assert len(variants(Template(image, narrow, "pier", 0.1), 0.1, config)) > 1


def test_a_bearing_seen_by_a_few_dozen_points_is_still_an_instance_but_a_speck_of_pier_is_not():
    rng = np.random.default_rng(6)

    def blob(s, t, h, n):
        return np.column_stack([rng.normal(s, 0.1, n), rng.normal(t, 0.05, n), rng.normal(h, 0.05, n)])

    sth = np.concatenate([blob(20, -3.4, -3.2, 30), blob(20, 3.4, -3.2, 25), blob(20, 0, -8, 400), blob(60, 0, -8, 30)])
    label = np.repeat(np.array([3, 3, 2, 2], np.uint8), [30, 25, 400, 30])
    classes = {2: "pier", 3: "bearing"}
    small = np.zeros(256, bool)
    small[3] = True
    instance, infos = number_instances(sth, label, classes, SegmentConfig(), small)
    assert sorted(i.class_name for i in infos) == ["bearing", "bearing", "pier"]
    assert (instance[label == 3] > 0).all() and (instance[-30:] == 0).all()  # the 30-point pier speck has none
    without = number_instances(sth, label, classes, SegmentConfig())[1]
    assert [i.class_name for i in without] == ["pier"]
