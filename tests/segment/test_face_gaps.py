"""Walls across the axis are seen face-on in a cross-section: a scanner samples a face at
about the pixel size, so a slice through it is an area of points whose gaps (where the
scan's rows beat against the pixels) fall elsewhere at every wall. A template derived at
one wall finds the other only when matching closes those gaps in both images
(``match.close_gaps``)."""

import numpy as np
import pytest

from bridgetwin.core.types import Alignment, PointCloud
from bridgetwin.segment.config import MatchConfig, SegmentConfig
from bridgetwin.segment.objects import segment_cloud
from bridgetwin.segment.templates import DeriveConfig, derive_templates

CLASSES = {1: "deck_slab", 2: "abutment", 3: "ground"}


def _face(s, t0, t1, h0, h1, spacing, angle):
    """A face across the axis at station ``s``, scanned as a grid of points ``spacing``
    metres apart turned by ``angle`` degrees: a scan at about the pixel size, whose rows
    beat against the pixels' in a pattern of gaps of its own."""
    size = 1.5 * max(t1 - t0, h1 - h0)
    u, v = np.meshgrid(np.arange(-size, size, spacing), np.arange(-size, size, spacing))
    a = np.radians(angle)
    t = 0.5 * (t0 + t1) + np.cos(a) * u.ravel() - np.sin(a) * v.ravel()
    h = 0.5 * (h0 + h1) + np.sin(a) * u.ravel() + np.cos(a) * v.ravel()
    keep = (t >= t0) & (t <= t1) & (h >= h0) & (h <= h1)
    return np.column_stack([np.full(keep.sum(), s), t[keep], h[keep]])


def _two_abutments(rng):
    """A deck slab (h -0.5..0) over s 0-40 resting on two abutment walls across the axis,
    their faces at s = 5.2 and 35.2 (t -5..5, h -4..-0.5) scanned from two stations (grids
    10.5 cm apart square to the face, 11 cm turned by 20 degrees), ground at h = -4."""
    grid = lambda s0, s1, t0, t1, h: np.column_stack([a.ravel() for a in np.meshgrid(
        np.arange(s0, s1, 0.1), np.arange(t0, t1, 0.1), [h], indexing="ij")])
    deck = np.vstack([grid(0, 40, -5, 5, 0.0), grid(0, 40, -5, 5, -0.5)])
    walls = np.vstack([_face(5.2, -5.0, 5.0, -4.0, -0.5, 0.105, 0.0), _face(35.2, -5.0, 5.0, -4.0, -0.5, 0.11, 20.0)])
    ground = grid(0, 40, -9, 9, -4.0)
    sth = np.vstack([deck, walls, ground]) + rng.normal(0.0, 0.01, (len(deck) + len(walls) + len(ground), 3))
    label = np.concatenate([np.full(len(deck), 1), np.full(len(walls), 2), np.full(len(ground), 3)]).astype(np.uint8)
    cloud = PointCloud(np.column_stack([sth[:, 0], -sth[:, 1], sth[:, 2]]), label=label, classes=CLASSES, source="walls.laz")
    return cloud, Alignment(np.array([[0.0, 0.0, 0.0], [40.0, 0.0, 0.0]])), sth


@pytest.mark.parametrize("seed", [0, 1])
def test_a_wall_seen_face_on_is_found_at_the_other_end_when_the_gaps_are_closed(seed):
    cloud, axis, sth = _two_abutments(np.random.default_rng(seed))
    templates = derive_templates(cloud, axis, 5.5, DeriveConfig(), skip=frozenset({"ground"}))
    far = (cloud.label == 2) & (sth[:, 0] > 30)
    found = {}
    for close in (False, True):
        result = segment_cloud(PointCloud(cloud.xyz, source="scan.laz"), templates, axis,
                               SegmentConfig(match=MatchConfig(uncertain="reject", close_gaps=close)))
        names = np.array([result.cloud.classes.get(int(k), "") for k in range(256)], dtype=object)
        found[close] = float((names[result.cloud.label[far]] == "abutment").mean())
    assert found[True] > 0.9
    assert found[False] < found[True]
