"""The labeling passes one at a time, on small hand-built arrays: the declared precedence
of claims in a section, claims to points, rings back to their cores, the faces across the
slab, the small elements' splits, and the label changes the splits return."""

from dataclasses import replace

import numpy as np

from bridgetwin.segment.config import SectionConfig, SegmentConfig
from bridgetwin.segment.label import (
    PARTS, PIXEL_PRECEDENCE, SOURCES, Claim, Part, Source, ViewClaims, claim_image, claim_view, lend, point_claims,
    WallDepths, rings_to_cores, slab_faces, small_splits, wall_ends, within_walls,
)
from bridgetwin.segment.match import Match
from bridgetwin.segment.refine import Change, split_context
from bridgetwin.segment.sections import Slicing, cross_sections
from synthetic import element_match

IDS = {"pier": 2, "girder": 1, "bearing": 3, "wall": 4}


def _claim(class_name, score, row, col, mask, source=Source.OWN, section=0):
    match = Match("cross", section, class_name, class_name, score, row, col, mask, 0.0, 1.0, "accepted")
    return Claim(match, source)


def _square(n):
    return np.ones((n, n), bool)


def test_the_precedence_lists_every_kind_of_claim_once_every_mask_before_every_grown_part():
    kinds = [kind for tier in PIXEL_PRECEDENCE for kind in tier]
    assert sorted(kinds, key=str) == sorted({(s, p) for s in SOURCES for p in PARTS}, key=str)
    last_mask = max(i for i, tier in enumerate(PIXEL_PRECEDENCE) if any(p is Part.MASK for _, p in tier))
    first_grown = min(i for i, tier in enumerate(PIXEL_PRECEDENCE) if any(p is not Part.MASK for _, p in tier))
    assert last_mask < first_grown


def test_an_own_mask_beats_a_lent_one_and_a_lent_larger_element_a_lent_small_one_whatever_the_scores():
    own = _claim("pier", 0.5, 0, 0, _square(6))
    lent = _claim("girder", 1.0, 0, 0, _square(6), Source.LENT)
    won = claim_image((10, 10), [lent, own], IDS, 0)
    assert (won.label[:6, :6] == 2).all() and (won.source[:6, :6] == SOURCES.index(Source.OWN)).all()
    assert won.score[0, 0] == np.float32(0.5)  # the winner's own score: no offsets
    larger = _claim("girder", 0.51, 0, 0, _square(8), Source.LENT)
    small = _claim("bearing", 1.0, 2, 2, _square(2), Source.LENT_SMALL)
    # the tie margin favours the smaller mask only within one tier
    won = claim_image((10, 10), [larger, small], IDS, 0, tie_margin=0.3)
    assert (won.label[:8, :8] == 1).all()
    assert not won.large[9, 9] and won.large[0, 0]


def test_a_grown_ring_takes_only_what_no_mask_claims():
    strong = _claim("girder", 1.0, 0, 0, _square(4))
    weak = _claim("pier", 0.5, 0, 5, _square(4))  # one column apart: the girder's ring reaches into it
    won = claim_image((10, 10), [strong, weak], IDS, dilation=2)
    assert (won.label[:4, 5:9] == 2).all()  # the weaker pier's mask beats the girder's ring
    assert (won.label[:4, 4] == 1).all() and (won.part[:4, 4] == PARTS.index(Part.RING)).all()
    assert (won.part[:4, :4] == PARTS.index(Part.MASK)).all()
    assert won.label[9, 9] == 0 and won.owner[9, 9] == -1 and won.source[9, 9] == -1


def test_a_wall_continues_down_to_the_ground_below_every_mask():
    image = np.zeros((12, 10), np.uint8)
    image[:, 3] = 255  # a wall face from the window's bottom edge down
    mask = np.zeros((4, 6), bool)
    mask[:, 2:4] = True
    wall = _claim("wall", 0.9, 0, 1, mask)
    foot = _claim("pier", 0.6, 9, 2, np.ones((2, 3), bool))
    won = claim_image(image.shape, [wall, foot], IDS, 0, image)
    assert (won.label[4:9, 3] == 4).all() and (won.part[4:9, 3] == PARTS.index(Part.CONTINUATION)).all()
    assert (won.label[9:11, 3] == 2).all()  # a mask there, of a lower score, wins



def test_a_pier_drawn_at_a_shorter_pier_goes_on_down_from_its_foot_to_the_ground():
    """The template ends at a 4 m pier's foot, two blank rows above its window's edge; on a
    taller pier the shaft (two faces) goes on down to the ground line at row 30."""
    image = np.zeros((32, 12), np.uint8)
    image[2:30, 3] = image[2:30, 8] = 255
    image[2, 3:9] = image[30, :] = 255
    image[18:20, 3] = 0  # a strip hidden from the scanners, two pixels: bridged
    mask = np.zeros((12, 8), bool)
    mask[0:10, 1:7] = True  # rows 10-11 of the window are blank below the foot
    pier = _claim("pier", 0.9, 2, 2, mask)
    standing = claim_image(image.shape, [pier], IDS, 0, image, standing=frozenset({"pier"}))
    shaft = standing.part == PARTS.index(Part.CONTINUATION)
    faces = image[12:30] > 0
    assert (standing.label[12:30][faces] == 2).all() and faces.sum() == 34
    assert shaft[12:30, 8].all() and not shaft[12:, 4:8].any()  # only down the faces
    assert standing.label[31, 3] == 0  # nothing below the ground line
    alone = claim_image(image.shape, [pier], IDS, 0, image)
    assert (alone.label[12:30, 3] == 0).all()  # without: the template's foot ends it

def test_matches_are_lent_to_neighbours_without_their_template_and_not_at_reach_zero():
    mask = _square(6)
    pier = Match("cross", 1, "pier", "pier", 0.7, 0, 0, mask, 0.0, 1.0, "accepted")
    other = Match("cross", 2, "pier", "pier", 0.6, 0, 0, mask, 0.0, 1.0, "accepted")
    claims = lend({1: [pier], 2: [other]}, 4, 1)
    assert [(c.match.section, c.source) for c in claims[0]] == [(1, Source.LENT)]
    assert [(c.match.section, c.source) for c in claims[1]] == [(1, Source.OWN)]  # section 1 holds its own
    assert [(c.match.section, c.source) for c in claims[3]] == [(2, Source.LENT)]
    assert set(lend({1: [pier]}, 4, 0)) == {1}


def test_no_match_is_lent_to_a_section_where_its_template_was_refused():
    mask = _square(6)
    slab = Match("cross", 1, "approach_slab", "approach_slab", 0.8, 0, 0, mask, 0.0, 1.0, "accepted")
    # section 0: the slab's match there was refused (past the slab's end), section 2 had none
    claims = lend({1: [slab]}, 3, 1, blocked={0: {"approach_slab"}})
    assert not claims.get(0) and [(c.match.section, c.source) for c in claims[2]] == [(1, Source.LENT)]
    # another template's refusal there blocks nothing
    assert [c.source for c in lend({1: [slab]}, 3, 1, blocked={0: {"pier"}})[0]] == [Source.LENT]


def _two_slices():
    """A slicing of 2 slices of 1 x 4 pixels and 8 points, two per pixel of slice 0."""
    section = np.zeros(8, np.int32)
    col = np.repeat(np.arange(4, dtype=np.int32), 2)
    stack = np.zeros((2, 1, 4), np.uint8)
    stack[0] = 255
    return Slicing("cross", np.array([0.5, 1.5]), 1.0, section, np.zeros(8, np.int32), col, stack, ())


def _view(label, source, ring=None, large=None):
    shape = label.shape
    score = np.where(label > 0, 0.8, -1.0).astype(np.float32)
    return ViewClaims(label.astype(np.uint8), score, source.astype(np.int8),
                      np.zeros(shape, bool) if ring is None else ring, np.ones(shape, bool) if large is None else large)


def test_every_point_takes_its_pixels_claim():
    slicing = _two_slices()
    label = np.array([[[1, 1, 2, 0]], [[0, 0, 0, 0]]])
    source = np.array([[[0, 1, 0, -1]], [[-1, -1, -1, -1]]])
    points = point_claims(_view(label, source), slicing.flat_index())
    assert points.label.tolist() == [1, 1, 1, 1, 2, 2, 0, 0]
    assert points.source.tolist() == [0, 0, 1, 1, 0, 0, -1, -1]
    assert points.score.tolist()[::2] == [np.float32(0.8)] * 3 + [-1.0]


def test_ring_points_go_to_their_nearest_core_point():
    slicing = _two_slices()
    label = np.array([[[1, 5, 5, 5]], [[0, 0, 0, 0]]])
    ring = np.zeros((2, 1, 4), bool)
    ring[0, 0, 1] = True  # the guardrail's ring over the girder's pixel 1
    xyz = np.column_stack([np.repeat(np.arange(4) * 0.1, 2), np.zeros(8), np.zeros(8)])
    xyz[2:4, 0] = 0.01  # pixel 1's points lie beside the girder's
    view = _view(label, np.zeros((2, 1, 4)), ring)
    points = point_claims(view, slicing.flat_index())
    change = rings_to_cores(view, slicing.flat_index(), xyz, points.label, 0.05)
    assert change.index.tolist() == [2, 3] and change.label.tolist() == [1, 1]


def test_points_beyond_a_walls_face_take_what_the_next_slice_holds():
    rng = np.random.default_rng(3)
    n = 400
    u = np.where(np.arange(n) < 300, rng.uniform(0, 4, n), rng.uniform(0, 2, n))  # the girder ends in pixels 0, 1
    depth = np.where(np.arange(n) < 300, 0.2 + rng.normal(0, 0.002, n), rng.uniform(0.5, 1.0, n))  # face, girder end
    uh = np.column_stack([u, np.zeros(n)])
    slicing = Slicing("cross", np.array([0.5, 1.5]), 1.0, np.zeros(n, np.int32), np.zeros(n, np.int32),
                      np.floor(u).astype(np.int32), np.full((2, 1, 4), 255, np.uint8), ())
    view = _view(np.array([[[4, 4, 4, 4]], [[1, 1, 0, 0]]]), np.zeros((2, 1, 4)))
    points = point_claims(view, slicing.flat_index())
    context = split_context(slicing, uh, depth, SegmentConfig())
    change = slab_faces(view, slicing, context, points.label)
    assert change.index.tolist() == list(range(300, n)) and (change.label == 1).all()
    lent = _view(view.label, np.full((2, 1, 4), SOURCES.index(Source.LENT)))
    assert len(slab_faces(lent, slicing, context, points.label)) == 0  # only an own claim ends at its face


def _soffit_and_pipe(rng):
    """A soffit and a drain pipe whose mask reaches into the soffit's pixel row."""
    n = 6000
    soffit = np.column_stack([rng.uniform(0, 1, n), rng.uniform(-2, 2, n), rng.normal(-0.005, 0.002, n)])
    angle = rng.uniform(0, 2 * np.pi, 2000)
    pipe = np.column_stack([rng.uniform(0, 1, 2000), 0.1 * np.cos(angle), -0.135 + 0.1 * np.sin(angle)])
    sth = np.concatenate([soffit, pipe])
    config = SegmentConfig(section=SectionConfig(pixel_size=0.1, thickness=1.0))
    slicing = cross_sections(sth, 1.0, config)
    image = slicing.images[0]
    row, col = int(np.floor((image.h0 + 0.005) / 0.1)), int(np.floor((-0.6 - image.t0) / 0.1))
    mask = np.zeros((4, 24), bool)  # a small element: its mask is less than a quarter of its window
    mask[:, 4:8] = True
    in_mask = (slicing.row >= row) & (slicing.row < row + 4) & (slicing.col >= col + 4) & (slicing.col < col + 8)
    label = np.where(np.arange(len(sth)) < n, 1, 0).astype(np.uint8)
    label[in_mask] = 3
    return sth, slicing, config, element_match(mask, (row, col)), label, n


def test_only_a_small_elements_own_claim_splits_its_pixels(rng):
    sth, slicing, config, pipe, label, n = _soffit_and_pipe(rng)
    context = split_context(slicing, sth[:, 1:], None, config)
    given = label.copy()
    change = small_splits({0: [Claim(pipe, Source.OWN)]}, IDS, context, label)
    assert (label == given).all()  # read, not written
    assert len(change) > 200 and (change.index < n).all() and (change.label == 1).all()  # the soffit's points back
    assert len(small_splits({0: [Claim(pipe, Source.LENT_SMALL)]}, IDS, context, label)) == 0


def test_claim_view_claims_every_section_the_claims_reach():
    slicing = _two_slices()
    claims = {1: [_claim("pier", 0.7, 0, 1, np.ones((1, 2), bool), section=1)]}
    view = claim_view(slicing, claims, IDS, 0, 0.0)
    assert view.label[1].tolist() == [[0, 2, 2, 0]] and not view.label[0].any()
    assert (view.large[1, 0, 1:3]).all()


def test_changes_keep_the_later_label_of_a_point_and_read_over_the_labels_they_change():
    change = Change.to(np.array([5, 2, 5]), 7).then(Change.of(np.array([2]), np.array([3])))
    assert change.index.tolist() == [2, 5] and change.label.tolist() == [3, 7]
    base = np.zeros(8, np.uint8)
    assert change.over(base)[np.array([5, 2, 0])].tolist() == [7, 3, 0]
    assert not base.any()
    before, after = np.array([1, 2, 3], np.uint8), np.array([1, 4, 3], np.uint8)
    moved = Change.between(before, after)
    assert moved.index.tolist() == [1] and moved.label.tolist() == [4]


END_IDS = {"deck_slab": 1, "back_wall": 4, "approach_slab": 5}


def _end_points(rng, wall_from):
    """A bridge end in three slices of 1 m along the axis: the approach slab's top from
    station 0 to ``wall_from``, a back wall whose top is level with the road from there to
    1.6 (its face at 1.6 down to -1.5 m) and the deck from 1.6 to 3 (top and soffit).
    Returns sth, truth (5 approach slab, 4 wall, 1 deck), slicing, config, and the wall
    slice's row of a height and column of the offset -3."""
    def plane(n, s, h):
        return np.column_stack([rng.uniform(*s, n), rng.uniform(-3, 3, n), rng.normal(h, 0.003, n)])

    n_approach, n_top = int(round(1500 * wall_from)), int(round(1500 * (1.6 - wall_from)))
    approach, top = plane(n_approach, (0.0, wall_from), -0.05), plane(n_top, (wall_from, 1.6), -0.05)
    face = np.column_stack([rng.normal(1.6, 0.003, 3000), rng.uniform(-3, 3, 3000), rng.uniform(-1.5, -0.4, 3000)])
    deck = np.concatenate([plane(2100, (1.6, 3.0), -0.05), plane(2100, (1.6, 3.0), -0.35)])
    sth = np.concatenate([approach, top, face, deck])
    truth = np.concatenate([np.full(n_approach, 5), np.full(n_top + 3000, 4), np.full(4200, 1)]).astype(np.uint8)
    config = SegmentConfig(section=SectionConfig(pixel_size=0.1, thickness=1.0))
    slicing = cross_sections(sth, 1.0, config)
    image = slicing.images[1]
    row = lambda h: int(np.floor((image.h0 - h) / 0.1))  # noqa: E731
    return sth, truth, slicing, config, row, int(np.floor((-3.0 - image.t0) / 0.1))


def _bridge_end(rng, deck_behind_too=False):
    """:func:`_end_points` with a back wall 0.6 m thick (1.0-1.6). The deck's mask wins
    the road's row in the wall's slice, where the wall's mask, drawn where the road ran
    over the wall's top, stops a row short of it."""
    sth, truth, slicing, config, row, col = _end_points(rng, 1.0)
    road, soffit, wall_top, foot = row(-0.05), row(-0.35), row(-0.25), row(-1.5)
    deck_mask = np.ones((soffit - road + 1, 60), bool)
    wall_mask = np.ones((foot - wall_top + 1, 60), bool)
    claims = {
        0: [_claim("approach_slab", 0.9, road, col, np.ones((1, 60), bool), section=0)],
        1: [_claim("back_wall", 0.8, wall_top, col, wall_mask, section=1),
            _claim("deck_slab", 0.7, road, col, deck_mask, section=1)],
        2: [_claim("deck_slab", 0.9, road, col, deck_mask, section=2)],
    }
    if deck_behind_too:
        claims[0].append(_claim("deck_slab", 0.9, road, col, deck_mask, section=0))
    return sth, truth, slicing, config, claims


def test_the_deck_ending_at_a_wall_gives_the_wall_its_top_behind_the_face():
    sth, truth, slicing, config, claims = _bridge_end(np.random.default_rng(4))
    view = claim_view(slicing, claims, END_IDS, 0, 0.1)
    label = point_claims(view, slicing.flat_index()).label
    context = split_context(slicing, sth[:, 1:], sth[:, 0], config)
    slab_faces(view, slicing, context, label).apply(label)  # the soffit in front of the face back to the deck
    top = (truth == 4) & (sth[:, 2] > -0.1)
    assert (label[top] == 1).all()  # the deck's mask won the road's row over the wall
    change = wall_ends(view, claims, END_IDS, context, label, frozenset({"back_wall"}), frozenset({"deck_slab"}), 2)
    after = label.copy()
    change.apply(after)
    assert (after[top] == 4).mean() > 0.9
    deck_in_slice = (truth == 1) & (slicing.section == 1) & (label == 1)
    assert deck_in_slice.sum() > 300 and (after[deck_in_slice] == 1).all()  # the deck in front of the face stays
    assert (after[truth == 5] == label[truth == 5]).all()


def _moved_at_the_end(sth, slicing, config, claims):
    view = claim_view(slicing, claims, END_IDS, 0, 0.1)
    label = point_claims(view, slicing.flat_index()).label
    context = split_context(slicing, sth[:, 1:], sth[:, 0], config)
    return wall_ends(view, claims, END_IDS, context, label, frozenset({"back_wall"}), frozenset({"deck_slab"}), 2)


def test_a_deck_going_on_past_the_wall_keeps_its_points():
    sth, _, slicing, config, claims = _bridge_end(np.random.default_rng(4), deck_behind_too=True)
    assert len(_moved_at_the_end(sth, slicing, config, claims)) == 0


def test_a_deck_resting_on_a_wall_below_the_road_keeps_its_points():
    """A slab 0.6 m thick resting on a wall's top behind its face (an abutment's seat):
    the slab's soffit lies at the wall's top, but the slab goes on up to the road."""
    rng = np.random.default_rng(5)
    n = 2000
    deck = np.concatenate([
        np.column_stack([rng.uniform(1.0, 3.0, n), rng.uniform(-3, 3, n), rng.normal(h, 0.003, n)]) for h in (-0.05, -0.65)
    ])
    face = np.column_stack([rng.normal(1.6, 0.003, n), rng.uniform(-3, 3, n), rng.uniform(-2.0, -0.7, n)])
    approach = np.column_stack([rng.uniform(0.0, 1.0, n), rng.uniform(-3, 3, n), rng.normal(-0.05, 0.003, n)])
    sth = np.concatenate([approach, deck, face])
    config = SegmentConfig(section=SectionConfig(pixel_size=0.1, thickness=1.0))
    slicing = cross_sections(sth, 1.0, config)
    image = slicing.images[1]
    row = lambda h: int(np.floor((image.h0 - h) / 0.1))  # noqa: E731
    col = int(np.floor((-3.0 - image.t0) / 0.1))
    deck_mask = np.ones((row(-0.65) - row(-0.05) + 1, 60), bool)
    claims = {
        0: [_claim("approach_slab", 0.9, row(-0.05), col, np.ones((1, 60), bool), section=0)],
        1: [_claim("back_wall", 0.8, row(-0.75), col, np.ones((row(-2.0) - row(-0.75) + 1, 60), bool), section=1),
            _claim("deck_slab", 0.7, row(-0.05), col, deck_mask, section=1)],
        2: [_claim("deck_slab", 0.9, row(-0.05), col, deck_mask, section=2)],
    }
    behind = (sth[:, 0] < 1.55) & (np.abs(sth[:, 2] + 0.65) < 0.02)
    assert behind.sum() > 200
    assert not np.isin(_moved_at_the_end(sth, slicing, config, claims).index, np.flatnonzero(behind)).any()


def _wall_between(rng):
    """:func:`_end_points` with a back wall 0.4 m deep (1.2-1.6). In the wall's slice
    (1-2) the approach slab's mask wins the road, which there is the approach slab's, the
    wall's top and the deck's."""
    sth, truth, slicing, config, row, col = _end_points(rng, 1.2)
    road = np.ones((1, 60), bool)
    claims = {
        0: [_claim("approach_slab", 0.9, row(-0.05), col, road, section=0)],
        1: [_claim("back_wall", 0.8, row(-0.25), col, np.ones((row(-1.5) - row(-0.25) + 1, 60), bool), section=1),
            _claim("approach_slab", 0.7, row(-0.05), col, road, section=1)],
        2: [_claim("deck_slab", 0.9, row(-0.05), col, np.ones((row(-0.35) - row(-0.05) + 1, 60), bool), section=2)],
    }
    view = claim_view(slicing, claims, END_IDS, 0, 0.1)
    label = point_claims(view, slicing.flat_index()).label
    context = split_context(slicing, sth[:, 1:], sth[:, 0], config)
    return sth, truth, view, claims, context, label


def _tops(view, claims, context, label, depths):
    walls = WallDepths.of({name: (name, None, depth) for name, depth in depths.items()}, END_IDS, claims,
                          frozenset({"back_wall"}), frozenset({"deck_slab"}))
    return within_walls(view, claims, END_IDS, context, label, walls, frozenset({"deck_slab", "approach_slab"}), 2)


def test_the_road_over_a_wall_is_its_top_as_deep_behind_its_face_as_the_wall_is():
    sth, truth, view, claims, context, label = _wall_between(np.random.default_rng(6))
    top = (truth == 4) & (sth[:, 2] > -0.1)
    in_slice = context.section == 1
    assert (label[top] == 5).all() and (label[(truth == 1) & in_slice & (sth[:, 2] > -0.1)] == 5).all()
    after = label.copy()
    _tops(view, claims, context, label, {"back_wall": 0.4}).apply(after)
    assert (after[top] == 4).mean() > 0.9
    approach = (truth == 5) & in_slice
    assert approach.sum() > 200 and (after[approach] == 4).mean() < 0.2  # beyond the wall's depth
    deck = (truth == 1) & in_slice & (sth[:, 2] > -0.1)
    assert deck.sum() > 300 and not (after[deck] == 4).any()  # in front of its face


def test_a_wall_of_unknown_depth_keeps_the_road_over_it_as_it_was():
    _, _, view, claims, context, label = _wall_between(np.random.default_rng(6))
    assert len(_tops(view, claims, context, label, {})) == 0


def _wall_and_wings(rng, wall_from):
    """:func:`_end_points` with end faces at t = -2.95 and 2.95 running back from the
    wall's face at 1.6 to ``wall_from``, and wing walls there going on from them to
    station -2, matched in the slices behind the wall's. Returns sth, truth (6 wing
    wall), ids, slicing, config, claims, view, label (after the claims), context."""
    sth, truth, *_ = _end_points(rng, wall_from)
    ends = [np.column_stack([rng.uniform(*s, 800), np.full(800, t), rng.uniform(-1.5, -0.1, 800)])
            for s in ((wall_from, 1.6), (-2.0, wall_from)) for t in (-2.95, 2.95)]
    sth = np.concatenate([sth, *ends])
    truth = np.concatenate([truth, np.full(1600, 4), np.full(1600, 6)]).astype(np.uint8)
    ids = {**END_IDS, "wing_wall": 6}
    config = SegmentConfig(section=SectionConfig(pixel_size=0.1, thickness=1.0))
    slicing = cross_sections(sth, 1.0, config)
    k = int(slicing.section[np.argmin(np.abs(sth[:, 0] - 1.5))])  # the wall's slice, 1-2
    image = slicing.images[k]
    row = lambda h: int(np.floor((image.h0 - h) / 0.1))  # noqa: E731
    col = lambda t: int(np.floor((t - image.t0) / 0.1))  # noqa: E731
    wing = np.ones((row(-1.5) - row(-0.1) + 1, 1), bool)
    claims = {
        k - 2: [_claim("wing_wall", 0.9, row(-0.1), col(c), wing, section=k - 2) for c in (-2.95, 2.95)],
        k - 1: [_claim("wing_wall", 0.9, row(-0.1), col(c), wing, section=k - 1) for c in (-2.95, 2.95)],
        k: [_claim("back_wall", 0.8, row(-0.1), col(-2.95), np.ones((row(-1.5) - row(-0.1) + 1, 60), bool), section=k)],
        k + 1: [_claim("deck_slab", 0.9, row(-0.05), col(-2.95), np.ones((row(-0.35) - row(-0.05) + 1, 60), bool),
                       section=k + 1)],
    }
    view = claim_view(slicing, claims, ids, 0, 0.1)
    label = point_claims(view, slicing.flat_index()).label
    return sth, truth, ids, slicing, config, claims, view, label, split_context(slicing, sth[:, 1:], sth[:, 0], config)


def test_a_walls_end_faces_stay_its_own_as_deep_as_the_wall_where_a_wing_wall_goes_on_from_them():
    sth, _, ids, slicing, _, claims, view, label, context = _wall_and_wings(np.random.default_rng(7), 1.2)
    end_faces = np.zeros(len(sth), bool)
    end_faces[-3200:-1600] = True
    assert (label[end_faces] == 4).mean() > 0.9
    walls = WallDepths.of({"back_wall": ("back_wall", 0.4, None)}, ids, claims, frozenset({"back_wall"}),
                          frozenset({"deck_slab"}))
    for known, kept in ((None, 0.2), (walls, 0.9)):
        after = label.copy()
        slab_faces(view, slicing, context, label, known).apply(after)
        share = (after[end_faces] == 4).mean()
        assert share < kept if known is None else share > kept


def test_a_wall_deeper_than_its_slice_takes_back_from_the_wing_walls_what_lies_within_its_depth():
    """A back wall 1.5 m deep: in the slice behind its own, the wing walls' masks win its
    end faces; within its depth they are the wall's, beyond it the wing walls'."""
    sth, truth, ids, slicing, config, claims, view, label, context = _wall_and_wings(np.random.default_rng(8), 0.1)
    end_faces = np.zeros(len(sth), bool)
    end_faces[-3200:-1600] = True
    behind = end_faces & (sth[:, 0] < 1.0)  # in the slice before the wall's
    assert behind.sum() > 600 and (label[behind] == 6).all()
    wings = (truth == 6) & (sth[:, 0] < 0.0)  # beyond its depth and the tolerance
    walls = WallDepths.of({"back_wall": ("back_wall", 1.5, None), "wing_wall": ("wing_wall", None, None)}, ids, claims,
                          frozenset({"back_wall", "wing_wall"}), frozenset({"deck_slab"}))
    after = label.copy()
    within_walls(view, claims, ids, context, label, walls, frozenset({"deck_slab", "approach_slab"}), 2).apply(after)
    assert (after[behind] == 4).mean() > 0.9
    assert (after[wings] == label[wings]).all()


def test_a_line_taken_off_a_small_elements_mask_stays_its_own_where_no_mask_claims_it():
    """A wing wall's top is level with the road: the road's line runs on through the
    wall's top row, which is taken off its mask; where the approach slab's mask stops
    short of the wall, that row is still the wall's, ring-wise."""
    image = np.zeros((12, 30), np.uint8)
    image[1, :] = 255  # the road, on through the wall's top
    image[1:11, 3] = 255  # the wall's outer face
    mask = np.zeros((12, 30), bool)
    mask[1, 1:6] = True
    mask[1:11, 3] = True
    wall = _claim("wall", 0.9, 0, 0, mask)
    road = np.zeros((1, 20), bool)
    road[:] = True
    slab = _claim("girder", 0.9, 1, 10, road)
    won = claim_image(image.shape, [wall, slab], IDS, 1, image, walls=frozenset({"wall"}))
    assert (won.label[1, 1:6] == 4).all()
    assert (won.part[1, 1:6] == PARTS.index(Part.OUTLINE)).all()  # its own, not noise around it
    assert won.part[1, 6] == PARTS.index(Part.RING)
    assert (won.label[2:11, 3] == 4).all() and (won.part[2:11, 3] == PARTS.index(Part.MASK)).all()
    assert (won.label[1, 10:30] == 1).all()
    over = _claim("girder", 0.5, 1, 0, np.ones((1, 30), bool))  # a mask over the whole road: its row
    won = claim_image(image.shape, [wall, over], IDS, 1, image, walls=frozenset({"wall"}))
    assert (won.label[1, :] == 1).all()
    small = claim_image(image.shape, [wall, slab], IDS, 1, image)  # a bearing's line is what it touches
    assert small.label[1, 1] == 0 and small.label[1, 5] == 0
