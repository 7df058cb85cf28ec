"""A family bridge's design templates are drawn as its scan shows the design: the surfaces
within each slice that a survey sees (a wall across the axis face-on, filled), cut as
``template derive`` cuts them. Drawn as section outlines instead, the walls at the bridge
ends are matched far worse."""

import numpy as np
import pytest

from bridgetwin.segment.config import MatchConfig, SegmentConfig
from bridgetwin.segment.objects import segment_cloud
from bridgetwin.synth.run import synthesize
from bridgetwin.synth.templates import TemplateConfig, design_templates

END_CLASSES = ("abutment", "back_wall", "wing_wall", "approach_slab")


@pytest.fixture(scope="module")
def bridge():
    """A 20 m beam-and-slab bridge on two abutments, scanned at 0.1 m."""
    return synthesize("beam-slab", overrides={"geometry.spans": "20"}, scan_options={"spacing": 0.1})


def _iou(made, templates) -> dict[str, float]:
    truth = np.array([made.cloud.classes.get(k, "") for k in range(256)], dtype=object)[made.cloud.label]
    result = segment_cloud(made.cloud, templates, None, SegmentConfig(match=MatchConfig(uncertain="accept")))
    found = np.array([result.cloud.classes.get(k, "") for k in range(256)], dtype=object)[result.cloud.label]
    iou = {}
    for name in set(truth) - {"", "unlabeled", "ground", "vegetation"}:
        union = ((truth == name) | (found == name)).sum()
        iou[name] = float(((truth == name) & (found == name)).sum() / union)
    return iou


def _columns(template) -> np.ndarray:
    """Offsets (metres) of the columns the template's element fills."""
    cols = np.flatnonzero(template.mask.any(axis=0))
    return template.anchor[0] + (cols + 0.5) * template.pixel_size


def test_walls_across_the_axis_are_drawn_face_on_without_what_the_girders_hide(bridge):
    by_name = {t.name: t for t in bridge.templates}
    seat = by_name["seat_abutment"]
    rows, cols = np.nonzero(seat.mask)
    # the seat's face fills its extent, where a section outline would draw its rim
    assert seat.mask.sum() >= 0.8 * (np.ptp(rows) + 1) * (np.ptp(cols) + 1)
    # the back wall stands behind the girders' ends: in front of it they hide it, and
    # between them it is seen
    wall = by_name["back_wall_back_wall"]
    rows = np.flatnonzero(wall.mask.any(axis=1))
    offsets = wall.anchor[0] + (np.arange(wall.mask.shape[1]) + 0.5) * wall.pixel_size
    girders = [t for t in bridge.templates if t.name.startswith("span_girder")]
    behind = np.zeros(len(offsets), dtype=bool)
    for girder in girders:
        web = _columns(girder)
        behind |= (offsets >= web.min()) & (offsets <= web.max())
    filled = wall.mask[rows.min() + 2 : rows.max() + 1].mean(axis=0)
    between = ~behind & (offsets > min(_columns(g).min() for g in girders)) & (offsets < max(_columns(g).max() for g in girders))
    assert len(girders) == 4 and behind.any() and between.any()
    assert filled[behind].mean() + 0.3 < filled[between].mean(), (filled[behind].mean(), filled[between].mean())


def test_every_template_has_a_unique_name_and_its_elements_design_section(bridge):
    names = [t.name for t in bridge.templates]
    assert len(names) == len(set(names))
    assert {t.class_name for t in bridge.templates} == set(bridge.bridge.counts())
    assert all(t.section is not None for t in bridge.templates if not t.name.endswith("_v1"))


def test_drawn_as_the_scan_shows_them_the_end_walls_are_found_better_than_from_outlines(bridge):
    sampled = _iou(bridge, bridge.templates)
    outlines = _iou(bridge, design_templates(bridge.bridge, 0.1, TemplateConfig(family_drawing="outline")))
    assert np.mean([sampled[c] for c in END_CLASSES]) >= np.mean([outlines[c] for c in END_CLASSES]) + 0.3
    assert min(sampled[c] for c in sampled if c not in END_CLASSES) >= 0.85


def test_girders_cut_as_one_element_get_a_template_each():
    """On the composite deck the middle girder stands on the axis, so derive cuts the
    three girders as one element; the design knows them apart: one template per girder,
    its mask and exact section its own."""
    made = synthesize("composite-curved", scan=False)
    girders = sorted((t for t in made.templates if t.class_name == "girder" and t.name.startswith("span_")),
                     key=lambda t: t.name)
    assert len(girders) == made.bridge.counts()["girder"] == 3
    masks = np.stack([t.mask for t in girders])
    assert masks.any(axis=(1, 2)).all() and (masks.sum(axis=0) <= 1).all()
    centres = []
    for template in girders:
        rows, cols = np.nonzero(template.mask)
        section = np.vstack([ring for polygon in template.section for ring in polygon])
        # the section lies over the template's own mask, in metres from the window corner
        assert cols.min() * template.pixel_size - 0.2 <= section[:, 0].mean() <= (cols.max() + 1) * template.pixel_size + 0.2
        centres.append(section[:, 0].mean())
    assert np.all(np.diff(centres) > 1.0)
