"""Mirrored templates, the tie rule, metric parameters and the 3D refinements after the
pixel -> point mapping (ground removal, lines through small elements)."""

import numpy as np
import pytest

from bridgetwin.axis import axis_frame
from bridgetwin.core.errors import ParameterError
from bridgetwin.core.types import Alignment, PointCloud, Template
from bridgetwin.segment.config import GroundConfig, MatchConfig, SectionConfig, SplitConfig, SegmentConfig
from bridgetwin.segment.label import Claim, Source, claim_image
from bridgetwin.segment.match import Match, is_one_sided, sided_templates
from bridgetwin.segment.refine import ground_points, split_context, split_lines
from bridgetwin.segment.objects import segment_cloud
from bridgetwin.segment.sections import cross_sections
from synthetic import element_match

PX = 0.1
T0, H0 = -6.0, 3.0  # offset and height of the scene's top-left corner, metres
CLASSES = {0: "unlabeled", 1: "box_girder", 2: "pier", 3: "bearing"}


def _support_picture() -> np.ndarray:
    """(60, 120) class ids per pixel: a girder soffit with a thick web left of the left
    bearing and its mirror image right of the right one, a pier under both bearings."""
    picture = np.zeros((60, 120), np.uint8)
    picture[20, 5:115] = 1  # soffit
    picture[0:20, 29:32] = 1  # left web, 3 px thick
    picture[0:20, 88:91] = 1  # right web (the mirror of the left one)
    picture[26, 25:95] = 2  # pier top
    picture[26:58, 25] = picture[26:58, 94] = 2  # pier walls
    for c0 in (34, 80):  # bearing outlines, 6 x 5 px
        picture[21:26, c0] = picture[21:26, c0 + 5] = 3
        picture[25, c0 : c0 + 6] = 3
    return picture


def _cloud(picture: np.ndarray, rng, length: float = 3.0, per_pixel: int = 3):
    """The picture extruded along a straight axis: ``per_pixel`` random points in every
    labeled pixel of every 0.1 m of station. Returns the cloud and its alignment."""
    rows, cols = np.nonzero(picture)
    stations = np.arange(0.05, length, 0.1)
    n = len(rows) * per_pixel * len(stations)
    r = np.tile(np.repeat(rows, per_pixel), len(stations))
    c = np.tile(np.repeat(cols, per_pixel), len(stations))
    s = np.repeat(stations, len(rows) * per_pixel)
    t = T0 + (c + rng.uniform(0.1, 0.9, n)) * PX
    h = H0 - (r + rng.uniform(0.1, 0.9, n)) * PX
    alignment = Alignment(np.array([[0.0, 0.0, 0.0], [length, 0.0, 0.0]]))
    xyz = axis_frame(alignment).from_sth(np.column_stack([s, t, h]))
    label = picture[r, c]
    return PointCloud(xyz, label=label, classes=CLASSES), alignment


def _left_bearing_template(picture: np.ndarray) -> Template:
    window = (slice(12, 36), slice(24, 56))
    image = np.where(picture[window] > 0, 255, 0).astype(np.uint8)
    mask = picture[window] == 3
    return Template(image, mask, "bearing", PX, name="bearing", expected_count=2,
                    anchor=(T0 + 24 * PX, H0 - 12 * PX))


def _labeled(result, cloud, columns):
    """Share of the true bearing points in ``columns`` (slice of pixel columns) labeled bearing."""
    t = axis_frame(result.alignment).to_sth(cloud.xyz)[:, 1]
    col = np.floor((t - T0) / PX)
    inside = (cloud.label == 3) & (col >= columns.start) & (col < columns.stop)
    bearing = [k for k, v in result.cloud.classes.items() if v == "bearing"][0]
    return float((result.cloud.label[inside] == bearing).mean())


def test_a_one_sided_template_is_mirrored_with_its_anchor_and_half_its_count():
    template = _left_bearing_template(_support_picture())
    assert is_one_sided(template)
    own, mirrored = sided_templates(template)
    assert own.expected_count == mirrored.expected_count == 1
    assert np.array_equal(mirrored.image, template.image[:, ::-1])
    width = template.image.shape[1] * PX
    assert mirrored.anchor == pytest.approx((-(template.anchor[0] + width), template.anchor[1]))
    assert not is_one_sided(Template(template.image, template.mask, "bearing", PX, expected_count=1,
                                     anchor=template.anchor))
    across = Template(template.image, template.mask, "bearing", PX, expected_count=2, anchor=(-1.0, 0.0))
    assert sided_templates(across) == [across]  # a window across the axis is not one-sided


def test_the_mirror_of_a_left_bearing_template_finds_the_right_bearing(rng):
    picture = _support_picture()
    cloud, alignment = _cloud(picture, rng)
    template = _left_bearing_template(picture)
    config = SegmentConfig(section=SectionConfig(thickness=1.0), match=MatchConfig(uncertain="reject"))
    mirrored = segment_cloud(cloud, [template], alignment, config)
    plain = segment_cloud(cloud, [template], alignment, SegmentConfig(section=SectionConfig(thickness=1.0), match=MatchConfig(uncertain="reject", mirror=False)))
    left, right = slice(34, 40), slice(80, 86)
    assert _labeled(mirrored, cloud, left) > 0.9 and _labeled(mirrored, cloud, right) > 0.9
    assert all(m.status == "accepted" for m in mirrored.matches) and len(mirrored.matches) == 6
    assert _labeled(plain, cloud, left) > 0.9
    # the web is on the wrong side for the plain template: its right match stays uncertain
    assert _labeled(plain, cloud, right) < 0.1
    assert sorted({m.status for m in plain.matches}) == ["accepted", "uncertain"]


def _match(name, class_name, score, row, col, mask):
    return Claim(Match("cross", 0, name, class_name, score, row, col, mask, 0.0, 1.0, "accepted"), Source.OWN)


def test_the_smaller_mask_wins_a_close_tie_whatever_else_the_section_holds():
    girder = _match("g", "box_girder", 0.80, 0, 0, np.ones((10, 40), bool))
    pavement = _match("p", "pavement", 0.75, 0, 0, np.ones((2, 40), bool))
    huge = _match("a", "abutment", 0.60, 20, 0, np.ones((40, 80), bool))
    ids = {"box_girder": 1, "pavement": 7, "abutment": 4}
    alone = claim_image((60, 80), [girder, pavement], ids, 0, tie_margin=0.1).label
    crowded = claim_image((60, 80), [girder, pavement, huge], ids, 0, tie_margin=0.1).label
    assert (alone[0:2, 0:40] == 7).all() and (alone[2:10, 0:40] == 1).all()
    assert np.array_equal(alone[0:10], crowded[0:10])  # a large mask elsewhere changes nothing
    strict = claim_image((60, 80), [girder, pavement], ids, 0, tie_margin=0.0).label
    assert (strict[0:2, 0:40] == 1).all()  # without the margin the higher score wins


def test_lengths_are_metres_and_become_whole_pixels_of_any_pixel_size():
    fine, coarse = SegmentConfig(section=SectionConfig(pixel_size=0.05)), SegmentConfig(section=SectionConfig(pixel_size=0.10))
    assert fine.pixels(fine.match.element_reach) == 2 * coarse.pixels(coarse.match.element_reach) == 4
    assert fine.blur_pixels == pytest.approx(2 * coarse.blur_pixels)
    with pytest.raises(ParameterError, match="support_reach"):
        SegmentConfig(match=MatchConfig(support_reach=-0.1))
    with pytest.raises(ParameterError, match="ground_clearance"):
        SegmentConfig(ground=GroundConfig(ground_clearance=-1.0))


def test_the_terrain_takes_the_ground_by_a_pier_foot_but_not_the_wall_above_it_or_a_pier_top(rng):
    ground = np.column_stack([rng.uniform(0, 20, 20000), rng.uniform(-10, 10, 20000), rng.normal(0, 0.005, 20000)])
    ground = ground[~((np.abs(ground[:, 0] - 10) < 2) & (np.abs(ground[:, 1]) < 2))]  # under the pier
    z = rng.uniform(0, 8, 4000)
    wall = np.column_stack([np.full(4000, 8.0), rng.uniform(-2, 2, 4000), z])  # a pier face
    top = np.column_stack([rng.uniform(8, 12, 4000), rng.uniform(-2, 2, 4000), np.full(4000, 8.0)])
    sth = np.concatenate([ground, wall, top])
    on = ground_points(sth, np.ones(len(sth), bool), SegmentConfig())
    n_ground, n_wall = len(ground), len(wall)
    assert on[:n_ground].mean() > 0.99
    wall_on = on[n_ground : n_ground + n_wall]
    assert not wall_on[z > 0.15].any() and wall_on[z < 0.05].mean() > 0.9
    assert not on[n_ground + n_wall :].any()  # a pier top with nothing scanned under it is no terrain
    assert not ground_points(sth, np.zeros(len(sth), bool), SegmentConfig()).any()


def test_a_soffit_line_through_a_drain_pipe_mask_keeps_its_points(rng):
    # a soffit 5 mm under h = 0, a pipe of 0.1 m radius whose top is 3 cm under the soffit
    n = 6000
    soffit = np.column_stack([rng.uniform(0, 1, n), rng.uniform(-2, 2, n), rng.normal(-0.005, 0.002, n)])
    angle = rng.uniform(0, 2 * np.pi, 2000)
    pipe = np.column_stack([rng.uniform(0, 1, 2000), 0.1 * np.cos(angle), -0.135 + 0.1 * np.sin(angle)])
    sth = np.concatenate([soffit, pipe])
    config = SegmentConfig(section=SectionConfig(pixel_size=PX, thickness=1.0))
    slicing = cross_sections(sth, 1.0, config)
    image = slicing.images[0]
    row = int(np.floor((image.h0 + 0.005) / PX))  # the soffit's pixel row
    col = int(np.floor((-0.6 - image.t0) / PX))
    mask = np.zeros((4, 12), bool)
    mask[:, 4:8] = True  # the pipe mask, offsets -0.2 to 0.2, reaching up into the soffit row
    in_mask = (slicing.row >= row) & (slicing.row < row + 4) & (slicing.col >= col + 4) & (slicing.col < col + 8)
    label = np.where(np.arange(len(sth)) < n, 1, 0).astype(np.uint8)  # girder soffit, pipe unlabeled
    label[in_mask] = 8  # the pipe claims its mask's pixels
    context = split_context(slicing, sth[:, 1:], None, config)
    split_lines(context, label, element_match(mask, (row, col)), 8).apply(label)
    soffit_in_mask = in_mask[:n]
    assert soffit_in_mask.sum() > 200
    assert (label[:n][soffit_in_mask] == 1).mean() > 0.99  # the soffit's points went back
    assert (label[n:][in_mask[n:]] == 8).all()  # the pipe, 3 cm below the soffit, stays a pipe
    no_split = SegmentConfig(split=SplitConfig(line_tolerance=0.0))
    label[in_mask] = 8
    context = split_context(slicing, sth[:, 1:], None, no_split)
    split_lines(context, label, element_match(mask, (row, col)), 8).apply(label)
    assert (label[:n][soffit_in_mask] == 8).mean() > 0.99  # a zero tolerance leaves the pixels as they were
