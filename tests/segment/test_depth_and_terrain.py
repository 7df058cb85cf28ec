"""Splits across the slab where a wall's mask fills the image of the slice in which the
girder ends, and the terrain grown up a steep embankment."""

import dataclasses

import numpy as np
import pytest

from bridgetwin.core.errors import ParameterError
from bridgetwin.segment.config import ClaimConfig, GroundConfig, SplitConfig, SegmentConfig
from bridgetwin.segment.refine import drop_ground, ground_points, grow_labels, open_road, split_context, split_depth
from bridgetwin.segment.sections import Slicing

WALL, GIRDER = 4, 1


def _context(uh, depth, section, config=SegmentConfig()):
    """The split context of points ``uh`` (N, 2) at ``depth`` (N,) in slices ``section`` (N,)."""
    none = np.full(len(uh), -1, np.int32)
    slicing = Slicing("cross", np.zeros(1), 1.0, section, none, none, np.zeros((1, 1, 1), np.uint8), ())
    return split_context(slicing, uh, depth, config)


def _slab(rng):
    """A slice 1 m thick holding an abutment wall's face at depth 0.22 m and a girder end
    from 0.32 m on (the abutment gap), both in the same pixels of the section image.
    Returns uh (N, 2), depth (N,), truth (N,) and in_girder (N,): points in pixels where the
    next slice holds the girder."""
    face = np.column_stack([rng.uniform(-6, 6, 20000), rng.uniform(-4, 0, 20000)])
    face_depth = 0.22 + rng.normal(0, 0.003, 20000)
    n = 6000
    side = rng.integers(0, 3, n)  # the girder's two webs and its bottom slab, seen along the axis
    u = np.where(side == 0, -2.0, np.where(side == 1, 2.0, rng.uniform(-2, 2, n)))
    h = np.where(side == 2, -2.0, rng.uniform(-2, -0.3, n))
    girder = np.column_stack([u, h])
    girder_depth = rng.uniform(0.32, 1.0, n)
    uh = np.concatenate([face, girder])
    depth = np.concatenate([face_depth, girder_depth])
    truth = np.repeat([WALL, GIRDER], [len(face), n]).astype(np.uint8)
    in_girder = ((np.abs(np.abs(uh[:, 0]) - 2.0) < 0.1) & (uh[:, 1] > -2.1) & (uh[:, 1] < -0.3)) | (
        (np.abs(uh[:, 1] + 2.0) < 0.1) & (np.abs(uh[:, 0]) <= 2.1))
    return uh, depth, truth, in_girder


def test_a_girder_end_behind_an_abutment_wall_face_goes_back_to_the_girder(rng):
    uh, depth, truth, in_girder = _slab(rng)
    assert in_girder[truth == WALL].sum() > 50  # the wall's face shares the girder's pixels
    section = np.zeros(len(uh), np.int32)
    own = np.ones(len(uh), bool)  # the wall's own mask won every pixel
    beyond = np.where(in_girder, GIRDER, 0).astype(np.uint8)
    label = np.full(len(uh), WALL, np.uint8)
    change = split_depth(_context(uh, depth, section), label, own, beyond, 1)
    assert (label == WALL).all()  # the labels it reads stay as they were: the caller applies the change
    change.apply(label)
    assert (label[truth == GIRDER] == GIRDER).mean() > 0.99
    assert (label[truth == WALL] == WALL).all()  # the face in the shared pixels stays the wall's
    before = np.full(len(uh), WALL, np.uint8)
    split_depth(_context(uh, depth, section), before, own, beyond, -1).apply(before)
    assert (before == WALL).all()  # the slice before the face: nothing of the wall lies beyond it there
    off = np.full(len(uh), WALL, np.uint8)
    split_depth(_context(uh, depth, section, SegmentConfig(split=SplitConfig(depth_tolerance=None))), off, own, beyond, 1).apply(off)
    assert (off == WALL).all()
    lent = np.full(len(uh), WALL, np.uint8)
    split_depth(_context(uh, depth, section), lent, np.zeros(len(uh), bool), beyond, 1).apply(lent)
    assert (lent == WALL).all()  # pixels not won by a larger element's own match are left alone


def test_a_winner_that_is_no_face_across_the_slab_keeps_its_points(rng):
    uh, depth, truth, in_girder = _slab(rng)
    depth = np.where(truth == WALL, rng.uniform(0.0, 1.0, len(uh)), depth)  # a body filling the slab
    label = np.full(len(uh), WALL, np.uint8)
    change = split_depth(_context(uh, depth, np.zeros(len(uh), np.int32)), label, np.ones(len(uh), bool),
                         np.where(in_girder, GIRDER, 0).astype(np.uint8), 1)
    assert len(change) == 0


def _embankment(rng):
    """Flat ground for 8 m, then rising at 0.8 (steeper than ``ground_slope``) to 3.2 m,
    then flat; an abutment seat top 1.5 m above that ground from station 14 to 16, behind a
    vertical face. Returns sth (N, 3) and the part of every point (0 ground, 1 face, 2 seat top)."""
    s = rng.uniform(0, 20, 40000)
    s = s[(s < 14) | (s > 16)]
    t = rng.uniform(-4, 4, len(s))
    ground = np.column_stack([s, t, np.clip(0.8 * (s - 8), 0.0, 3.2) + rng.normal(0, 0.003, len(s))])
    face = np.column_stack([np.full(3000, 14.0), rng.uniform(-4, 4, 3000), rng.uniform(3.2, 4.7, 3000)])
    top = np.column_stack([rng.uniform(14, 16, 4000), rng.uniform(-4, 4, 4000), np.full(4000, 4.7)])
    sth = np.concatenate([ground, face, top])
    return sth, np.repeat([0, 1, 2], [len(ground), len(face), len(top)])


def test_the_terrain_grows_up_a_steep_embankment_but_not_onto_a_seat_top(rng):
    sth, part = _embankment(rng)
    everything = np.ones(len(sth), bool)
    on = ground_points(sth, everything, SegmentConfig())
    stiff = ground_points(sth, everything, SegmentConfig(ground=GroundConfig(ground_step=None)))
    upper = (part == 0) & (sth[:, 0] > 12)  # the ground at the top of the rise
    rise = (part == 0) & (sth[:, 0] > 11.5) & (sth[:, 0] < 12)
    assert on[upper].mean() > 0.99 and stiff[upper].mean() < 0.9  # the slope test alone stops partway up
    assert on[rise].mean() > 0.4 and not stiff[rise].any()  # (a 0.25 m cell there rises 0.2 m)
    assert on[(part == 0) & (sth[:, 0] < 8)].all()
    assert not on[part == 2].any()  # the seat top behind its vertical face is no terrain
    assert not on[(part == 1) & (sth[:, 2] > 3.35)].any()


def test_ground_step_and_depth_tolerance_are_checked():
    with pytest.raises(ParameterError, match="ground_step"):
        SegmentConfig(ground=GroundConfig(ground_step=0.0))
    with pytest.raises(ParameterError, match="depth_tolerance"):
        SegmentConfig(split=SplitConfig(depth_tolerance=-0.05))


def test_a_small_element_never_grows_into_the_pier_top_it_stands_on():
    step = 0.1
    s, t = np.meshgrid(np.arange(0.0, 2.5, step), np.arange(-1.0, 1.0, step))
    pier_top = np.column_stack([s.ravel(), t.ravel(), np.full(s.size, -3.5)])
    bs, bh = np.meshgrid(np.arange(1.0, 1.6, step), np.arange(-3.45, -3.1, 0.05))
    bearing = np.column_stack([bs.ravel(), np.full(bs.size, 1.0), bh.ravel()])  # its side face
    sth = np.vstack([pier_top, bearing])
    label = np.zeros(len(sth), np.uint8)
    label[len(pier_top):] = 9
    config = SegmentConfig(claim=ClaimConfig(grow_reach=0.25, grow_steps=4), ground=GroundConfig(ground_clearance=None))
    fixed = np.zeros(256, bool)
    fixed[9] = True
    assert (grow_labels(sth, label, config)[: len(pier_top)] == 9).sum() > 50  # a metre of pier top
    assert (grow_labels(sth, label, config, fixed=fixed) == label).all()


def test_labels_grow_a_metre_into_an_unclaimed_wall_face_but_never_into_the_terrain():
    step = 0.1
    s, h = np.meshgrid(np.arange(0.0, 4.0, step), np.arange(0.05, 3.0, step))
    wall = np.column_stack([s.ravel(), np.full(s.size, 5.0), h.ravel()])  # upright, along the axis
    gs, gt = np.meshgrid(np.arange(-2.0, 6.0, step), np.arange(2.0, 8.0, step))
    terrain = np.column_stack([gs.ravel(), gt.ravel(), np.zeros(gs.size)])
    far = np.column_stack([np.full(20, 9.0), np.full(20, 5.0), np.linspace(1.0, 2.0, 20)])  # a post 5 m off
    sth = np.vstack([wall, terrain, far])
    label = np.zeros(len(sth), np.uint8)
    label[: len(wall)][wall[:, 0] < 2.0] = 7  # the match claimed the first two metres
    grown = grow_labels(sth, label, SegmentConfig(claim=ClaimConfig(grow_reach=0.25, grow_steps=4)))
    on_wall = grown[: len(wall)]
    reached = wall[on_wall == 7, 0].max()
    assert 2.6 <= reached <= 2.0 + 4 * 0.25  # four steps of at most 0.25 m (0.2 on this 0.1 m grid)
    assert (grown[len(wall) : len(wall) + len(terrain)] == 0).all()
    assert (grown[-20:] == 0).all()
    assert (grow_labels(sth, label, SegmentConfig(claim=ClaimConfig(grow_reach=None))) == label).all()
    # without a terrain rule the labels grow into the ground next to the wall's foot too
    no_terrain = grow_labels(sth, label, SegmentConfig(claim=ClaimConfig(grow_reach=0.25, grow_steps=4),
                                                       ground=GroundConfig(ground_clearance=None)))
    assert (no_terrain[len(wall) : len(wall) + len(terrain)] == 7).any()
    assert (no_terrain[-20:] == 0).all()


def _bridge_end(rng):
    """A road at h = 0 (t -5..5) from s = -14 to 12: between wing walls (t = +-5, s -6..0,
    h -3..0, their outer faces scanned) on the approach slab, beyond them on an embankment
    whose slopes run down 1:1.5 to the terrain at h = -3. Returns sth and the truth:
    1 approach slab, 2 wing wall, 3 ground (the road beyond the walls, the slopes, the
    terrain)."""
    def grid(s0, s1, t0, t1, step=0.1):
        s, t = np.meshgrid(np.arange(s0, s1, step), np.arange(t0, t1 + 1e-9, step), indexing="ij")
        return s.ravel(), t.ravel()
    parts = []
    s, t = grid(-14, 12, -5, 5)
    parts.append((np.column_stack([s, t, np.zeros_like(s)]), np.where(s >= -6, 1, 3)))
    for side in (-1, 1):
        s, h = grid(-6, 0, -3, 0)
        parts.append((np.column_stack([s, np.full_like(s, 5.05 * side), h]), np.full(len(s), 2)))
        s, t = grid(-14, -6, 5, 9.5)
        parts.append((np.column_stack([s, side * t, -(t - 5) / 1.5]), np.full(len(s), 3)))
        s, t = grid(-14, 12, 9.6, 14)
        parts.append((np.column_stack([s, side * t, np.full_like(s, -3.0)]), np.full(len(s), 3)))
        s, t = grid(-6, 12, 5.2, 9.5)
        parts.append((np.column_stack([s, side * t, np.full_like(s, -3.0)]), np.full(len(s), 3)))
    sth = np.vstack([p for p, _ in parts]) + rng.normal(0.0, 0.01, (sum(len(p) for p, _ in parts), 3))
    return sth, np.concatenate([k for _, k in parts])


def test_the_road_on_the_embankment_beyond_the_wing_walls_is_ground_the_approach_slab_is_not(rng):
    sth, truth = _bridge_end(rng)
    road = np.abs(sth[:, 2]) <= 0.1
    label = np.where(road, 1, np.where(truth == 2, 2, 0)).astype(np.uint8)  # the slab's mask spilled onto the embankment
    classes = {1: "approach_slab", 2: "wing_wall"}
    dropped = drop_ground(sth, label, classes, SegmentConfig())
    beyond = road & (truth == 3) & (sth[:, 0] < -6.5)
    slab = truth == 1
    assert dropped[beyond].mean() > 0.95
    assert not dropped[slab].any()
    assert open_road(sth, SegmentConfig())[slab].sum() == 0
    # without the terrain growing up the slopes, nothing tells the road from the slab
    config = SegmentConfig(ground=GroundConfig(ground_step=None))
    assert drop_ground(sth, label, classes, config)[beyond].mean() < 0.05


def test_a_wing_walls_mask_on_the_embankment_slope_beside_it_goes_back_to_the_ground(rng):
    sth, truth = _bridge_end(rng)
    slope = (truth == 3) & (sth[:, 2] < -0.2) & (sth[:, 2] > -2.9) & (sth[:, 0] > -8.0)  # the slope at the walls' end
    wall = truth == 2
    label = np.where(slope | wall, 2, 0).astype(np.uint8)  # the wall's mask spilled onto the slope beside it
    dropped = drop_ground(sth, label, {2: "wing_wall"}, SegmentConfig())
    assert dropped[slope].mean() > 0.95
    assert dropped[wall & (sth[:, 2] > -2.6)].mean() < 0.02  # the wall itself stands
    flat = SegmentConfig(ground=GroundConfig(ground_step=None))  # each cell's own lowest point only
    assert drop_ground(sth, label, {2: "wing_wall"}, flat)[slope].mean() < 0.8


def _deck_and_embankment(rng):
    """The road at h = 0 (t -5..5) from s = -10 to 40: on an embankment before s = 0, whose
    slopes run down 1:1.5 to the valley at h = -8, and on the deck over the valley after it
    (the valley floor scanned under the deck)."""
    s = rng.uniform(-10, 40, 60000)
    t = rng.uniform(-17, 17, len(s))
    on_road = np.abs(t) <= 5
    h = np.where(on_road, 0.0, np.where(s < 0, np.maximum(-8.0, -(np.abs(t) - 5) / 1.5), -8.0))
    under = (s >= 0) & on_road  # the valley floor under the deck
    valley = np.column_stack([s[under], t[under], np.full(under.sum(), -8.0)])
    return np.vstack([np.column_stack([s, t, h]), valley]) + rng.normal(0, 0.01, (len(s) + len(valley), 3))


def test_a_slab_lying_on_the_ground_is_matched_on_the_embankment_but_not_over_the_valley(rng):
    from bridgetwin.core.types import SectionImage
    from bridgetwin.segment.match import Match
    from bridgetwin.segment.refine import off_the_ground, terrain_of

    sth = _deck_and_embankment(rng)
    config = SegmentConfig()
    terrain = terrain_of(sth, config)
    images = tuple(SectionImage(np.zeros((100, 300), np.uint8), 0.1, -15.0, 2.0, station, 1.0) for station in (-5.0, 20.0))
    slab = np.ones((3, 100), bool)  # 10 m wide, 0.3 m thick, its top at the road's level
    matches = [Match("cross", k, "approach_slab_1", "approach_slab", 0.9, 20, 100, slab, 0.0, 1.0, "accepted")
               for k in (0, 1)]
    kept = np.ones(2, bool)
    assert off_the_ground(matches, kept, images, terrain, config).tolist() == [False, True]
    # a class that does not lie on the ground, or the rule off, keeps both
    deck = [Match("cross", k, "deck_1", "deck_slab", 0.9, 20, 100, slab, 0.0, 1.0, "accepted") for k in (0, 1)]
    assert not off_the_ground(deck, kept, images, terrain, config).any()
    off = SegmentConfig(match=dataclasses.replace(config.match, lying_reach=None))
    assert not off_the_ground(matches, kept, images, terrain, off).any()


def test_the_span_runs_where_the_valley_lies_under_the_axis_and_end_elements_stand_near_its_ends(rng):
    from bridgetwin.segment.deck import away_from_ends
    from bridgetwin.segment.match import Match
    from bridgetwin.segment.refine import span_ends, terrain_of

    sth = _deck_and_embankment(rng)  # the embankment up to s = 0, the deck over the valley to s = 40
    config = SegmentConfig()
    first, last = span_ends(terrain_of(sth, config), config.match.end_clearance)
    assert abs(first - 0.0) < 0.5 and last > 39.5
    stations = np.array([-3.0, 20.0, 38.0])
    wall = np.ones((10, 10), bool)
    abutments = [Match("cross", k, "abutment_1", "abutment", 0.9, 0, 0, wall, 0.0, 1.0, "accepted") for k in range(3)]
    kept = np.ones(3, bool)
    # mid-span, 20 m from both ends, an "abutment" is a pier's head; near the ends it stands
    assert away_from_ends(abutments, kept, stations, (first, last), config).tolist() == [False, True, False]
    piers = [Match("cross", k, "pier_1", "pier", 0.9, 0, 0, wall, 0.0, 1.0, "accepted") for k in range(3)]
    assert not away_from_ends(piers, kept, stations, (first, last), config).any()
    assert not away_from_ends(abutments, kept, stations, None, config).any()  # no span seen: no rule
    # ground everywhere near the road's level: no span
    flat = np.column_stack([rng.uniform(-10, 40, 5000), rng.uniform(-5, 5, 5000), np.zeros(5000)])
    assert span_ends(terrain_of(flat, config), config.match.end_clearance) is None


def test_a_wall_across_the_axis_keeps_at_each_end_only_its_run_of_sections_nearest_the_span():
    from bridgetwin.segment.deck import behind_the_end_run
    from bridgetwin.segment.match import Match

    stations = np.arange(-12.0, 53.0, 1.0)  # sections a metre apart; the span from 0 to 40
    at = {float(s): k for k, s in enumerate(stations)}
    wall = np.ones((10, 10), bool)
    # the back wall at each end (-1, and 41-42), and its template on the embankment's road
    # beyond them (-10..-7 and 47..49, after a gap)
    where = [-10.0, -9.0, -8.0, -7.0, -1.0, 41.0, 42.0, 47.0, 48.0, 49.0]
    walls = [Match("cross", at[s], "back_wall_1", "back_wall", 0.9, 0, 0, wall, 0.0, 1.0, "accepted") for s in where]
    kept = np.ones(len(walls), bool)
    config = SegmentConfig()
    dropped = behind_the_end_run(walls, kept, stations, (0.0, 40.0), config)
    assert [s for s, d in zip(where, dropped) if not d] == [-1.0, 41.0, 42.0]
    # holes of a few metres stay one run (a wing wall's design template matching its wall)
    long_wall = [Match("cross", at[s], "wing_wall_1", "wing_wall", 0.9, 0, 0, wall, 0.0, 1.0, "accepted")
                 for s in (-9.0, -6.0, -4.0, -3.0, -1.0)]
    assert not behind_the_end_run(long_wall, np.ones(5, bool), stations, (0.0, 40.0), config).any()
    # a class along the axis (an approach slab) is no such wall; no span: no rule; rule off
    slabs = [dataclasses.replace(m, class_name="approach_slab") for m in walls]
    assert not behind_the_end_run(slabs, kept, stations, (0.0, 40.0), config).any()
    assert not behind_the_end_run(walls, kept, stations, None, config).any()
    off = SegmentConfig(match=dataclasses.replace(config.match, end_run_gap=None))
    assert not behind_the_end_run(walls, kept, stations, (0.0, 40.0), off).any()


def test_an_end_element_ends_where_its_accepted_matches_end():
    from bridgetwin.segment.deck import past_the_accepted
    from bridgetwin.segment.match import Match

    stations = np.arange(-12.0, 53.0, 1.0)
    at = {float(s): k for k, s in enumerate(stations)}
    slab = np.ones((3, 100), bool)
    # an approach slab at each end, accepted on it and uncertain on the road beyond it;
    # one uncertain slice between accepted ones (a parked car) stays
    scores = {-9.0: 0.66, -8.0: 0.70, -7.0: 0.86, -6.0: 0.70, -5.0: 0.9, -1.0: 0.93,
              41.0: 0.94, 44.0: 0.88, 45.0: 0.72, 46.0: 0.68}
    slabs = [Match("cross", at[s], "approach_slab_1", "approach_slab", v, 0, 0, slab, 0.0, 1.0,
                   "accepted" if v > 0.75 else "uncertain") for s, v in scores.items()]
    kept = np.ones(len(slabs), bool)
    config = SegmentConfig()
    dropped = past_the_accepted(slabs, kept, stations, (0.0, 40.0), config)
    assert [s for s, d in zip(scores, dropped) if d] == [-9.0, -8.0, 45.0, 46.0]
    # an end with fewer than two accepted matches keeps its uncertain ones (one accepted on
    # the deck's end, the slab itself uncertain all along); a class not at the ends keeps all
    one = [dataclasses.replace(slabs[0], section=at[-0.0], score=0.8, status="accepted"), *slabs[:2]]
    assert not past_the_accepted(one, np.ones(3, bool), stations, (0.0, 40.0), config).any()
    decks = [dataclasses.replace(m, class_name="deck_slab") for m in slabs]
    assert not past_the_accepted(decks, kept, stations, (0.0, 40.0), config).any()
    off = SegmentConfig(match=dataclasses.replace(config.match, end_tail_classes=()))
    assert not past_the_accepted(slabs, kept, stations, (0.0, 40.0), off).any()


def test_a_class_along_the_axis_grows_only_where_its_section_lies():
    """Two girder webs end at a wall face across the axis, which no match claimed: grown
    freely, the webs' class spreads a metre over the face (on a bridge, far enough to join
    two girders into one instance); kept to the pixels its matches won, it stays on them."""
    step = 0.1
    s, h = np.meshgrid(np.arange(0.0, 10.0, step), np.arange(-1.0, -0.39, step))
    webs = np.vstack([np.column_stack([s.ravel(), np.full(s.size, t), h.ravel()]) for t in (-1.4, 1.4)])
    ft, fh = np.meshgrid(np.arange(-2.0, 2.01, step), np.arange(-1.0, -0.39, step))
    face = np.column_stack([np.full(ft.size, 10.05), ft.ravel(), fh.ravel()])
    sth = np.vstack([webs, face])
    label = np.zeros(len(sth), np.uint8)
    label[: len(webs)] = 5
    config = SegmentConfig(claim=ClaimConfig(grow_reach=0.25, grow_steps=4), ground=GroundConfig(ground_clearance=None))
    on_webs = np.abs(np.abs(sth[:, 1]) - 1.4) <= 0.15  # the pixels the girders' matches won, and the next
    free = grow_labels(sth, label, config)[len(webs):]
    kept = grow_labels(sth, label, config, within=lambda points, classes: (classes != 5) | on_webs[points])[len(webs):]
    away = ~on_webs[len(webs):]
    assert (free[away] == 5).sum() > 50
    assert not (kept[away] == 5).any() and (kept[~away] == 5).all()


def test_a_wall_of_known_depth_keeps_only_the_sections_within_its_depth_of_its_best_match():
    from bridgetwin.segment.deck import deeper_than_the_wall
    from bridgetwin.segment.match import Match

    stations = np.arange(-12.0, 53.0, 1.0)  # sections a metre apart; the span from 0 to 40
    at = {float(s): k for k, s in enumerate(stations)}
    wall = np.ones((10, 10), bool)
    # a back wall 0.6 m deep best matched at -1, its template on the road of the approach
    # (-6..-2) and over the deck's first metres (0, 1); at the far end best at 41
    scored = {-6.0: 0.6, -5.0: 0.6, -4.0: 0.62, -3.0: 0.6, -2.0: 0.7, -1.0: 0.9, 0.0: 0.65, 1.0: 0.6,
              41.0: 0.8, 42.0: 0.7, 43.0: 0.6}
    walls = [Match("cross", at[s], "back_wall_1", "back_wall", score, 0, 0, wall, 0.0, 1.0, "uncertain")
             for s, score in scored.items()]
    kept = np.ones(len(walls), bool)
    config = SegmentConfig()
    dropped = deeper_than_the_wall(walls, kept, stations, (0.0, 40.0), {"back_wall": 0.6}, 1.0, config)
    assert [s for s, d in zip(scored, dropped) if not d] == [-2.0, -1.0, 0.0, 41.0, 42.0]
    # a wall of unknown depth, or no span seen: no rule
    assert not deeper_than_the_wall(walls, kept, stations, (0.0, 40.0), {}, 1.0, config).any()
    assert not deeper_than_the_wall(walls, kept, stations, None, {"back_wall": 0.6}, 1.0, config).any()
