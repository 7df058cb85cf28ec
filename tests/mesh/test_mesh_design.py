"""A bearing seen by a few dozen points is placed as its design solid."""

import numpy as np
import pytest

from bridgetwin.axis import axis_frame
from bridgetwin.core.types import Alignment, Template
from bridgetwin.mesh.config import DesignConfig, MeshConfig
from bridgetwin.mesh.geometry import is_watertight, mesh_volume
from bridgetwin.mesh.objects import SweepHint, mesh_instance

PX = 0.1
DESIGN = MeshConfig(design=DesignConfig(small_from_design=True))
WIDTH, HEIGHT, LENGTH = 0.8, 0.3, 0.6  # across, up, along the axis, metres
CENTRE = (20.0, -1.2, -2.65)  # station, offset, height of the bearing's centre


def _grown_mask(cols: int, rows: int) -> Template:
    """A design template whose mask is the element (cols x rows pixels) grown as synth
    draws masks for matching: the pixels its outline passes through (one more row and
    column) and one pixel on every side, 1.5 px per side on average; in a window with
    context."""
    mask = np.zeros((rows + 7, cols + 7), bool)
    mask[2 : rows + 5, 2 : cols + 5] = True
    image = np.where(mask, 255, 0).astype(np.uint8)
    image[0] = 255  # a soffit above: context
    return mask, image


def _templates():
    mask, image = _grown_mask(int(round(WIDTH / PX)), int(round(HEIGHT / PX)))
    section = Template(image, mask, "bearing", PX, name="bearing", anchor=(-3.0, 0.0))
    mask, image = _grown_mask(int(round(LENGTH / PX)), int(round(HEIGHT / PX)))
    side = Template(image, mask, "bearing", PX, view="longitudinal", name="bearing_side", anchor=(0.0, 0.0))
    return section, side


def _seen_points(rng, alignment, n=60):
    """``n`` points on the bearing's front face (towards the start of the axis) and on its
    left side face: what a scanner under the bridge sees of it."""
    s, t, h = CENTRE
    front = np.column_stack([np.full(n // 2, s - LENGTH / 2), rng.uniform(t - WIDTH / 2, t + WIDTH / 2, n // 2),
                             rng.uniform(h - HEIGHT / 2, h + HEIGHT / 2, n // 2)])
    side = np.column_stack([rng.uniform(s - LENGTH / 2, s + LENGTH / 2, n - n // 2), np.full(n - n // 2, t - WIDTH / 2),
                            rng.uniform(h - HEIGHT / 2, h + HEIGHT / 2, n - n // 2)])
    sth = np.vstack([front, side]) + rng.normal(0, 0.002, (n, 3))
    return axis_frame(alignment).from_sth(sth)


@pytest.fixture
def curved():
    a = np.linspace(0, 0.5, 60)
    return Alignment(np.column_stack([1000 + 80 * np.sin(a), 2000 + 80 - 80 * np.cos(a), 30 + 0.02 * 80 * a]))


def test_a_bearing_seen_on_two_faces_gets_its_whole_design_volume(rng, curved):
    section, side = _templates()
    frame = axis_frame(curved)
    xyz = _seen_points(rng, curved)
    placed = mesh_instance(xyz, "bearing", 1, "auto", frame, SweepHint(section, source="segment", elevation=side), DESIGN)
    assert placed.method == "design" and placed.params["solid"] == "design"
    assert placed.params["template"] == {"name": "bearing", "from": "segment"}
    assert is_watertight(placed.mesh)
    # the size is the design's, placed where its faces meet the points
    assert mesh_volume(placed.mesh) == pytest.approx(WIDTH * HEIGHT * LENGTH, rel=0.12)
    centre = frame.to_sth(placed.mesh.vertices).mean(axis=0)
    assert centre == pytest.approx(CENTRE, abs=0.05)  # placed on its points, oriented by the axis
    hull = mesh_instance(xyz, "bearing", 1, "partition", frame, None)
    assert mesh_volume(hull.mesh) < 0.7 * WIDTH * HEIGHT * LENGTH  # what the points alone give


def test_without_an_elevation_the_length_comes_from_the_points_and_without_a_template_from_nothing(rng, curved):
    section, _ = _templates()
    frame = axis_frame(curved)
    xyz = _seen_points(rng, curved)
    placed = mesh_instance(xyz, "bearing", 1, "auto", frame, SweepHint(section, source="segment"), DESIGN)
    assert placed.params["along"] == "points' station range"
    assert mesh_volume(placed.mesh) == pytest.approx(WIDTH * HEIGHT * LENGTH, rel=0.12)
    alone = mesh_instance(xyz, "bearing", 1, "auto", frame, None, DESIGN)
    switched_off = mesh_instance(xyz, "bearing", 1, "auto", frame, SweepHint(section, source="segment"),
                                 MeshConfig(design=DesignConfig(small_from_design=False)))
    assert switched_off.method == "partition" and "design" not in switched_off.params
    assert switched_off.params["completion"] == {"template": None, "status": "points only"}
    assert alone.method == "partition" and "solid" not in alone.params
    front_only = xyz[:30]  # one face: no length along the axis
    refused = mesh_instance(front_only, "bearing", 1, "auto", frame, SweepHint(section, source="segment"), DESIGN)
    assert refused.method == "partition" and refused.params["design"].startswith("not placed")
    # recorded as meshed from its points alone, with the template named, and warned of
    assert refused.params["completion"]["status"] == "refused"
    assert refused.params["completion"]["template"] == "bearing"
    assert refused.warnings and "bearing_1" in refused.warnings[0] and "points alone" in refused.warnings[0]
    assert refused.params["surface"]["design"] == 0.0


def test_a_design_solid_its_points_do_not_fit_is_refused_and_the_points_meshed(rng, curved):
    section, side = _templates()
    frame = axis_frame(curved)
    xyz = _seen_points(rng, curved)
    s, t, h = CENTRE  # a sheet of the pier top under it, labeled bearing by mistake
    sheet = np.column_stack([rng.uniform(s - LENGTH / 2, s + LENGTH / 2, 90), rng.uniform(t - 1, t + 1, 90),
                             np.full(90, h - 0.4)])
    stray = np.vstack([xyz, frame.from_sth(sheet)])
    hint = SweepHint(section, source="segment", elevation=side)
    refused = mesh_instance(stray, "bearing", 1, "auto", frame, hint, DESIGN)
    assert refused.method == "partition" and "more than design_misfit" in refused.params["design"]
    assert refused.ok


def test_a_bearing_whose_middle_the_scan_missed_is_placed_on_both_its_ends(rng, curved):
    section, side = _templates()
    frame = axis_frame(curved)
    s = CENTRE[0]
    sth = frame.to_sth(_seen_points(rng, curved, n=120))
    ends = sth[np.abs(sth[:, 0] - s) > 0.25]  # 0.5 m of its 0.6 m unseen: the two ends of its side face
    placed = mesh_instance(frame.from_sth(ends), "bearing", 1, "auto", frame,
                           SweepHint(section, source="segment", elevation=side), DESIGN)
    assert placed.method == "design" and placed.params["stray_points"] == 0
    assert frame.to_sth(placed.mesh.vertices).mean(axis=0) == pytest.approx(CENTRE, abs=0.05)


def test_the_top_edge_of_a_pier_face_two_metres_off_is_left_out_of_a_bearings_place(rng, curved):
    section, side = _templates()
    frame = axis_frame(curved)
    xyz = _seen_points(rng, curved, n=24)
    s, t, h = CENTRE  # the pier's back face, its top edge lent to the bearing by labeling
    edge = np.column_stack([np.full(24, s + 2.0), rng.uniform(t - WIDTH / 2, t + WIDTH / 2, 24),
                            rng.uniform(h - 0.35, h - 0.2, 24)])
    lent = np.vstack([xyz, frame.from_sth(edge)])
    hint = SweepHint(section, source="segment", elevation=side)
    placed = mesh_instance(lent, "bearing", 1, "auto", frame, hint, DESIGN)
    assert placed.method == "design" and placed.params["stray_points"] == 24
    assert frame.to_sth(placed.mesh.vertices).mean(axis=0) == pytest.approx(CENTRE, abs=0.05)
    assert mesh_volume(placed.mesh) == pytest.approx(WIDTH * HEIGHT * LENGTH, rel=0.12)
    # without an elevation template no length tells the groups apart: the solid spans both
    both = mesh_instance(lent, "bearing", 1, "auto", frame, SweepHint(section, source="segment"), DESIGN)
    assert mesh_volume(both.mesh) > 2 * WIDTH * HEIGHT * LENGTH


@pytest.mark.parametrize("side_sign", [1, -1])
def test_a_bearing_seen_on_its_outer_side_face_only_is_placed_where_the_design_puts_it(rng, curved, side_sign):
    """Points on one side face fit a box on either side of it; the matched place says
    which, mirrored for the bearing on the other side of the axis."""
    section, side = _templates()
    frame = axis_frame(curved)
    s, t, h = CENTRE[0], side_sign * 3.05, CENTRE[2]
    outer = t + side_sign * WIDTH / 2  # the face away from the axis, seen from outside the bridge
    n = 40
    sth = np.column_stack([rng.uniform(s - LENGTH / 2, s + LENGTH / 2, n), np.full(n, outer),
                           rng.uniform(h, h + HEIGHT / 2, n)]) + rng.normal(0, 0.002, (n, 3))
    # the design template of the left bearing, its corner where the left bearing's is
    mask_cols = np.flatnonzero(section.mask.any(axis=0))
    mask_rows = np.flatnonzero(section.mask.any(axis=1))
    corner = (-3.05 - 0.5 * (mask_cols.min() + mask_cols.max() + 1) * PX,
              h + 0.5 * (mask_rows.min() + mask_rows.max() + 1) * PX)
    template = Template(section.image, section.mask, "bearing", PX, name="bearing", anchor=corner)
    placed = mesh_instance(frame.from_sth(sth), "bearing", 1, "auto", frame,
                           SweepHint(template, source="nearest offset", elevation=side), DESIGN)
    assert placed.method == "design"
    low, high = (frame.to_sth(placed.mesh.vertices).min(axis=0), frame.to_sth(placed.mesh.vertices).max(axis=0))
    inner = t - side_sign * WIDTH / 2
    assert sorted([low[1], high[1]]) == pytest.approx(sorted([inner, outer]), abs=0.03)
    assert (low[2], high[2]) == pytest.approx((h - HEIGHT / 2, h + HEIGHT / 2), abs=0.03)
