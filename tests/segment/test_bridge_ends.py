"""The bridge ends: an approach slab lying in the road and wall tops level with the
embankment keep their labels on the terrain; derive cuts an approach slab from where it
runs on alone (not from the back-wall slice) and an abutment seat from the slice holding
its whole face."""

import numpy as np
import pytest

from bridgetwin.core.types import Alignment, PointCloud
from bridgetwin.segment.config import GroundConfig, SegmentConfig
from bridgetwin.segment.refine import drop_ground
from bridgetwin.segment.templates import DeriveConfig, derive_templates

CLASSES = {1: "deck_slab", 2: "back_wall", 3: "wing_wall", 4: "approach_slab", 5: "abutment", 6: "pier"}


def _plane(s, t, h, step=0.05):
    """Points on an axis-aligned rectangle: each of s, t, h a (lo, hi) range or a value."""
    axes = [np.arange(v[0], v[1] + 1e-9, step) if isinstance(v, tuple) else np.array([v]) for v in (s, t, h)]
    grid = np.meshgrid(*axes, indexing="ij")
    return np.column_stack([g.ravel() for g in grid])


def _cloud(parts: dict[int, list[np.ndarray]]) -> tuple[np.ndarray, np.ndarray]:
    sth = np.vstack([np.vstack(p) for p in parts.values()])
    label = np.concatenate([np.full(sum(len(q) for q in p), k, np.uint8) for k, p in parts.items()])
    return sth, label


def test_an_element_top_at_the_terrain_keeps_its_label_a_foot_gives_the_ground_back(rng):
    # the road (unlabeled) runs on at h = 0 behind an approach slab lying in it (s -6..-1)
    # and past a wall standing on it (s -12..-10); a pier stands on ground at h = -5; the
    # masks of wall and pier took the ground within 0.2 m of their feet
    sth, label = _cloud({
        0: [_plane((-16.0, -6.05), (-5.0, 5.0), 0.0), _plane((-0.95, 20.0), (-9.0, 9.0), -5.0)],
        3: [_plane((-12.0, -10.0), 0.0, (0.05, 2.0)), _plane((-12.2, -9.8), (-0.2, 0.2), 0.0)],
        4: [_plane((-6.0, -1.0), (-5.0, 5.0), 0.0)],
        6: [_plane((9.0, 11.0), 0.0, (-4.95, -1.0)), _plane((8.8, 11.2), (-0.2, 0.2), -5.0)],
    })
    sth = sth + rng.normal(0.0, 0.003, sth.shape)
    slab = label == 4
    dropped = drop_ground(sth, label, CLASSES, SegmentConfig())
    assert dropped[slab].mean() < 0.02  # the slab's top is the road: it stays the slab
    for key, foot in ((3, 0.02), (6, -4.9)):  # the ground at a foot goes back to the ground
        assert dropped[(label == key) & (sth[:, 2] < foot)].mean() > 0.9
        assert not dropped[(label == key) & (sth[:, 2] > foot + 0.4)].any()
    # without the rule every point of the slab counted as terrain
    assert drop_ground(sth, label, CLASSES, SegmentConfig(ground=GroundConfig(ground_rise=None)))[slab].mean() > 0.9


def _abutment(skew: float = 0.02) -> tuple[PointCloud, Alignment]:
    """An abutment at s = 0 of an axis along +x: deck on a seat, a back wall face at s = 0,
    the approach slab behind it at road level (h = 0) between two wing walls, the seat's
    front face at s = 1.5 + ``skew`` t (the axis a little off square to it)."""
    def plane(s, t, h):
        return _plane(s, t, h, step=0.08)

    face = plane(0.0, (-4.8, 4.8), (-3.0, 0.5))
    face[:, 0] = 1.5 + skew * face[:, 1]
    sth, label = _cloud({
        1: [plane((0.1, 10.0), (-5.0, 5.0), 0.5), plane((0.1, 10.0), (-5.0, 5.0), -0.3)],
        2: [plane(0.0, (-4.8, 4.8), (-0.3, 0.5))],
        3: [plane((-6.0, 0.0), t, (-3.0, 0.5)) for t in (-5.0, 5.0)],
        4: [plane((-5.0, -0.05), (-4.8, 4.8), 0.5)],
        5: [face, plane((0.0, 1.5), (-4.8, 4.8), -0.35), plane(0.0, (-4.8, 4.8), (-3.0, -0.35))],
    })
    # (s, t, h) -> (x, y, z) for an axis along +x starting at x = -20: y = -t
    cloud = PointCloud(np.column_stack([sth[:, 0], -sth[:, 1], sth[:, 2]]), label=label,
                       classes={k: v for k, v in CLASSES.items() if k != 6}, source="abutment.laz")
    return cloud, Alignment(np.array([[-20.0, 0.0, 0.0], [20.0, 0.0, 0.0]]))


def _template(templates, name):
    return next(t for t in templates if t.class_name == name)


def test_an_approach_slab_is_cut_behind_the_back_wall_without_the_wall_face_as_context():
    cloud, axis = _abutment()
    templates = derive_templates(cloud, axis, 20.0, DeriveConfig())  # the back wall's station
    slab = _template(templates, "approach_slab")
    rows = np.flatnonzero(slab.mask.any(axis=1))
    cols = np.flatnonzero(slab.mask.any(axis=0))
    below = slab.image[rows[-1] + 2:, cols[0] + 3 : cols[-1] - 2]
    # behind the wall nothing lies under the slab: no wall face filling the window below it
    assert below.size > 0 and (below > 0).mean() < 0.05
    wall = _template(templates, "back_wall")
    assert wall.mask.sum() > 0  # the wall itself still gets its template at the station


def test_an_abutment_seat_is_cut_from_the_slice_holding_its_whole_face():
    cloud, axis = _abutment()
    # the nearest slice to s = 2.2 that reaches the face (centred 2.0) holds only half of it
    seat = _template(derive_templates(cloud, axis, 22.2, DeriveConfig()), "abutment")
    cols = np.flatnonzero(seat.mask.any(axis=0))
    assert (cols[-1] - cols[0] + 1) * seat.pixel_size > 0.9 * 9.6


def test_a_wall_standing_lowest_in_its_slice_is_matched_at_its_own_station():
    from bridgetwin.segment.config import MatchConfig
    from bridgetwin.segment.objects import segment_cloud

    cloud, axis = _abutment()
    seat = _template(derive_templates(cloud, axis, 22.2, DeriveConfig()), "abutment")
    # the seat's face reaches the lowest point of the slice (h = -3: no ground scanned in
    # front of it); its window still ends a blank row below it
    assert not seat.mask[-1].any() and seat.mask[-2].any()
    result = segment_cloud(cloud, [seat], axis, SegmentConfig(match=MatchConfig(uncertain="accept")))
    labeled = result.cloud.classes
    got = np.array([labeled.get(int(k)) for k in result.cloud.label]) == "abutment"
    assert got[cloud.label == 5].mean() > 0.5


def test_a_thin_wall_standing_lowest_in_its_slice_is_matched_along_its_length():
    """The wing walls are thin (a face a pixel wide in every section) and scanned down
    to h = -3, the slice's lowest point. Their templates end a blank row below them, so
    matching does not ask for points going on below a wall that stands in the ground."""
    from bridgetwin.segment.config import MatchConfig
    from bridgetwin.segment.objects import segment_cloud

    cloud, axis = _abutment()
    walls = [t for t in derive_templates(cloud, axis, 17.0, DeriveConfig()) if t.class_name == "wing_wall"]
    assert walls and all(not w.mask[-1].any() and w.mask[-2].any() for w in walls)
    result = segment_cloud(cloud, walls, axis, SegmentConfig(match=MatchConfig(uncertain="accept")))
    got = np.array([result.cloud.classes.get(int(k)) for k in result.cloud.label]) == "wing_wall"
    assert got[cloud.label == 3].mean() > 0.8


def test_a_wall_lowest_in_the_whole_cloud_fits_its_sections_though_its_window_reaches_below_it():
    from bridgetwin.core.types import Template
    from bridgetwin.segment.match import fits_somewhere, variants

    cloud, axis = _abutment(skew=0.3)
    seat = _template(derive_templates(cloud, axis, 22.2, DeriveConfig()), "abutment")
    assert not seat.image[-1].any() and not seat.mask[-1].any()  # the blank row under it
    h, w = seat.image.shape
    config = SegmentConfig()
    assert fits_somewhere(variants(seat, seat.pixel_size, config), (h - 1, w))  # sections as high as the cloud
    drawn = Template(np.full((h, w), 255, np.uint8), np.ones((h, w), bool), "abutment", seat.pixel_size)
    assert not fits_somewhere(variants(drawn, seat.pixel_size, config), (h - 1, w))  # drawn to its last row
    half = Template(seat.image, seat.mask, "abutment", 2 * seat.pixel_size)  # at twice the pixel size
    assert fits_somewhere(variants(half, seat.pixel_size, config), (2 * h - 2, 2 * w))
    assert not fits_somewhere(variants(half, seat.pixel_size, config), (2 * h - 4, 2 * w))


def _skewed_abutment(degrees: float) -> tuple[PointCloud, Alignment]:
    """:func:`_abutment` square to its axis, then sheared as a skewed bridge is (s += t
    tan skew), on an axis that starts 10 m behind it."""
    square, _ = _abutment(skew=0.0)
    sth = np.column_stack([square.xyz[:, 0], -square.xyz[:, 1], square.xyz[:, 2]])
    sth[:, 0] += np.tan(np.radians(degrees)) * sth[:, 1]
    cloud = PointCloud(np.column_stack([sth[:, 0], -sth[:, 1], sth[:, 2]]), label=square.label,
                       classes=square.classes, source="skewed.laz")
    return cloud, Alignment(np.array([[-10.0, 0.0, 0.0], [60.0, 0.0, 0.0]]))


def test_the_skew_of_a_bridge_end_is_found_from_its_faces_across_the_axis():
    from bridgetwin.axis.frame import axis_frame
    from bridgetwin.segment.sections import estimate_skew

    for degrees in (0.0, 15.0, -25.0):
        cloud, axis = _skewed_abutment(degrees)
        frame = axis_frame(axis)
        skew = estimate_skew(frame.to_sth(cloud.xyz), (0.0, frame.length), SegmentConfig())
        assert abs(skew.degrees[0] - degrees) <= 1.0, (degrees, skew)
        assert skew.degrees[1] == 0.0  # nothing stands across the axis at the far end


def test_a_skewed_abutment_is_cut_along_its_face_and_matched_whole():
    """Cut square, the seat's front face (20 degrees off square, 9.6 m wide) lies in four
    slices, a piece in each, and the template derived from one of them fits the others
    only as uncertain; cut along the face, the template holds all of it and is accepted
    where it stands."""
    from bridgetwin.segment.config import MatchConfig, SectionConfig
    from bridgetwin.segment.objects import segment_cloud

    cloud, axis = _skewed_abutment(20.0)
    recall = {}
    for name, skew in (("skewed", None), ("square", (0.0, 0.0))):
        seat = _template(derive_templates(cloud, axis, 12.2, DeriveConfig(skew_deg=skew)), "abutment")
        config = SegmentConfig(section=SectionConfig(skew_deg=skew), match=MatchConfig(uncertain="reject"))
        result = segment_cloud(cloud, [seat], axis, config)
        got = np.array([result.cloud.classes.get(int(k)) for k in result.cloud.label]) == "abutment"
        recall[name] = got[cloud.label == 5].mean()
        assert result.skew.degrees[0] == (20.0 if skew is None else 0.0)
    assert recall["skewed"] > 0.8 and recall["square"] < 0.1, recall


def _bent_piers() -> tuple[PointCloud, Alignment]:
    """A deck over two bents of two square columns (t = -4 and +4, 1 m wide, standing from
    h = -8 to the soffit) at s = 20 and 40; at s = 40 the right column shows only its
    outer and back faces, the rest of it hidden from the scanners."""
    def column(s, t, faces=("front", "back", "inner", "outer")):
        sides = {"front": plane(s - 0.5, (t - 0.5, t + 0.5), (-8.0, -0.5)),
                 "back": plane(s + 0.5, (t - 0.5, t + 0.5), (-8.0, -0.5)),
                 "inner": plane((s - 0.5, s + 0.5), t - np.sign(t) * 0.5, (-8.0, -0.5)),
                 "outer": plane((s - 0.5, s + 0.5), t + np.sign(t) * 0.5, (-8.0, -0.5))}
        return [sides[f] for f in faces]

    def plane(s, t, h):
        return _plane(s, t, h, step=0.08)

    sth, label = _cloud({
        1: [plane((0.0, 60.0), (-6.0, 6.0), 0.0), plane((0.0, 60.0), (-6.0, 6.0), -0.5)],
        6: [*column(20.0, -4.0), *column(20.0, 4.0), *column(40.0, -4.0), *column(40.0, 4.0, ("outer", "back"))],
    })
    cloud = PointCloud(np.column_stack([sth[:, 0], -sth[:, 1], sth[:, 2]]), label=label,
                       classes={1: "deck_slab", 6: "pier"}, source="bents.laz")
    return cloud, Alignment(np.array([[0.0, 0.0, 0.0], [60.0, 0.0, 0.0]]))


def test_each_column_of_a_bent_keeps_its_own_template_side():
    """Derived at the first bent, each column gets a template. At the second bent the
    right column is mostly hidden: the right template, also looked for at its mirror
    place, scored best on the whole left column, and left the right one unlabeled."""
    from bridgetwin.segment.config import MatchConfig
    from bridgetwin.segment.objects import segment_cloud

    cloud, axis = _bent_piers()
    columns = [t for t in derive_templates(cloud, axis, 20.0, DeriveConfig()) if t.class_name == "pier"]
    assert len(columns) == 2
    result = segment_cloud(cloud, columns, axis, SegmentConfig(match=MatchConfig(uncertain="accept")))
    got = np.array([result.cloud.classes.get(int(k)) for k in result.cloud.label]) == "pier"
    s, t = cloud.xyz[:, 0], -cloud.xyz[:, 1]
    hidden = (cloud.label == 6) & (np.abs(s - 40.0) < 1.0) & (t > 0)
    assert got[hidden].mean() > 0.8


def _flared_wing_walls() -> tuple[PointCloud, Alignment]:
    """:func:`_abutment`'s deck, seat and back wall, with wing walls flared outwards at
    27 degrees (t = +-(5 - s / 2) from s = 0 back to s = -12, where they stand 11 m off the
    axis) and the road between them."""
    def plane(s, t, h):
        return _plane(s, t, h, step=0.08)

    square, _ = _abutment(skew=0.0)
    sth = np.column_stack([square.xyz[:, 0], -square.xyz[:, 1], square.xyz[:, 2]])
    keep = square.label != 3
    walls = []
    for side in (-1.0, 1.0):
        wall = plane((-12.0, 0.0), 0.0, (-3.0, 0.5))
        wall[:, 1] = side * (5.0 - 0.5 * wall[:, 0])
        walls.append(wall)
    sth = np.vstack([sth[keep], *walls])
    label = np.concatenate([square.label[keep], np.full(sum(len(w) for w in walls), 3, np.uint8)])
    cloud = PointCloud(np.column_stack([sth[:, 0], -sth[:, 1], sth[:, 2]]), label=label,
                       classes=square.classes, source="flared.laz")
    return cloud, Alignment(np.array([[-20.0, 0.0, 0.0], [20.0, 0.0, 0.0]]))


def test_a_flared_wing_wall_is_followed_out_of_its_templates_reach():
    """The wing-wall template derived next to the back wall is looked for within
    ``offset_reach`` (2 m) of its place there; 4 m farther back the wall stands 2 m
    farther out. Its matches are followed section by section as the wall drifts."""
    from bridgetwin.segment.config import MatchConfig
    from bridgetwin.segment.objects import segment_cloud

    cloud, axis = _flared_wing_walls()
    walls = [t for t in derive_templates(cloud, axis, 19.0, DeriveConfig()) if t.class_name == "wing_wall"]
    assert walls
    s = cloud.xyz[:, 0]
    far = (cloud.label == 3) & (s < -6.0)  # more than 3 m out of the template's place
    recall = {}
    for track in (True, False):
        config = SegmentConfig(match=MatchConfig(uncertain="accept", track=track))
        result = segment_cloud(cloud, walls, axis, config)
        got = np.array([result.cloud.classes.get(int(k)) for k in result.cloud.label]) == "wing_wall"
        recall[track] = got[far].mean()
    assert recall[True] > 0.8 and recall[False] < 0.2, recall  # 0.95 and 0


def test_a_wall_whose_context_the_scan_does_not_show_is_matched_still():
    """The wing-wall template derived beside the approach slab holds the slab's line as
    context. Farther back the road between the walls is not scanned: the context is
    hidden there, not contradicted, and the walls are labeled all along."""
    from bridgetwin.segment.config import MatchConfig
    from bridgetwin.segment.objects import segment_cloud

    full, axis = _abutment()
    s = full.xyz[:, 0]
    keep = ~((full.label == 4) & (s < -3.0))  # no road scanned behind s = -3
    cloud = PointCloud(full.xyz[keep], label=full.label[keep], classes=full.classes, source="unseen.laz")
    walls = [t for t in derive_templates(full, axis, 18.5, DeriveConfig()) if t.class_name == "wing_wall"]
    assert walls and all(((t.image > 0) & ~t.mask).any() for t in walls)  # with context
    back = (cloud.label == 3) & (cloud.xyz[:, 0] < -3.5)
    recall = {}
    for seen in (0.2, 0.0):  # 0: the context is always compared, seen or not
        config = SegmentConfig(match=MatchConfig(uncertain="accept", min_context_seen=seen))
        result = segment_cloud(cloud, walls, axis, config)
        got = np.array([result.cloud.classes.get(int(k)) for k in result.cloud.label]) == "wing_wall"
        recall[seen] = got[back].mean()
    assert recall[0.2] > 0.9 and recall[0.0] < 0.7, recall  # 0.95 and 0.57


def _abutment_and_wall_pier() -> tuple[PointCloud, Alignment]:
    """:func:`_abutment` with its span: the valley floor at h = -3 in front of the seat
    from s = 1.5 to 30, and a wall pier (6 m wide, 1 m thick) standing on it at s = 15,
    its faces seen from h = -3 up to the deck soffit."""
    def plane(s, t, h):
        return _plane(s, t, h, step=0.08)

    square, _ = _abutment(skew=0.0)
    sth = np.column_stack([square.xyz[:, 0], -square.xyz[:, 1], square.xyz[:, 2]])
    deck = plane((10.0, 30.0), (-5.0, 5.0), 0.5), plane((10.0, 30.0), (-5.0, 5.0), -0.3)
    pier = [plane(s, (-3.0, 3.0), (-3.0, -0.3)) for s in (14.5, 15.5)] + \
        [plane((14.5, 15.5), t, (-3.0, -0.3)) for t in (-3.0, 3.0)]
    floor = plane((1.6, 30.0), (-12.0, 12.0), -3.0)
    floor = floor[~((np.abs(floor[:, 0] - 15.0) < 0.5) & (np.abs(floor[:, 1]) < 3.0))]
    parts = [(sth, square.label), (np.vstack(deck), 1), (np.vstack(pier), 6), (floor, 0)]
    sth = np.vstack([p for p, _ in parts])
    label = np.concatenate([np.broadcast_to(np.asarray(k, np.uint8), len(p)) for p, k in parts])
    cloud = PointCloud(np.column_stack([sth[:, 0], -sth[:, 1], sth[:, 2]]), label=label,
                       classes=dict(CLASSES), source="span.laz")
    return cloud, Alignment(np.array([[-20.0, 0.0, 0.0], [50.0, 0.0, 0.0]]))


@pytest.mark.parametrize("inner", ["pier", "pier_cap"])
def test_a_pier_or_pier_cap_template_does_not_take_the_abutment_face_at_the_span_end(inner):
    """No pier stands against an abutment, and no pier cap rests on one: a match of
    either counts only 2 m or more inside the span's ends (where the terrain drops away
    in front of the seat). The block between the valley floor and the deck is a wall
    pier, or a pier cap as deep as the seat."""
    from bridgetwin.segment.config import MatchConfig
    from bridgetwin.segment.objects import segment_cloud

    cloud, axis = _abutment_and_wall_pier()
    cloud = PointCloud(cloud.xyz, label=cloud.label, classes=CLASSES | {6: inner}, source=cloud.source)
    pier = _template(derive_templates(cloud, axis, 35.0, DeriveConfig()), inner)
    seat = _template(derive_templates(cloud, axis, 22.2, DeriveConfig()), "abutment")
    taken = {}
    for margin in (2.0, None):
        config = SegmentConfig(match=MatchConfig(uncertain="accept", inner_margin=margin))
        result = segment_cloud(cloud, [pier, seat], axis, config)
        got = np.array([result.cloud.classes.get(int(k), "") for k in result.cloud.label])
        taken[margin] = ((got == inner)[cloud.label == 5].mean(), (got == inner)[cloud.label == 6].mean())
    assert taken[None][0] > 0.1, taken  # the pier's template fits the seat's face (0.15)
    assert taken[2.0][0] < 0.05 and taken[2.0][1] > 0.8, taken
