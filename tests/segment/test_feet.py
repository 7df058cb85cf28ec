"""Point-by-point splits where a small element stands on a surface: the pixels between its
mask and the surface go to the element above the surface's plane, to the surface on it."""

import numpy as np
import pytest

from bridgetwin.core.errors import ParameterError
from bridgetwin.segment.config import SectionConfig, SplitConfig, SegmentConfig
from bridgetwin.segment.refine import foot_band, split_context, split_feet
from bridgetwin.segment.sections import Slicing, cross_sections
from synthetic import element_match

PX = 0.1
ELEMENT, SURFACE, GIRDER = 6, 7, 1


def _mask_over(slicing, chosen, margin=12):
    """(h, w) bool mask of the pixels of the ``chosen`` points in a window ``margin``
    pixels wider on every side, and its top-left (row, col)."""
    rows, cols = slicing.row[chosen], slicing.col[chosen]
    r0, c0 = rows.min() - margin, cols.min() - margin
    mask = np.zeros((rows.max() - r0 + 1 + margin, cols.max() - c0 + 1 + margin), bool)
    mask[rows - r0, cols - c0] = True
    return mask, (int(r0), int(c0))


def _walls(rng, n, t_left, t_right, top, bottom):
    """(n, 3) points on two upright faces at offsets ``t_left`` and ``t_right`` and the
    top between them, from height ``bottom(s)`` (a function of station) up to ``top``."""
    s = rng.uniform(0.0, 1.0, n)
    side = rng.integers(0, 3, n)
    t = np.where(side == 0, t_left, np.where(side == 1, t_right, rng.uniform(t_left, t_right, n)))
    low = bottom(s)
    h = np.where(side == 2, top, rng.uniform(0.0, 1.0, n) * (top - low) + low)
    return np.column_stack([s, t + rng.normal(0, 0.002, n), h + rng.normal(0, 0.002, n)])


def _surface(s):
    """Pavement top on a 2 % grade, metres: it rises 2 cm across a 1 m slice."""
    return 0.013 + 0.02 * s


def _split(sth, slicing, mask, origin, label, config):
    context = split_context(slicing, sth[:, 1:], sth[:, 0], config)
    split_feet(context, label, element_match(mask, origin), ELEMENT).apply(label)


def test_the_foot_band_is_the_pixels_right_under_each_column_of_a_mask():
    mask = np.zeros((8, 6), bool)
    mask[1:4, 1] = True
    mask[1:3, 2:4] = True
    band = foot_band(mask, 2)
    assert band[4:6, 1].all() and band[3:5, 2:4].all()
    assert band.sum() == 6
    assert not (band & mask).any()
    assert not foot_band(mask, 0).any()


def test_a_divider_standing_on_the_pavement_gets_its_foot_back_and_the_pavement_keeps_its_top(rng):
    n = 30000
    t = rng.uniform(-3.0, 3.0, n)
    t = t[np.abs(t) > 0.3]  # under the divider the pavement is hidden
    s = rng.uniform(0.0, 1.0, len(t))
    pavement = np.column_stack([s, t, _surface(s) + rng.normal(0, 0.002, len(t))])
    divider = _walls(rng, 8000, -0.3, 0.3, 0.8, _surface)
    sth = np.concatenate([pavement, divider])
    is_divider = np.arange(len(sth)) >= len(pavement)
    config = SegmentConfig(section=SectionConfig(pixel_size=PX, thickness=1.0))
    slicing = cross_sections(sth, 1.0, config)
    pavement_rows = np.unique(slicing.row[: len(pavement)])
    # as a template drawing the pavement two pixels thick: the mask stops above the foot
    above = is_divider & (slicing.row < pavement_rows.min() - 1)
    mask, origin = _mask_over(slicing, above)
    foot = is_divider & ~above
    assert foot.sum() > 500
    label = np.where(above, ELEMENT, SURFACE).astype(np.uint8)  # the pavement's mask took the foot
    _split(sth, slicing, mask, origin, label, config)
    over = sth[:, 2] - _surface(sth[:, 0])
    assert (label[foot & (over > 2 * config.split.foot_tolerance)] == ELEMENT).mean() > 0.99
    assert (label[: len(pavement)] == SURFACE).all()
    assert (label[above] == ELEMENT).all()


def test_a_kerb_on_the_deck_edge_leaves_the_girder_face_under_it_and_beyond_the_pavement(rng):
    n = 30000
    s = rng.uniform(0.0, 1.0, n)
    pavement = np.column_stack([s, rng.uniform(-3.0, 2.4, n), _surface(s) + rng.normal(0, 0.002, n)])
    kerb = _walls(rng, 6000, 2.4, 3.0, 0.3, lambda s: np.full_like(s, -0.07))  # on the girder top
    s = rng.uniform(0.0, 1.0, 4000)
    tip = np.column_stack([s, np.full(4000, 3.0), rng.uniform(-0.4, -0.07, 4000)])  # the girder's edge face
    s = rng.uniform(0.0, 1.0, 6000)
    soffit = np.column_stack([s, rng.uniform(1.0, 3.0, 6000), np.full(6000, -0.4)])
    sth = np.concatenate([pavement, kerb, tip, soffit])
    truth = np.concatenate([np.full(len(pavement), SURFACE), np.full(len(kerb), ELEMENT),
                            np.full(len(tip) + len(soffit), GIRDER)]).astype(np.uint8)
    config = SegmentConfig(section=SectionConfig(pixel_size=PX, thickness=1.0))
    slicing = cross_sections(sth, 1.0, config)
    pavement_rows = np.unique(slicing.row[: len(pavement)])
    above = (truth == ELEMENT) & (slicing.row < pavement_rows.min())
    mask, origin = _mask_over(slicing, above)
    label = truth.copy()
    label[(truth == ELEMENT) & ~above] = SURFACE  # the pavement's mask took the kerb's foot
    _split(sth, slicing, mask, origin, label, config)
    over = sth[:, 2] - _surface(sth[:, 0])
    inner = (truth == ELEMENT) & ~above & (over > 2 * config.split.foot_tolerance)
    assert inner.sum() > 100
    assert (label[inner] == ELEMENT).mean() > 0.99  # the kerb's foot above the pavement came back
    assert (label[truth == GIRDER] == GIRDER).all()  # the girder's edge face and soffit stay girder
    assert (label[truth == SURFACE] == SURFACE).all()


def test_a_surface_that_is_not_one_plane_takes_and_gives_nothing(rng):
    n = 20000
    t = rng.uniform(-3.0, 3.0, n)
    t = t[np.abs(t) > 0.3]
    s = rng.uniform(0.0, 1.0, len(t))
    rough = np.column_stack([s, t, 0.05 + rng.uniform(-0.04, 0.04, len(t))])  # a rough row, no plane
    post = _walls(rng, 6000, -0.3, 0.3, 0.8, lambda s: np.full_like(s, 0.01))
    sth = np.concatenate([rough, post])
    is_post = np.arange(len(sth)) >= len(rough)
    config = SegmentConfig(section=SectionConfig(pixel_size=PX, thickness=1.0))
    slicing = cross_sections(sth, 1.0, config)
    above = is_post & (slicing.row < np.unique(slicing.row[: len(rough)]).min() - 1)
    mask, origin = _mask_over(slicing, above)
    label = np.where(above, ELEMENT, SURFACE).astype(np.uint8)
    before = label.copy()
    _split(sth, slicing, mask, origin, label, config)
    assert (label == before).all()


def test_feet_are_split_by_pixel_only_when_foot_reach_is_off(rng):
    config = SegmentConfig(split=SplitConfig(foot_reach=None))
    label = np.full(4, SURFACE, np.uint8)
    slicing = Slicing("cross", np.zeros(1), 1.0, np.zeros(4, np.int32), np.zeros(4, np.int32),
                      np.arange(4, dtype=np.int32), np.full((1, 10, 10), 255, np.uint8), ())
    context = split_context(slicing, np.zeros((4, 2)), None, config)
    assert len(split_feet(context, label, element_match(np.ones((3, 3), bool), (0, 0)), ELEMENT)) == 0


def test_foot_reach_must_be_positive_and_foot_tolerance_not_negative():
    with pytest.raises(ParameterError, match="foot_reach"):
        SegmentConfig(split=SplitConfig(foot_reach=0.0))
    with pytest.raises(ParameterError, match="foot_tolerance"):
        SegmentConfig(split=SplitConfig(foot_tolerance=-0.01))
    assert SegmentConfig(split=SplitConfig(foot_reach=None)).split.foot_reach is None


def test_only_points_next_to_the_element_go_up_to_it(rng):
    n = 30000
    t = rng.uniform(-3.0, 3.0, n)
    t = t[np.abs(t) > 0.3]
    s = rng.uniform(0.0, 1.0, len(t))
    pavement = np.column_stack([s, t, _surface(s) + rng.normal(0, 0.002, len(t))])
    divider = _walls(rng, 8000, -0.3, 0.3, 0.8, _surface)
    divider = divider[divider[:, 0] < 0.4]  # a divider ending 0.4 m into the slice
    lump = np.column_stack([rng.uniform(0.7, 1.0, 800), rng.uniform(-0.3, 0.3, 800), rng.uniform(0.06, 0.1, 800)])
    sth = np.concatenate([pavement, divider, lump])
    kind = np.repeat([SURFACE, ELEMENT, 0], [len(pavement), len(divider), len(lump)])
    config = SegmentConfig(section=SectionConfig(pixel_size=PX, thickness=1.0))
    slicing = cross_sections(sth, 1.0, config)
    above = (kind == ELEMENT) & (slicing.row < np.unique(slicing.row[: len(pavement)]).min() - 1)
    mask, origin = _mask_over(slicing, above)
    label = np.where(above, ELEMENT, SURFACE).astype(np.uint8)
    _split(sth, slicing, mask, origin, label, config)
    over = sth[:, 2] - _surface(sth[:, 0])
    foot = (kind == ELEMENT) & ~above & (over > 2 * config.split.foot_tolerance)
    assert foot.sum() > 200
    assert (label[foot] == ELEMENT).mean() > 0.99
    assert (label[kind == 0] == SURFACE).all()  # debris 0.3 m beyond the divider's end is no foot of it
    empty = np.where(above, SURFACE, label).astype(np.uint8)  # a mask over none of the element's points
    before = empty.copy()
    _split(sth, slicing, mask, origin, empty, config)
    assert (empty == before).all()
