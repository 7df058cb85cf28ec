"""Point-by-point splits of pixels shared by a small element and its context: lines
versus filled areas, the line as a plane, the element's side of it, faces, grown rings."""

import numpy as np
import pytest

from bridgetwin.core.errors import ParameterError
from bridgetwin.segment.config import ClaimConfig, SectionConfig, SplitConfig, SegmentConfig
from bridgetwin.segment.match import line_runs, through_lines
from bridgetwin.segment.refine import nearest_core, split_context, split_lines, split_slopes
from bridgetwin.segment.sections import cross_sections
from synthetic import element_match

PX = 0.1


def _box_faces(rng, n, s, t, h):
    """(n, 3) points on the four faces of a box parallel to the axis (two side faces at
    the offsets ``t``, two front faces at the stations ``s``), heights ``h``."""
    side = rng.integers(0, 4, n)
    out = np.column_stack([rng.uniform(*s, n), rng.uniform(*t, n), rng.uniform(*h, n)])
    out[side == 0, 1], out[side == 1, 1] = t[0], t[1]
    out[side == 2, 0], out[side == 3, 0] = s[0], s[1]
    return out


def _mask_over(slicing, chosen, below=0, margin=6):
    """(h, w) bool mask of the pixels of the ``chosen`` points (and ``below`` more rows
    under each of its columns) in a window ``margin`` pixels wider on every side, as a
    template's window holds context around its element; returns it and its top-left
    (row, col)."""
    rows, cols = slicing.row[chosen], slicing.col[chosen]
    r0, c0 = rows.min() - margin, cols.min() - margin
    mask = np.zeros((rows.max() - r0 + 1 + margin + below, cols.max() - c0 + 1 + margin), bool)
    mask[rows - r0, cols - c0] = True
    for step in range(1, below + 1):
        mask[rows - r0 + step, cols - c0] = True
    return mask, (int(r0), int(c0))


def _in_mask(slicing, mask, origin):
    """(N,) bool: points in the mask's pixels."""
    out = np.zeros(len(slicing.row), bool)
    inside = (slicing.row >= origin[0]) & (slicing.row < origin[0] + mask.shape[0])
    inside &= (slicing.col >= origin[1]) & (slicing.col < origin[1] + mask.shape[1])
    out[inside] = mask[slicing.row[inside] - origin[0], slicing.col[inside] - origin[1]]
    return out


def test_a_run_across_a_filled_area_is_not_a_thin_line():
    occupied = np.zeros((12, 24), bool)
    occupied[2, :] = True  # a soffit line
    occupied[5:12, :] = True  # a filled face below
    mask = np.zeros((12, 24), bool)
    mask[1:7, 9:14] = True
    runs = line_runs(occupied, mask)
    assert (0, 2, 0, 24, True) in runs  # the soffit: a thin line
    assert any(axis == 1 and not thin for axis, _, _, _, thin in runs)  # columns down the face
    thin_only = through_lines(occupied, mask)
    everything = through_lines(occupied, mask, thin=False)
    assert thin_only[2, 9:14].all() and thin_only[5, 9:14].all()  # the face's top edge is a line
    assert not thin_only[6].any()  # inside the face: no line
    assert everything[5:7, 9:14].all()


def test_a_bearing_top_under_a_soffit_on_a_grade_goes_to_the_bearing_and_the_soffit_to_the_girder(rng):
    n = 20000
    s = rng.uniform(0, 1, n)
    soffit = np.column_stack([s, rng.uniform(-3, 3, n), -0.05 + 0.02 * s + rng.normal(0, 0.002, n)])
    bearing = _box_faces(rng, 3000, (0.1, 0.9), (-0.4, 0.4), (-0.33, -0.065))
    bearing[:, 2] += 0.02 * bearing[:, 0]  # under the soffit, 1.5 to 3.5 cm below it
    sth = np.concatenate([soffit, bearing])
    config = SegmentConfig(section=SectionConfig(pixel_size=PX, thickness=1.0))
    slicing = cross_sections(sth, 1.0, config)
    is_bearing = np.arange(len(sth)) >= n
    mask, origin = _mask_over(slicing, is_bearing)
    soffit_rows = np.unique(slicing.row[:n])
    shared = is_bearing & np.isin(slicing.row, soffit_rows)
    assert shared.sum() > 50  # the bearing's top shares the soffit's pixel row
    label = np.where(is_bearing, 3, 1).astype(np.uint8)
    label[shared] = 1  # the soffit's row went to the girder, pixel by pixel
    in_mask = _in_mask(slicing, mask, origin)
    context = split_context(slicing, sth[:, 1:], sth[:, 0], config)
    split_lines(context, label, element_match(mask, origin), 3).apply(label)
    soffit_in_mask = in_mask[:n]
    assert soffit_in_mask.sum() > 200
    assert (label[:n][soffit_in_mask] == 1).mean() > 0.99  # the soffit (a plane rising 2 cm) stays girder
    off_line = shared & (np.abs(sth[:, 2] - (-0.05 + 0.02 * sth[:, 0])) > 0.02)
    assert (label[off_line] == 3).mean() > 0.95  # the bearing's top came back to it
    kept = label.copy()
    kept[shared] = 1
    context = split_context(slicing, sth[:, 1:], sth[:, 0], SegmentConfig(split=SplitConfig(line_reclaim=False)))
    split_lines(context, kept, element_match(mask, origin), 3).apply(kept)
    assert (kept[shared] == 1).all()  # without line_reclaim the line keeps its pixels


def test_a_face_behind_a_bearing_keeps_its_points_and_the_bearing_its_own(rng):
    n = 20000
    face = np.column_stack([np.full(n, 0.2) + rng.normal(0, 0.002, n), rng.uniform(-2, 2, n), rng.uniform(-1.5, -0.3, n)])
    bearing = _box_faces(rng, 3000, (0.4, 0.9), (-0.4, 0.4), (-0.3, 0.0))
    sth = np.concatenate([face, bearing])
    config = SegmentConfig(section=SectionConfig(pixel_size=PX, thickness=1.0))
    slicing = cross_sections(sth, 1.0, config)
    is_bearing = np.arange(len(sth)) >= n
    mask, origin = _mask_over(slicing, is_bearing, below=2)  # two rows into the face
    inside = _in_mask(slicing, mask, origin)
    label = np.where(is_bearing | inside, 3, 2).astype(np.uint8)  # the bearing claimed its whole mask
    face_in_mask = inside[:n]
    assert face_in_mask.sum() > 200
    context = split_context(slicing, sth[:, 1:], sth[:, 0], config)
    split_lines(context, label, element_match(mask, origin), 3).apply(label)
    assert (label[:n][face_in_mask] == 2).mean() > 0.99  # the face's points went back to the pier
    assert (label[n:] == 3).mean() > 0.99  # the bearing in front of it kept its own


def _web_and_bearing(rng, web_height):
    """A box girder's inclined web rising from its soffit corner at (t, h) = (-1, 0), out
    over a bearing whose outer face stands 2 cm inside that corner: (N, 3) points, and
    (N,) bool which are the bearing's."""
    n = 6000
    up = rng.uniform(0.0, web_height, n)
    web = np.column_stack([rng.uniform(0, 1, n), -1.0 - 0.3 * up, up + rng.normal(0, 0.002, n)])
    soffit = np.column_stack([rng.uniform(0, 1, n), rng.uniform(-1.0, 1.0, n), rng.normal(0, 0.002, n)])
    bearing = _box_faces(rng, 3000, (0.1, 0.9), (-0.98, -0.38), (-0.3, -0.02))
    sth = np.concatenate([web, soffit, bearing])
    return sth, np.arange(len(sth)) >= 2 * n


@pytest.mark.parametrize("web_height", [2.0, 0.15])
def test_a_sloped_web_running_out_of_a_bearings_mask_keeps_its_points(rng, web_height):
    """The bearing's mask, drawn a pixel beyond its faces, takes the foot of the web: the
    web's points in it go back to the girder, the bearing keeps its own. A sloped face that
    ends near the mask (a piece of the bearing's own outline another claim took) is left."""
    sth, is_bearing = _web_and_bearing(rng, web_height)
    config = SegmentConfig(section=SectionConfig(pixel_size=PX, thickness=1.0))
    slicing = cross_sections(sth, 1.0, config)
    mask, origin = _mask_over(slicing, is_bearing)
    grown = np.zeros((mask.shape[0] + 4, mask.shape[1] + 4), bool)  # two pixels beyond every face
    grown[:-4, :-4] |= mask
    grown = np.logical_or.reduce([np.roll(np.roll(grown, dr, 0), dc, 1) for dr in range(3) for dc in range(3)])
    origin = (origin[0] - 2, origin[1] - 2)
    inside = _in_mask(slicing, grown, origin)
    web_in_mask = inside & ~is_bearing & (sth[:, 2] > 0.03)  # above the soffit: the web's foot
    assert web_in_mask.sum() > 20
    label = np.where(is_bearing | inside, 3, 1).astype(np.uint8)  # the bearing claimed its whole mask
    context = split_context(slicing, sth[:, 1:], sth[:, 0], config)
    split_slopes(context, label, element_match(grown, origin), 3).apply(label)
    if web_height > 1.0:
        assert (label[web_in_mask] == 1).mean() > 0.95  # the web's foot went back to the girder
    else:
        assert (label[web_in_mask] == 3).all()  # 15 cm of slope: no face running on out of the mask
    assert (label[is_bearing] == 3).mean() > 0.99  # the bearing kept its own


def test_a_grown_ring_gives_a_cantilever_tip_back_and_keeps_the_guardrails_noise(rng):
    tip = np.column_stack([rng.uniform(0, 1, 4000), rng.uniform(-0.5, 0.0, 4000), rng.uniform(-0.3, 0.0, 4000)])
    post = np.column_stack([rng.uniform(0, 1, 4000), rng.uniform(0.1, 0.2, 4000), rng.uniform(0.1, 1.0, 4000)])
    xyz = np.concatenate([tip, post])
    label = np.concatenate([np.full(4000, 1), np.full(4000, 5)]).astype(np.uint8)
    ring = np.zeros(len(xyz), bool)
    ring[(xyz[:, 1] > -0.1) & (xyz[:, 1] < 0.0)] = True  # the guardrail's ring over the tip
    ring[(xyz[:, 2] > 0.1) & (xyz[:, 2] < 0.15) & (label == 5)] = True  # its own noisy rim
    label[ring] = 5
    nearest_core(xyz, label, ring, 0.2).apply(label)
    assert (label[:4000] == 1).all()
    assert (label[4000:] == 5).all()
    far = np.array([[0.5, 5.0, 5.0]])
    lone = np.array([5], np.uint8)
    assert len(nearest_core(far, lone, np.array([True]), 0.2)) == 0
    assert lone[0] == 5  # no own-mask point within reach: the ring keeps it


def test_ring_reach_must_be_positive():
    with pytest.raises(ParameterError, match="ring_reach"):
        SegmentConfig(claim=ClaimConfig(ring_reach=0.0))
    assert SegmentConfig(claim=ClaimConfig(ring_reach=None)).claim.ring_reach is None


def test_a_soffit_row_with_holes_is_still_one_line_for_the_split():
    occupied = np.zeros((10, 30), bool)
    occupied[3, :] = True
    occupied[3, [19, 23]] = False  # a soffit on a pixel edge: its points left single holes
    mask = np.zeros((10, 30), bool)
    mask[2:7, 8:18] = True
    assert not any(axis == 0 and line == 3 for axis, line, *_ in line_runs(occupied, mask))
    assert (0, 3, 0, 30, True) in line_runs(occupied, mask, bridge=True)


def test_a_pipe_top_in_the_soffit_row_its_labeling_mask_leaves_out_comes_back_to_the_pipe(rng):
    n = 20000
    soffit = np.column_stack([rng.uniform(0, 1, n), rng.uniform(-7, -3, n), np.full(n, -0.46) + rng.normal(0, 0.002, n)])
    angle = rng.uniform(0, 2 * np.pi, 3000)
    pipe = np.column_stack([rng.uniform(0, 1, 3000), -5.0 + 0.1 * np.cos(angle), -0.59 + 0.1 * np.sin(angle)])
    sth = np.concatenate([soffit, pipe])  # the pipe's top is 3 cm under the soffit
    config = SegmentConfig(section=SectionConfig(pixel_size=PX, thickness=1.0))
    slicing = cross_sections(sth, 1.0, config)
    is_pipe = np.arange(len(sth)) >= n
    soffit_rows = np.unique(slicing.row[:n])
    in_soffit_row = np.isin(slicing.row, soffit_rows)
    mask, origin = _mask_over(slicing, is_pipe & ~in_soffit_row)  # the labeling mask stops under the soffit row
    top = is_pipe & in_soffit_row
    assert top.sum() > 50
    label = np.where(is_pipe & ~top, 8, 1).astype(np.uint8)  # the soffit row is the girder's
    context = split_context(slicing, sth[:, 1:], sth[:, 0], config)
    split_lines(context, label, element_match(mask, origin), 8).apply(label)
    assert (label[top] == 8).mean() > 0.95  # the pipe's top came back to it
    assert (label[:n] == 1).all()  # the soffit stayed girder


def _runs_row_by_row(occupied, mask, bridge=False):
    """line_runs spelled out pixel row by pixel row: the definition it must keep."""
    from bridgetwin.segment.match import _LINE_OUTSIDE, _inner

    out = []
    for axis, (grid, grid_mask) in enumerate(((occupied, mask), (occupied.T, mask.T))):
        inner = _inner(grid)
        for r in range(grid.shape[0]):
            if not (grid[r] & grid_mask[r]).any():
                continue
            line = grid[r].copy()
            if bridge:
                line[1:-1] |= grid[r, :-2] & grid[r, 2:]
            c = 0
            while c < len(line):
                if not line[c]:
                    c += 1
                    continue
                start = c
                while c < len(line) and line[c]:
                    c += 1
                inside = grid_mask[r, start:c]
                outside = ~inside
                if inside.any() and outside.sum() >= max(_LINE_OUTSIDE, inside.sum()):
                    out.append((axis, r, start, c, bool(inner[r, start:c][outside].mean() < 0.5)))
    return out


@pytest.mark.parametrize("seed", range(4))
def test_line_runs_are_the_runs_of_every_row_and_column(seed):
    rng = np.random.default_rng(seed)
    for _ in range(200):
        h, w = rng.integers(1, 30, 2)
        occupied = rng.random((h, w)) < rng.uniform(0.1, 0.9)
        mask = np.zeros((h, w), dtype=bool)
        r, c = rng.integers(0, h), rng.integers(0, w)
        mask[r : r + rng.integers(1, 8), c : c + rng.integers(1, 8)] = True
        occupied[rng.integers(0, h)] = True  # a line through or beside it
        for bridge in (False, True):
            assert line_runs(occupied, mask, bridge) == _runs_row_by_row(occupied, mask, bridge)


@pytest.mark.parametrize("seed", range(5))
def test_the_points_of_some_pixels_are_those_of_each_pixel_in_turn(seed):
    from bridgetwin.segment.refine import PixelPoints

    rng = np.random.default_rng(seed)
    flat = rng.integers(-1, 300, 4000)  # -1: in no pixel
    points = PixelPoints(flat)
    pixels = rng.integers(-3, 320, 50)
    each = [np.flatnonzero(flat == p) for p in pixels]
    assert np.array_equal(np.sort(points.of(pixels)), np.sort(np.concatenate(each)))
    assert len(points.of(np.array([400, 401]))) == 0
