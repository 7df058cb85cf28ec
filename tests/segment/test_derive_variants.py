"""A section labeled through a pier's face: the slices beside it, through the pier's middle,
show only its two side faces. Derive makes a template of that look too (one element of
both sides), and segmentation then labels the pier's middle, not only its faces."""

import numpy as np

from bridgetwin.core.types import Alignment, PointCloud
from bridgetwin.segment.config import MatchConfig, SegmentConfig
from bridgetwin.segment.match import context_rows
from bridgetwin.segment.objects import segment_cloud
from bridgetwin.segment.templates import DeriveConfig, derive_templates

CLASSES = {1: "deck_slab", 2: "pier", 3: "ground"}


def _plane(s0, s1, t0, t1, h0, h1, step):
    axes = [np.arange(a, b + 1e-9, step) if b > a else np.array([a]) for a, b in ((s0, s1), (t0, t1), (h0, h1))]
    grid = np.meshgrid(*axes, indexing="ij")
    return np.column_stack([g.ravel() for g in grid])


def _pier_cloud(rng):
    """A deck slab (h -0.5..0) over s 0-40 resting on two wall piers 6 m long and 2 m wide
    (s 10-16 and 26-32, h -8..-0.5: faces, sides), ground at h = -8 falling away beside
    them. Axis along x. The
    faces are scanned sparsely, as a scanner sees a face at about the pixel size: a slice
    through one is a speckled area, not a clean outline."""
    deck = [_plane(0, 40, -5, 5, 0, 0, 0.1), _plane(0, 40, -5, 5, -0.5, -0.5, 0.1)]
    piers = []
    for s0 in (10.0, 26.0):
        faces = [_plane(s, s, -1, 1, -8, -0.5, 0.1) for s in (s0, s0 + 6)]
        piers += [f + rng.normal(0.0, 0.04, f.shape) * [0, 1, 1] for f in faces]
        piers += [_plane(s0, s0 + 6, -1, -1, -8, -0.5, 0.05), _plane(s0, s0 + 6, 1, 1, -8, -0.5, 0.05)]
    ground = _plane(0, 40, -9, 9, -8, -8, 0.1)
    ground[:, 2] -= 0.2 * np.maximum(np.abs(ground[:, 1]) - 3.0, 0.0)  # falling away beside the piers
    ground = [ground]
    parts = {1: deck, 2: piers, 3: ground}
    sth = np.vstack([np.vstack(p) for p in parts.values()])
    sth += rng.normal(0.0, 0.01, sth.shape)
    label = np.concatenate([np.full(sum(len(q) for q in p), k, np.uint8) for k, p in parts.items()])
    cloud = PointCloud(np.column_stack([sth[:, 0], -sth[:, 1], sth[:, 2]]), label=label, classes=CLASSES,
                       source="piers.laz")
    return cloud, Alignment(np.array([[0.0, 0.0, 0.0], [40.0, 0.0, 0.0]])), sth


def test_a_pier_labeled_at_its_face_gets_a_template_of_its_middle_too():
    cloud, axis, _ = _pier_cloud(np.random.default_rng(0))
    templates = derive_templates(cloud, axis, 10.4, DeriveConfig(), skip=frozenset({"ground"}))
    piers = [t for t in templates if t.class_name == "pier"]
    assert len(piers) >= 2
    middle = [t for t in piers if t.name != "pier"]
    # the middle's two side faces are one element: one mask holding both sides
    cols = [np.flatnonzero(t.mask.any(axis=0)) for t in middle]
    assert any(c[-1] - c[0] >= 15 and (np.diff(c) > 1).any() for c in cols)


def test_without_variants_the_middle_of_the_other_pier_stays_unlabeled_with_them_it_is_labeled():
    cloud, axis, sth = _pier_cloud(np.random.default_rng(1))
    middle = (cloud.label == 2) & (sth[:, 0] > 28.5) & (sth[:, 0] < 29.5)
    found = {}
    for name, config in (("one", DeriveConfig(variant_similarity=0.0)), ("variants", DeriveConfig())):
        templates = derive_templates(cloud, axis, 10.4, config, skip=frozenset({"ground"}))
        result = segment_cloud(PointCloud(cloud.xyz, source="scan.laz"), templates, axis,
                               SegmentConfig(match=MatchConfig(uncertain="accept")))
        names = np.array([result.cloud.classes.get(int(k), "") for k in range(256)], dtype=object)
        found[name] = float((names[result.cloud.label[middle]] == "pier").mean())
    assert found["variants"] > 0.9
    assert found["one"] < found["variants"]


def test_context_kept_only_above_the_element_is_compared_only_there():
    mask = np.zeros((10, 6), dtype=bool)
    mask[3:, 1] = mask[3:, 4] = True
    above = np.zeros_like(mask)
    above[1, :] = True
    rows = context_rows(above, mask)
    assert rows[:3].all() and not rows[3:].any()
    beside = above.copy()
    beside[8, 0] = True  # context below the mask's top: every row says something
    assert context_rows(beside, mask).all()
