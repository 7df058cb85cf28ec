"""Rails on posts: the points split into the rails seen along the element and posts
repeating at their spacing; a solid without posts is not split."""

import numpy as np
import pytest

from bridgetwin.axis.frame import axis_frame
from bridgetwin.core.types import Alignment
from bridgetwin.mesh.config import MeshConfig
from bridgetwin.mesh.geometry import is_watertight, mesh_volume
from bridgetwin.mesh.posts import posted_mesh, split_posts

LENGTH, SPACING, POST, RAIL, HEIGHT = 30.0, 2.0, 0.12, 0.10, 1.0
RAILS = ((0.35, 0.45), (0.90, 1.00))  # (bottom, top) heights of the two rails, metres


def _box_faces(rng, s, t, h, spacing=0.02):
    """Points on the four long faces of the box s x t x h (each a (lo, hi) pair), metres:
    the two at t = t0, t1 (h spread over h) and the two at h = h0, h1 (t spread over t)."""
    out = []
    for fixed, spread in ((1, h), (2, t)):
        other = 3 - fixed
        for value in (t if fixed == 1 else h):
            count = max(int((s[1] - s[0]) * (spread[1] - spread[0]) / spacing ** 2), 4)
            p = np.empty((count, 3))
            p[:, 0] = rng.uniform(*s, count)
            p[:, fixed] = value
            p[:, other] = rng.uniform(*spread, count)
            out.append(p)
    return np.concatenate(out)


def _railing(rng, posts=True, noise=0.003):
    parts = [_box_faces(rng, (0.0, LENGTH), (-RAIL / 2, RAIL / 2), r, spacing=0.03) for r in RAILS]
    if posts:
        for s in np.arange(1.0, LENGTH, SPACING):
            parts.append(_box_faces(rng, (s - POST / 2, s + POST / 2), (-POST / 2, POST / 2), (0.0, HEIGHT),
                                    spacing=0.02))
    sth = np.concatenate(parts)
    return sth + rng.normal(0.0, noise, sth.shape)


def _axis():
    return axis_frame(Alignment(np.array([[0.0, 0.0, 0.0], [LENGTH + 10.0, 0.0, 0.0]])))


def test_rails_and_posts_are_told_apart():
    rng = np.random.default_rng(0)
    sth = _railing(rng)
    split = split_posts(sth, MeshConfig())
    assert split is not None
    assert len(split.centres) == len(np.arange(1.0, LENGTH, SPACING))
    assert np.diff(split.centres) == pytest.approx(SPACING, abs=0.05)
    t0, t1, h0, h1 = split.section
    assert t1 - t0 == pytest.approx(POST, abs=0.015)
    assert split.length == pytest.approx(POST, abs=0.03)
    assert (h0, h1) == pytest.approx((0.0, HEIGHT), abs=0.03)


def test_the_railing_mesh_is_closed_and_near_its_volume():
    rng = np.random.default_rng(1)
    sth = _railing(rng)
    axis = _axis()
    mesh, params = posted_mesh(sth, axis, split_posts(sth, MeshConfig()), MeshConfig(), "railing", 1)
    assert is_watertight(mesh)
    assert params["rails"] == 2
    rails = 2 * RAIL * RAIL * LENGTH
    posts = len(np.arange(1.0, LENGTH, SPACING)) * POST * POST * (HEIGHT - 2 * RAIL)  # less the rails they cross
    assert mesh_volume(mesh) == pytest.approx(rails + posts, rel=0.1)


def test_rails_without_posts_are_not_split():
    rng = np.random.default_rng(2)
    assert split_posts(_railing(rng, posts=False), MeshConfig()) is None


def test_a_section_metres_across_is_not_followed_along_the_axis():
    """The rails' wander is found on section images of 1 cm pixels: points spread over
    metres are no rail section, and get no image of millions of pixels."""
    from bridgetwin.mesh.objects import _drift

    rng = np.random.default_rng(2)
    rails = np.column_stack([rng.uniform(0, 20, 4000), rng.normal(5.0, 0.01, 4000), rng.normal(1.0, 0.01, 4000)])
    assert _drift(rails, 0.0, 20.0, MeshConfig()) is not None
    wide = rails.copy()
    wide[:10, 1:] += 30.0  # a few points 30 m off, and 30 m up
    assert _drift(wide, 0.0, 20.0, MeshConfig()) is None
