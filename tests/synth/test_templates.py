"""Design templates: one per class, the element's filled section as mask, context around."""

import numpy as np
import pytest
from shapely.geometry import Polygon

from bridgetwin.core.errors import ParameterError
from bridgetwin.io.templates import read_templates, write_template
from bridgetwin.synth.bridge import build_bridge, girder_profile
from bridgetwin.synth.params import PRESETS
from bridgetwin.synth.templates import TemplateConfig, design_templates


@pytest.fixture(scope="module")
def bridge():
    return build_bridge(PRESETS["skewed"], np.random.default_rng(3))


@pytest.fixture(scope="module")
def templates(bridge):
    return {t.name: t for t in design_templates(bridge, 0.10)}


def test_there_is_one_template_per_class_and_two_for_the_guardrails_the_abutment_and_the_bearings(templates):
    assert sorted(templates) == sorted(
        ["box_girder", "pier", "pier_top", "bearing", "bearing_abutment", "abutment", "abutment_wall",
         "guardrail_left", "guardrail_right", "road_divider", "pavement", "drain_pipe", "bearing_elevation"]
    )
    classes = {name: t.class_name for name, t in templates.items()}
    assert classes["guardrail_left"] == classes["guardrail_right"] == "guardrail"
    assert classes["abutment_wall"] == "abutment"
    assert classes["bearing_abutment"] == classes["bearing_elevation"] == "bearing" and classes["pier_top"] == "pier"
    assert all(classes[n] == n for n in classes if not n.startswith(("guardrail", "abutment_", "bearing_", "pier_")))


def test_the_abutment_wall_template_spans_the_wall_from_the_ground_to_the_road(templates, bridge):
    wall = templates["abutment_wall"]
    p = bridge.params
    rows = np.flatnonzero(wall.mask.any(axis=1))
    cols = np.flatnonzero(wall.mask.any(axis=0))
    assert abs(len(cols) * 0.10 - p.deck_width) < 0.5  # across the whole deck width
    top = wall.anchor[1] - rows[0] * 0.10
    assert abs(top - p.pavement_thickness) < 0.35  # up to the road surface
    assert (len(rows) - 1) * 0.10 > p.girder_depth  # down past the girder to the ground


def test_masks_are_non_empty_inside_the_image_and_cover_outline_pixels(templates):
    for t in templates.values():
        assert t.mask.shape == t.image.shape and t.mask.any(), t.name
        assert t.pixel_size == 0.10 and t.view == ("longitudinal" if t.name.endswith("_elevation") else "cross")
        assert (t.image[t.mask] == 255).sum() >= 10, t.name  # the element's outline is in its mask
        assert set(np.unique(t.image)) <= {0, 255}


def test_the_bearing_elevation_shows_the_bearing_side_face_between_girder_and_pier_top(templates, bridge):
    p = bridge.params
    t = templates["bearing_elevation"]
    assert t.view == "longitudinal" and t.offset < 0  # drawn at the left bearing line
    rows = np.flatnonzero(t.mask.any(axis=1))
    cols = np.flatnonzero(t.mask.any(axis=0))
    # the filled side face, grown by one pixel: bearing height and (skewed) plan size
    assert abs((len(rows) - 2) * 0.10 - p.bearing_height) <= 0.1 + 1e-6  # one row more where cut by the grid
    assert p.bearing_size - 0.1 <= (len(cols) - 2) * 0.10 <= p.bearing_size * 1.5
    assert t.image[t.mask].mean() > 200  # the side face is seen filled, not as an outline
    above, below = t.image[: rows[0]], t.image[rows[-1] + 1 :]
    assert above.mean() > 200 and below[:, cols].mean() > 200  # girder web above, pier top below
    top = t.anchor[1] - rows[0] * 0.10
    assert abs(top - (-p.girder_depth + 0.1)) < 0.15  # its top row is the girder soffit's


def test_small_elements_carry_context_outside_their_mask(templates):
    for name in ("bearing", "drain_pipe", "guardrail_left", "guardrail_right", "road_divider"):
        t = templates[name]
        assert (t.image[~t.mask] == 255).sum() > 20, name
        assert t.mask.mean() < 0.5, name


def test_anchors_put_the_left_guardrail_left_and_the_right_one_right(templates, bridge):
    half = bridge.params.deck_width / 2
    left, right = templates["guardrail_left"], templates["guardrail_right"]
    assert left.anchor[0] < -half < left.anchor[0] + left.image.shape[1] * 0.1
    assert right.anchor[0] < half < right.anchor[0] + right.image.shape[1] * 0.1
    assert left.expected_count == right.expected_count == 1
    assert templates["box_girder"].expected_count == 1


def test_the_undilated_girder_mask_has_the_area_of_the_girder_section(bridge):
    config = TemplateConfig(mask_dilation=0)
    girder = next(t for t in design_templates(bridge, 0.05, config) if t.name == "box_girder")
    outer, cell = girder_profile(bridge.params)
    area = Polygon(outer).area - Polygon(cell).area
    perimeter = sum(np.linalg.norm(np.diff(np.vstack([r, r[:1]]), axis=0), axis=1).sum() for r in (outer, cell))
    measured = girder.mask.sum() * 0.05**2
    assert abs(measured - area) < perimeter * 0.05  # at most one pixel band along the outline


def test_the_girder_template_shows_the_hollow_cell(templates, bridge):
    t = templates["box_girder"]
    t0, h0 = t.anchor
    col = int((0.0 - t0) / t.pixel_size)
    row = int((h0 - (-bridge.params.girder_depth / 2)) / t.pixel_size)
    assert not t.mask[row, col]  # the middle of the cell is not concrete
    assert t.mask[int((h0 + 0.15) / t.pixel_size), col]  # the top slab is


def test_the_pier_template_is_a_piece_of_shaft_above_the_ground(templates, bridge):
    t = templates["pier"]
    columns = np.flatnonzero(t.image.any(axis=0))
    width = (columns[-1] - columns[0]) * t.pixel_size
    skew = np.radians(bridge.params.pier_skew_deg)
    assert width == pytest.approx(bridge.params.pier_width / np.cos(skew), abs=0.25)
    assert t.mask[:, columns[0] + 2 : columns[-1] - 2].all()


def test_templates_survive_a_write_and_read(templates, tmp_path):
    for t in templates.values():
        write_template(t, tmp_path)
    back = {t.name: t for t in read_templates(tmp_path)}
    for name, t in templates.items():
        assert np.array_equal(back[name].image, t.image)
        assert np.array_equal(back[name].mask, t.mask)
        assert back[name].anchor == pytest.approx(t.anchor)
        assert back[name].class_name == t.class_name
        assert (back[name].section is None) == (t.section is None)
        if t.section is not None:
            assert len(back[name].section) == len(t.section)
            for mine, theirs in zip(back[name].section, t.section):
                assert all(np.allclose(a, b, atol=1e-6) for a, b in zip(mine, theirs))


def test_the_exact_sections_are_the_elements_own_within_their_windows(templates, bridge):
    def area(t):
        return sum(Polygon(outer, holes).area for outer, *holes in t.section)

    outer, cell = girder_profile(bridge.params)
    girder = templates["box_girder"]
    assert len(girder.section) == 1 and len(girder.section[0]) == 2  # the box and its hollow cell
    assert area(girder) == pytest.approx(Polygon(outer).area - Polygon(cell).area, rel=1e-3)
    pavement = templates["pavement"]
    heights = np.concatenate([r[:, 1] for p in pavement.section for r in p])
    assert np.ptp(heights) == pytest.approx(bridge.params.pavement_thickness, abs=0.02)  # the cross-fall adds a little
    pier = templates["pier"]
    height, width = np.array(pier.mask.shape) * pier.pixel_size
    every = np.concatenate([r for p in pier.section for r in p])
    assert every[:, 0].min() >= -1e-9 and every[:, 0].max() <= width + 1e-9  # cut to the window
    assert every[:, 1].max() <= 1e-9 and every[:, 1].min() >= -height - 1e-9


def test_a_non_positive_pixel_size_raises_a_parameter_error(bridge):
    with pytest.raises(ParameterError, match="pixel_size"):
        design_templates(bridge, 0.0)


def test_a_full_pier_template_reaches_from_the_girder_soffit_to_the_ground(bridge):
    config = TemplateConfig(pier_window="full")
    pier = next(t for t in design_templates(bridge, 0.10, config) if t.name == "pier")
    tallest = max(bridge.of_class("pier"), key=lambda e: np.ptp(e.vertices[:, 2]))
    frame = bridge.frame()
    top_h = frame.to_sth(tallest.vertices)[:, 2].max()
    rows = np.flatnonzero(pier.mask.any(axis=1))
    assert pier.expected_count == 1
    assert pier.anchor[1] > top_h  # the bearings and soffit above the pier are context
    visible = pier.anchor[1] - rows[-1] * pier.pixel_size - top_h
    assert visible < -(np.ptp(tallest.vertices[:, 2]) - 2 * bridge.params.pier_embedment - 1.0)
    with pytest.raises(ParameterError, match="pier_window"):
        design_templates(bridge, 0.10, TemplateConfig(pier_window="half"))


def test_the_pier_top_template_shows_the_top_under_its_bearings_and_reaches_into_the_shaft(templates, bridge):
    top, shaft = templates["pier_top"], templates["pier"]
    tallest = max(bridge.of_class("pier"), key=lambda e: np.ptp(e.vertices[:, 2]))
    top_h = bridge.frame().to_sth(tallest.vertices)[:, 2].max()
    rows = np.flatnonzero(top.mask.any(axis=1))
    mask_top = top.anchor[1] - rows[0] * top.pixel_size
    assert top.class_name == "pier" and top.expected_count == 1
    assert mask_top == pytest.approx(top_h, abs=0.15)  # the mask stops at the pier top (one pixel grown)
    assert (top.image[: rows[0]] == 255).sum() > 20  # bearings and soffit above it are context
    assert top.anchor[1] - top.image.shape[0] * top.pixel_size < shaft.anchor[1]  # it overlaps the shaft piece


def test_the_abutment_bearing_template_is_the_left_bearing_on_the_seat_with_context(templates):
    pier_bearing, seat_bearing = templates["bearing"], templates["bearing_abutment"]
    for t in (pier_bearing, seat_bearing):
        assert t.anchor[0] + t.image.shape[1] * t.pixel_size <= 0.0  # left of the axis: mirrored for the right
        assert (t.image[~t.mask] == 255).sum() > 20 and t.mask.mean() < 0.25
    assert seat_bearing.expected_count == 2
    assert not np.array_equal(pier_bearing.image, seat_bearing.image)  # a seat is not a pier top


def test_template_pixels_follow_the_section_image_convention():
    from bridgetwin.core.types import SectionImage
    from bridgetwin.synth.templates import _occupancy, _window

    window = _window(-1.0, 1.0, -0.5, 0.5, 0.1)  # 20 columns from t = -1, 10 rows from h = 0.5
    t = np.array([-0.95, 0.95, 0.0, 5.0])
    h = np.array([0.45, -0.45, 0.5, 0.0])  # h = h0 exactly is row 0; t = 5 is outside
    image = _occupancy(t, h, 0.1, window)
    assert image.shape == (10, 20) and image.sum() == 3 * 255
    grid = SectionImage(image, 0.1, window.t0, window.h0, 0.0, 0.0)
    rows, cols = np.nonzero(image)
    centres = np.column_stack(grid.centre_of(rows, cols))
    assert sorted(map(tuple, np.round(centres, 6))) == [(-0.95, 0.45), (0.05, 0.45), (0.95, -0.45)]
