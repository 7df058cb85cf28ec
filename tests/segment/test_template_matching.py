from dataclasses import replace

import numpy as np
import pytest

from bridgetwin.core.types import Template
from bridgetwin.segment.config import MatchConfig, SegmentConfig
from bridgetwin.segment.label import Claim, Source, claim_image
from bridgetwin.segment.match import Match, match_section, prepare_section, variants
from bridgetwin.core.types import SectionImage


def section_with_box(rng, shape=(80, 120), box=(30, 50, 12, 20)):
    image = np.zeros(shape, np.uint8)
    r, c, h, w = box
    image[r, c : c + w] = image[r + h - 1, c : c + w] = 255
    image[r : r + h, c] = image[r : r + h, c + w - 1] = 255
    image[70, :] = 255  # ground line
    noise = rng.random(shape) < 0.002
    image[noise] = 255
    return image


def matches_of(image, template, config=SegmentConfig()):
    found = variants(template, 0.1, config)
    section = prepare_section(image, max(template.image.shape), config.blur_pixels)
    view = SectionImage(image, 0.1, 0.0, 0.0, 0.0, 1.0)
    return match_section(section, view, 0, found, config)


def box_template(image, box=(30, 50, 12, 20), margin=3):
    r, c, h, w = box
    window = image[r - margin : r + h + margin, c - margin : c + w + margin].copy()
    mask = np.zeros(window.shape, bool)
    mask[margin : margin + h, margin : margin + w] = True
    return Template(window, mask, "pier", 0.1, name="box", expected_count=1)


def test_a_perfect_match_scores_one_at_the_planted_place(rng):
    image = section_with_box(rng)
    (match,) = matches_of(image, box_template(image))
    assert match.score > 0.999
    assert (match.row, match.col) == (27, 47)
    assert match.status == "accepted"


def test_no_match_where_the_element_is_absent(rng):
    image = section_with_box(rng)
    template = box_template(image)
    empty = np.zeros_like(image)
    empty[70, :] = 255
    assert matches_of(empty, template) == []


def test_several_matches_of_one_template_are_kept_apart_by_non_maximum_suppression(rng):
    image = section_with_box(rng)
    template = box_template(image)
    image[30:42, 90:110] = 0
    image[30, 90:110] = image[41, 90:110] = 255
    image[30:42, 90] = image[30:42, 109] = 255
    many = Template(template.image, template.mask, "pier", 0.1, name="box", expected_count=None)
    found = matches_of(image, many)
    assert sorted(m.col for m in found if m.score > 0.9) == [47, 87]


def test_a_rotated_element_is_found_only_with_the_rotation_search(rng):
    import cv2

    image = section_with_box(rng)
    template = box_template(image)
    rotated = np.zeros_like(image)
    matrix = cv2.getRotationMatrix2D((60.0, 36.0), 12.0, 1.0)
    rotated = cv2.warpAffine(image, matrix, (image.shape[1], image.shape[0]), flags=cv2.INTER_NEAREST)
    plain = [m.score for m in matches_of(rotated, template)]
    searched = matches_of(rotated, template, SegmentConfig(match=MatchConfig(search=True)))
    assert max(plain, default=0.0) < 0.75
    assert searched and searched[0].score > 0.75 and abs(searched[0].rotation - 10.0) <= 5.0


def test_a_pixel_claimed_by_two_templates_goes_to_the_higher_score():
    mask = np.ones((4, 4), bool)
    low = Match("cross", 0, "a", "pier", 0.6, 2, 2, mask, 0.0, 1.0, "uncertain")
    high = Match("cross", 0, "b", "bearing", 0.9, 4, 4, mask, 0.0, 1.0, "accepted")
    claims = [Claim(low, Source.OWN), Claim(high, Source.OWN)]
    won = claim_image((10, 10), claims, {"pier": 2, "bearing": 3}, dilation=0)
    label = won.label
    assert label[5, 5] == 3 and won.score[5, 5] == np.float32(0.9)
    assert label[2, 2] == 2
    assert label[7, 7] == 3
    assert label[0, 0] == 0


def _wall_section(top, bottom, shape=(80, 60)):
    """A section with a wall pier (two vertical lines 8 px apart) from row ``top`` down to
    the ground line at row ``bottom``."""
    image = np.zeros(shape, np.uint8)
    image[top:bottom, 20] = image[top:bottom, 28] = 255
    image[top, 20:29] = 255
    image[bottom, :] = 255
    return image


def test_a_wall_on_rising_ground_is_found_by_a_template_cut_off_at_its_foot():
    """The template was derived where 50 px of a wall stand above the ground; in this
    section the ground has risen and 20 px show. Of a ground class, the template is also
    tried cut off below its mask, and that finds the wall."""
    tall = _wall_section(10, 60)
    window = tall[8:62, 17:32].copy()
    mask = np.zeros(window.shape, bool)
    mask[2:52, 3:12] = True
    template = Template(window, mask, "wing_wall", 0.1, name="wall", expected_count=1)
    short = _wall_section(10, 30)
    config = SegmentConfig(match=MatchConfig(foot_crop_classes=("wing_wall",), foot_crops=(0.65, 0.35)))
    found = matches_of(short, template, config)
    assert found and max(m.score for m in found) >= config.match.t1
    best = max(found, key=lambda m: m.score)
    assert best.row <= 10 <= best.row + best.mask.shape[0] and best.mask.shape[0] < mask.shape[0]
    whole_only = matches_of(short, template, SegmentConfig(match=MatchConfig(foot_crop_classes=("wing_wall",), foot_crops=())))
    assert max((m.score for m in whole_only), default=0.0) < max(m.score for m in found)


def _pier_under_deck(ground_row, shape=(90, 80)):
    """A section: a deck line at row 10 over a pier head (rows 11-18, columns 25-55) and a
    shaft (two lines 10 px apart) down to the ground line at ``ground_row``."""
    image = np.zeros(shape, np.uint8)
    image[10, 5:75] = 255
    image[11:19, 25] = image[11:19, 55] = image[18, 25:56] = 255
    image[19:ground_row, 35] = image[19:ground_row, 45] = 255
    image[ground_row, :] = 255
    return image


def _tall_pier() -> Template:
    """The pier of a section where it stands 6 m (60 px) under the deck, down to a row
    under its foot."""
    window = _pier_under_deck(71)[7:72, 20:61].copy()
    mask = np.zeros(window.shape, bool)
    mask[4:64, 5:36] = True
    return Template(window, mask, "pier", 0.1, name="pier", expected_count=1)


def test_a_pier_labeled_at_mid_valley_is_found_where_the_ground_has_risen():
    """The template shows a 6 m pier (60 px under the deck); near the abutment the ground
    has risen and the pier stands 3.5 m. Whole, the template sees ground where it expects
    shaft; cut off at half its height, it keeps the head and a shaft going on down."""
    template = _tall_pier()
    mask = template.mask
    short = _pier_under_deck(46)
    config = SegmentConfig(match=MatchConfig(shaft_crop_classes=("pier",), shaft_crops=(0.5,)))
    found = matches_of(short, template, config)
    assert found and max(m.score for m in found) >= config.match.t1
    best = max(found, key=lambda m: m.score)
    assert best.row + 4 == 11 and best.mask.shape[0] < mask.shape[0]
    whole_only = matches_of(short, template, replace(config, match=replace(config.match, shaft_crops=())))
    assert max((m.score for m in whole_only), default=0.0) < config.match.t1


def test_a_cut_off_pier_does_not_stand_where_its_shaft_does_not_go_on():
    """An abutment seat: a wall head at deck height with the ground right under it. The
    half-height pier template asks for a shaft going on below its window, finds none,
    and adds no match to those of the whole template."""
    template = _tall_pier()
    mask = template.mask
    seat = _pier_under_deck(19)
    config = SegmentConfig(match=MatchConfig(shaft_crop_classes=("pier",), shaft_crops=(0.5,)))
    found = matches_of(seat, template, config)
    assert all(m.mask.shape == mask.shape for m in found)
    whole_only = matches_of(seat, template, replace(config, match=replace(config.match, shaft_crops=())))
    assert [m.score for m in found] == [m.score for m in whole_only]


def test_a_pier_head_running_on_out_of_its_window_is_not_cut_off_even_when_searched():
    """A head template whose shaft leaves its window fits any height already; warped by
    the rotation search, its corners may end inside the window, but it is still not cut."""
    window = _pier_under_deck(71)[7:40, 20:61].copy()
    mask = np.zeros(window.shape, bool)
    mask[4:, 5:36] = True
    template = Template(window, mask, "pier", 0.1, name="pier_head", expected_count=1)

    def counts(t):
        return [len(variants(t, 0.1, SegmentConfig(match=MatchConfig(shaft_crop_classes=("pier",), shaft_crops=crops, search=True))))
                for crops in ((0.5,), ())]

    with_cuts, whole_only = counts(template)
    assert with_cuts == whole_only > 1
    window[-8:] = 0  # the same pier ending in its window: cut
    mask[-8:] = False
    with_cuts, whole_only = counts(Template(window, mask, "pier", 0.1, name="pier", expected_count=1))
    assert with_cuts == whole_only + 1


def test_a_wall_across_the_section_is_not_tried_cut_off():
    image = np.zeros((80, 120), np.uint8)
    image[10:60, 10] = image[10:60, 100] = image[10, 10:101] = image[60, :] = 255
    window = image[8:62, 7:104].copy()
    mask = np.zeros(window.shape, bool)
    mask[2:52, 3:94] = True
    template = Template(window, mask, "back_wall", 0.1, name="wall", expected_count=1)
    config = SegmentConfig(match=MatchConfig(foot_crop_classes=("back_wall",), foot_crops=(0.65, 0.35)))
    assert len(variants(template, 0.1, config)) == 1  # 9.1 m wide: its height is its own
    narrow = replace(config, match=replace(config.match, foot_crop_width=10.0))
    assert len(variants(template, 0.1, narrow)) == 3


def test_a_mirrored_template_carries_its_design_section_mirrored_with_it():
    from bridgetwin.segment.match import mirror_template

    mask = np.zeros((4, 10), bool)
    mask[1:3, 1:4] = True  # the element at the left of its window
    ring = np.array([[0.1, -0.1], [0.4, -0.1], [0.4, -0.3], [0.1, -0.3]])
    template = Template(mask.astype(np.uint8) * 255, mask, "bearing", 0.1, anchor=(-3.0, 0.5), section=((ring,),))
    mirrored = mirror_template(template)
    assert mirrored.anchor == pytest.approx((2.0, 0.5))
    (outer,), = mirrored.section
    # in the frame both ways: right of the axis at t = 2.6 .. 2.9, the mirror of -2.9 .. -2.6
    assert sorted(outer[:, 0] + mirrored.anchor[0]) == pytest.approx(sorted(-(ring[:, 0] + template.anchor[0])))
    cols = np.flatnonzero(mirrored.mask.any(axis=0))
    assert (cols.min() * 0.1, (cols.max() + 1) * 0.1) == pytest.approx((outer[:, 0].min(), outer[:, 0].max()))


def test_a_context_of_a_few_pixels_is_not_checked_alone(rng):
    """A pier's window under a box girder wider than it holds a soffit pixel or two of
    context: where those are not scanned, the pier is there all the same."""
    image = section_with_box(rng)
    template = box_template(image, margin=6)
    template.image[~template.mask] = 0  # the pier alone ...
    template.image[1, 2:4] = 255  # ... and two soffit pixels above it, not in the section
    (match,) = matches_of(image, template)
    assert match.score > 0.9 and (match.row, match.col) == (24, 44)


def test_a_walls_top_level_with_the_road_is_claimed_by_the_wall_it_was_matched_with():
    """The road's line runs on through a wing wall's top row, so the matcher takes that
    row off the pixels the match labels (as it takes a girder soffit off a bearing). The
    wall's ring still claims it where no mask does: the approach slab's mask stops short
    of the wall."""
    image = np.zeros((70, 120), np.uint8)
    image[20, :] = 255  # the road, on over the wall's top
    image[20:50, 40] = 255  # the wall's outer face
    image[60, :] = 255  # the ground
    window = image[17:55, 36:62].copy()
    mask = np.zeros(window.shape, bool)
    mask[3, 4:10] = True  # the wall's top
    mask[3:33, 4] = True
    wall = Template(window, mask, "wing_wall", 0.1, name="wing_wall", expected_count=1)
    (match,) = matches_of(image, wall)
    assert (match.row, match.col) == (17, 36)
    assert not match.mask[3, 5:10].any()  # the road's line is taken off what it labels
    road = np.ones((1, 60), bool)
    slab = Claim(Match("cross", 0, "slab", "approach_slab", 0.9, 20, 60, road, 0.0, 1.0, "accepted"), Source.OWN)
    ids = {"wing_wall": 1, "approach_slab": 2}
    won = claim_image(image.shape, [Claim(match, Source.OWN), slab], ids, 1, image, walls=frozenset({"wing_wall"}))
    assert (won.label[20, 40:46] == 1).all()
    assert (won.label[20, 60:120] == 2).all()
    assert (won.label[21:50, 40] == 1).all()
