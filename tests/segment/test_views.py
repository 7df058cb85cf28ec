"""Longitudinal (elevation) views beside the cross-sections: where their slabs lie, how
their labels merge with the cross-sections', and how an elevation's face rows are split."""

import numpy as np
import pytest

from bridgetwin.core.types import Template
from bridgetwin.io.templates import read_template, write_template
from bridgetwin.segment.config import MatchConfig, SectionConfig, SegmentConfig
from bridgetwin.segment.refine import split_context, split_lines
from bridgetwin.segment.label import SOURCES, PointClaims, Source, merge_view
from bridgetwin.segment.objects import longitudinal_offsets
from bridgetwin.segment.sections import longitudinal_sections
from synthetic import element_match

PX = 0.1


def _elevation_template(offset: float | None) -> Template:
    image = np.zeros((20, 20), np.uint8)
    image[:8] = 255
    image[11:] = 255
    mask = np.zeros((20, 20), bool)
    mask[8:11, 8:12] = True
    return Template(image, mask, "bearing", PX, view="longitudinal", name="bearing_elevation",
                    anchor=(0.0, 1.0), offset=offset)


def test_a_longitudinal_template_keeps_its_slab_offset_through_its_sidecar(tmp_path):
    write_template(_elevation_template(-3.05), tmp_path)
    back = read_template(tmp_path / "bearing_elevation.json")
    assert back.view == "longitudinal" and back.offset == pytest.approx(-3.05)


def test_elevations_are_cut_at_each_template_offset_and_its_mirror_unless_offsets_are_given():
    templates = [_elevation_template(-3.05), _elevation_template(-3.05), _elevation_template(None)]
    assert longitudinal_offsets(templates, SegmentConfig()) == (-3.05, 3.05)
    assert longitudinal_offsets(templates, SegmentConfig(match=MatchConfig(mirror=False))) == (-3.05,)
    assert longitudinal_offsets(templates, SegmentConfig(section=SectionConfig(longitudinal_offsets=(1.0,)))) == (1.0,)
    assert longitudinal_offsets([_elevation_template(None)], SegmentConfig()) == (0.0,)


def test_a_small_elements_own_match_in_an_elevation_wins_over_the_girder_around_it():
    small = np.zeros(256, bool)
    small[3] = True  # bearing; 1 = box girder, 2 = pier
    own, lent, lent_small = (SOURCES.index(s) for s in (Source.OWN, Source.LENT, Source.LENT_SMALL))
    held = PointClaims(  # the cross-sections' claims
        np.array([1, 1, 1, 3, 2, 0, 2, 2], np.uint8),
        np.array([own, own, own, own, own, -1, lent, lent_small], np.int8),
        np.array([0.9, 0.9, 0.6, 0.8, 0.7, -1.0, 0.6, 0.9], np.float32),
    )
    new = PointClaims(  # an elevation's
        np.array([3, 3, 1, 1, 0, 2, 1, 1], np.uint8),
        np.array([own, lent, own, own, -1, own, lent_small, lent], np.int8),
        np.array([0.6, 0.6, 0.7, 0.95, -1.0, 0.5, 0.99, 0.51], np.float32),
    )
    merged = merge_view(held, new, small)
    assert merged.label.tolist() == [
        3,  # the bearing's own match wins over the girder's higher score
        1,  # a lent bearing does not
        1,  # same tier: the higher score keeps its label
        3,  # a larger element does not take a bearing's point, whatever its score
        2,  # no label in the elevation: the cross-section's stays
        2,  # an unlabeled point takes the elevation's label
        2,  # a lent small element is below a lent larger one, whatever its score
        1,  # a lent larger element is above a lent small one
    ]
    assert merged.source.tolist() == [own, own, own, own, own, own, lent, lent]
    assert merged.score[0] == np.float32(0.6) and merged.score[7] == np.float32(0.51)
    assert held.label.tolist()[:2] == [1, 1]  # the claims held are not written to


def test_the_top_row_of_a_pier_head_face_under_a_bearing_goes_back_to_the_head(rng):
    """In an elevation, the bearing's side face stands on the pier head's side face 10 cm
    behind it; their shared pixel row is the edge of a face, not a line."""
    n = 20000
    head = np.column_stack([rng.uniform(-2, 2, n), np.full(n, 3.55), rng.uniform(-1.5, -0.3, n)])
    bearing = np.column_stack([rng.uniform(-0.4, 0.4, 2000), np.full(2000, 3.45), rng.uniform(-0.3, 0.0, 2000)])
    sth = np.concatenate([head, bearing])
    config = SegmentConfig(section=SectionConfig(pixel_size=PX))
    slicing = longitudinal_sections(sth, [3.5], config)
    is_bearing = np.arange(len(sth)) >= n
    rows, cols = slicing.row[is_bearing], slicing.col[is_bearing]
    r0, c0 = rows.min() - 6, cols.min() - 6
    mask = np.zeros((rows.max() - r0 + 8, cols.max() - c0 + 7), bool)
    mask[rows.min() - r0 : rows.max() - r0 + 2, cols.min() - c0 : cols.max() - c0 + 1] = True  # one row into the head
    inside = np.zeros(len(sth), bool)
    inside[:] = mask[np.clip(slicing.row - r0, 0, mask.shape[0] - 1), np.clip(slicing.col - c0, 0, mask.shape[1] - 1)]
    inside &= (slicing.row >= r0) & (slicing.col >= c0)
    head_in_mask = inside[:n]
    assert head_in_mask.sum() > 50
    label = np.where(is_bearing | inside, 3, 0).astype(np.uint8)  # the elevation labels only the bearing
    context = split_context(slicing, sth[:, [0, 2]], sth[:, 1], config)
    split_lines(context, label, element_match(mask, (r0, c0)), 3).apply(label)
    assert (label[:n][head_in_mask] == 0).mean() > 0.95  # the head's edge row is the head's
    assert (label[n:] == 3).mean() > 0.95  # the bearing kept its own points


def test_an_elevation_spans_the_whole_bridge_however_long(rng):
    n = 30000
    sth = np.column_stack([rng.uniform(0, 300, n), rng.uniform(2.5, 3.5, n), rng.uniform(-3, 0, n)])
    config = SegmentConfig(section=SectionConfig(pixel_size=PX, max_image_side=2000))
    clipped = longitudinal_sections(sth, [3.0], config)
    whole = longitudinal_sections(sth, [3.0], config, stations=(0.0, 300.0))
    assert clipped.stack.shape[2] <= 2000 and (clipped.col < 0).sum() > 0.2 * n  # 3000 columns needed
    assert whole.stack.shape[2] >= 3000 and (whole.col >= 0).all()


def test_an_elevation_finds_the_bearings_of_every_pier_not_only_the_first_eight():
    from bridgetwin.core.types import SectionImage
    from bridgetwin.segment.match import match_section, prepare_section, section_pad, variants

    piers = 12
    image = np.zeros((30, 100 * piers), np.uint8)
    image[2:10] = 255  # the girder web along the whole bridge
    for k in range(piers):
        c = 40 + 100 * k
        image[13:25, c : c + 24] = 255  # pier head
        image[10:13, c + 8 : c + 14] = 255  # the bearing's side face between them
    template_image = image[0:25, 40 - 10 : 40 + 34].copy()
    mask = np.zeros_like(template_image, bool)
    mask[10:13, 18:24] = True
    template = Template(template_image, mask, "bearing", PX, view="longitudinal", name="bearing_elevation",
                        offset=-3.0)
    config = SegmentConfig()
    found = variants(template, PX, config)
    pad = section_pad([found])
    section = prepare_section(image, pad, config.blur_pixels, config.pixels(config.match.support_reach))
    elevation = SectionImage(image, PX, 0.0, 0.0, -3.0, 2.0, "longitudinal")
    matches = match_section(section, elevation, 0, found, config)
    assert len(matches) == piers > config.match.max_matches
    assert sorted(m.col for m in matches) == [30 + 100 * k for k in range(piers)]


def _slicing(view: str, centres: list[float], thickness: float, t0: float, width: int):
    from bridgetwin.core.types import SectionImage
    from bridgetwin.segment.sections import Slicing

    stack = np.zeros((len(centres), 40, width), np.uint8)
    images = tuple(SectionImage(stack[k], PX, t0, 0.0, c, thickness, view) for k, c in enumerate(centres))
    none = np.zeros(0, np.int32)
    return Slicing(view, np.asarray(centres, float), thickness, none, none, none, stack, images)


def test_an_elevation_that_places_a_bearing_along_the_axis_refuses_its_cross_section_matches_beside_it():
    """A bearing's cross-section template, drawn between the pier top and the soffit,
    also fits the slices through the pier's end faces, a metre or two from the bearing;
    the elevation's mask says where along the axis the bearing is."""
    from bridgetwin.segment.deck import beside_the_elevation
    from bridgetwin.segment.match import Match

    cross = _slicing("cross", [50.5 + k for k in range(52)], 1.0, -8.0, 160)
    side = _slicing("longitudinal", [-3.0, 3.0], 2.0, 0.0, 1100)
    window = np.zeros((34, 40), bool)
    window[20:23, 16:24] = True  # the bearing, 0.8 m along the axis, in a 4 m window
    pier_side = np.zeros((34, 40), bool)
    pier_side[23:, :] = True  # a pier's side face: not small in its window

    def elevation(offset_index, col, mask=window):
        return Match("longitudinal", offset_index, "bearing_elevation", "bearing", 0.7, 0, col, mask, 0.0, 1.0,
                     "uncertain")

    bearing = np.zeros((34, 39), bool)
    bearing[20:23, 15:23] = True

    def across(section, t_left):
        return Match("cross", section, "bearing", "bearing", 0.8, 0, int(round((t_left - (-8.0)) / PX)) - 15,
                     bearing, 0.0, 1.0, "accepted")

    matches = [
        elevation(1, 513),  # right offset: window 51.3-55.3 m, mask 52.9-53.7 m
        across(1, 2.6), across(3, 2.6), across(5, 2.6),  # sections at 51.5, 53.5 and 55.5 m, on the right
        across(1, -3.4),  # on the left, where no elevation matched
        across(50, 2.6),  # at 100.5 m, far from any elevation match
        elevation(0, 13, pier_side),  # a larger element's side face places nothing
    ]
    kept = np.ones(len(matches), bool)
    refused = beside_the_elevation(matches, kept, {"cross": cross, "longitudinal": side})
    assert refused.tolist() == [False, True, False, True, False, False, False]
    assert not beside_the_elevation(matches, kept, {"cross": cross}).any()  # no elevations: no rule
    kept[0] = False  # a refused elevation match places nothing
    assert not beside_the_elevation(matches, kept, {"cross": cross, "longitudinal": side}).any()
