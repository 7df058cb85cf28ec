"""Small elements whose faces are partly hidden from the scanner: a bearing on a tall pier
seen only from the side, a bearing matched in only one of the slices it lies in."""

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))

from test_segment_precision import _bearing_template, _matches, _support_scene

from bridgetwin.segment.config import MatchConfig, SegmentConfig
from bridgetwin.segment.match import Match, side_faces
from bridgetwin.segment.label import Source, lend


def _outer_face_only() -> np.ndarray:
    """The support scene with the bearing's inner face and bottom unscanned."""
    image = _support_scene(False)
    image[20:26, 34] = 255
    return image


def test_the_side_faces_are_the_first_and_last_columns_of_the_own_pixels():
    own = np.zeros((10, 10), bool)
    own[2:6, 3] = own[2:6, 7] = True
    own[5, 3:8] = True
    left, right = side_faces(own)
    assert np.flatnonzero(left.any(axis=0)).tolist() == [3] and left.sum() == 4
    assert np.flatnonzero(right.any(axis=0)).tolist() == [7] and right.sum() == 4
    assert side_faces(own[:, :5]) == ()  # one column wide: no two faces


def test_a_bearing_seen_only_by_its_outer_face_is_found_and_an_empty_gap_is_not():
    template = _bearing_template()
    (match,) = _matches(_outer_face_only(), template)
    assert (match.row, match.col) == (12, 24)
    assert _matches(_outer_face_only(), template, SegmentConfig(match=MatchConfig(side_face=False))) == []
    for girder_row in (19, 20, 21):  # soffit and pier without the bearing
        assert _matches(_support_scene(False, girder_row), template) == []


def _match(section: int, row: int, col: int, score: float = 0.8, small: bool = True) -> Match:
    mask = np.zeros((24, 32), bool)
    if small:
        mask[8:14, 10:16] = True
    else:
        mask[:, :] = True
    return Match("cross", section, "bearing", "bearing", score, row, col, mask, 0.0, 1.0, "accepted")


def test_a_small_match_is_lent_to_a_neighbour_slice_without_one_near_it_below_larger_lent_ones():
    by_section = {1: [_match(1, 12, 24)], 2: [_match(2, 12, 120)]}
    spread = lend(by_section, 4, 1, small=True)
    lent0 = [c for c in spread[0] if c.source is not Source.OWN]
    assert [(c.match.row, c.match.col) for c in lent0] == [(12, 24)]
    assert lent0[0].source is Source.LENT_SMALL and lent0[0].score == 0.8  # lent with its own score
    # section 2 holds the template far from column 24 (it gets that one lent) and section 1
    # far from column 120; neither gets a copy of its own
    assert sorted((c.match.col, c.source.value) for c in spread[2]) == [(24, "lent small"), (120, "own")]
    assert sorted((c.match.col, c.source.value) for c in spread[1]) == [(24, "own"), (120, "lent small")]
    assert [c.match.col for c in spread[3]] == [120]
    assert all(not claims for k, claims in lend(by_section, 4, 1, small=False).items() if k in (0, 3))
