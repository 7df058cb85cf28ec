"""Look-alikes at the bridge ends: an abutment wall top at deck height is no pavement
(no girder under it), an abutment seat is no pier head (no shaft going on below it)."""

import numpy as np

from bridgetwin.core.types import SectionImage, Template
from bridgetwin.segment.config import MatchConfig, SegmentConfig
from bridgetwin.segment.deck import bearers, unsupported
from bridgetwin.segment.match import Match, match_section, prepare_section, variants


def _pier_scene(shaft: bool) -> np.ndarray:
    """(90, 100) section: a girder soffit line over a wall pier's head (top and two
    sides); with ``shaft`` the sides go on down to row 85, else they end at row 39."""
    image = np.zeros((90, 100), np.uint8)
    image[10, 5:95] = 255  # girder soffit
    image[16, 30:70] = 255  # pier top
    bottom = 86 if shaft else 40
    image[16:bottom, 30] = image[16:bottom, 69] = 255
    return image


def _pier_top() -> Template:
    image = _pier_scene(True)[6:40, 20:80].copy()
    mask = np.zeros(image.shape, bool)
    mask[10:34, 10:50] = True  # the head, down to the window's bottom row
    return Template(image, mask, "pier", 0.1, name="pier_top", expected_count=1)


def _matches(image, template, config=None):
    config = config or SegmentConfig()
    found = variants(template, 0.1, config)
    section = prepare_section(image, max(template.image.shape), config.blur_pixels, config.pixels(config.match.support_reach))
    return match_section(section, SectionImage(image, 0.1, 0.0, 0.0, 0.0, 1.0), 0, found, config)


def test_a_pier_head_is_found_where_its_shaft_goes_on_below_and_not_over_nothing():
    template = _pier_top()
    (match,) = _matches(_pier_scene(True), template)
    assert (match.row, match.col) == (6, 20)
    assert _matches(_pier_scene(False), template) == []
    # the same window without the check: the look-alike is matched
    (lookalike,) = _matches(_pier_scene(False), template, SegmentConfig(match=MatchConfig(continue_reach=None)))
    assert (lookalike.row, lookalike.col) == (6, 20)


def _deck_templates() -> list[Template]:
    """A pavement (12 m wide line over a cantilever line), the girder under it and an
    abutment wall, all placed in one design section by their anchors."""
    pavement = np.zeros((8, 120), np.uint8)
    pavement[2:4, 5:115] = 255
    pavement[6, :] = 255  # the cantilever under the pavement: its context below
    pavement_mask = np.zeros(pavement.shape, bool)
    pavement_mask[1:5, 5:115] = True
    girder = np.zeros((30, 120), np.uint8)
    girder[0, :] = girder[29, 30:90] = 255
    girder_mask = np.ones(girder.shape, bool)
    wall = np.zeros((40, 120), np.uint8)
    wall[0, :] = 255
    wall_mask = np.ones(wall.shape, bool)
    return [
        Template(pavement, pavement_mask, "pavement", 0.1, name="pavement", expected_count=1, anchor=(-6.0, 0.4)),
        Template(girder, girder_mask, "box_girder", 0.1, name="box_girder", expected_count=1, anchor=(-6.0, 0.0)),
        Template(wall, wall_mask, "abutment", 0.1, name="abutment_wall", anchor=(-6.0, 0.0)),
    ]


def _match(section: int, template: str, class_name: str) -> Match:
    return Match("cross", section, template, class_name, 0.7, 0, 0, np.ones((4, 4), bool), 0.0, 1.0, "uncertain")


def test_the_pavement_rests_on_the_girder_and_not_on_an_abutment_wall():
    assert bearers(_deck_templates(), SegmentConfig()) == {"pavement": {"box_girder"}}
    assert bearers(_deck_templates(), SegmentConfig(match=MatchConfig(deck_width=None))) == {}
    assert bearers(_deck_templates(), SegmentConfig(match=MatchConfig(deck_width=13.0))) == {}  # none is that wide
    # an approach slab cut at the abutment has the girder's end below it in the section;
    # it lies on the fill, and rests on nothing of the deck
    slab = next(t for t in _deck_templates() if t.name == "pavement")
    approach = Template(slab.image, slab.mask, "approach_slab", 0.1, name="approach_slab", anchor=slab.anchor)
    assert "approach_slab" not in bearers([approach, *_deck_templates()[1:]], SegmentConfig())


def test_a_pavement_is_dropped_in_a_section_without_a_kept_girder_match():
    rests_on = bearers(_deck_templates(), SegmentConfig())
    matches = [
        _match(3, "pavement", "pavement"), _match(3, "box_girder", "box_girder"),
        _match(4, "pavement", "pavement"), _match(4, "abutment_wall", "abutment"),
        _match(5, "pavement", "pavement"), _match(5, "box_girder", "box_girder"),
    ]
    kept = np.array([True, True, True, True, True, False])  # section 5's girder was rejected
    assert unsupported(matches, kept, rests_on).tolist() == [False, False, True, False, True, False]


def _match(section, template, class_name, status="accepted"):
    return Match("cross", section, template, class_name, 0.9, 0, 0, np.ones((2, 2), bool), 0.0, 1.0, status)


def test_what_the_deck_carries_stands_only_in_sections_where_a_deck_is_matched():
    """A railing template finds posts in the ground and on wing-wall tops beyond the deck
    end: in section 7 nothing of the deck is matched, so its railing match goes."""
    from bridgetwin.segment.deck import uncarried

    config = SegmentConfig(match=MatchConfig(deck_classes=("deck_slab",), carried_classes=("railing",)))
    matches = [_match(5, "slab", "deck_slab"), _match(5, "rail", "railing"), _match(7, "rail", "railing"),
               _match(7, "wall", "wing_wall")]
    class_of = {"slab": "deck_slab", "rail": "railing", "wall": "wing_wall"}
    kept = np.ones(len(matches), bool)
    assert uncarried(matches, kept, class_of, config).tolist() == [False, False, True, False]
    # a deck match that was not kept carries nothing
    assert uncarried(matches, np.array([False, True, True, True]), class_of, config).tolist() == [False, True, True, False]
    # templates without any deck class: the rule cannot apply
    assert not uncarried(matches[1:], kept[1:], {"rail": "railing", "wall": "wing_wall"}, config).any()


def test_the_ontology_names_the_deck_classes_and_what_they_carry():
    config = SegmentConfig()
    assert {"box_girder", "deck_slab"} <= set(config.match.deck_classes)
    assert {"railing", "guardrail", "pavement"} <= set(config.match.carried_classes)
    assert not set(config.match.deck_classes) & set(config.match.carried_classes)
