"""Hidden parts completed from the template's design section, registered onto the points."""

import numpy as np
import pytest

from bridgetwin.core.types import Template
from bridgetwin.mesh.config import DesignConfig, MeshConfig
from bridgetwin.mesh.geometry import is_watertight, mesh_volume
from bridgetwin.mesh.objects import SweepHint, mesh_instance
from bridgetwin.axis.frame import axis_frame
from bridgetwin.core.types import Alignment

PX = 0.1


def curved_axis(radius=100.0, length=40.0):
    angle = np.linspace(0.0, length / radius, 50)
    return axis_frame(Alignment(np.column_stack([radius * np.sin(angle), radius * (1 - np.cos(angle)), np.zeros(50)])))

# a 4.0 m x 2.0 m box with a 3.2 m x 1.4 m inner cell, top at h = 0, centred on the axis
OUTER, CELL = (4.0, 2.0), (3.2, 1.4)
TRUE_AREA = OUTER[0] * OUTER[1] - CELL[0] * CELL[1]


def _box_template(anchor=(-2.2, 0.2)) -> Template:
    """The hollow box's mask drawn as synth draws masks: grown 1 px on the top and left
    faces, 2 px on the bottom and right ones (1.5 px on average), its cell likewise."""
    mask = np.zeros((30, 50), bool)
    mask[1:24, 1:44] = True  # outer: rows 0.1 m above the top to 0.2 m below the bottom
    mask[6:17, 7:36] = False  # cell: the walls grown into it likewise
    return Template(mask.astype(np.uint8) * 255, mask, "box_girder", PX, anchor=anchor, name="box")


def _outer_faces(rng, length=10.0, count=60000, shift=(0.0, 0.0)):
    """(N, 3) station/offset/height points, about 5 cm apart as in the demo scan, on the box's outer faces only (the cell is
    never seen), moved by ``shift`` (t, h) metres."""
    s = rng.uniform(0, length, count)
    u = rng.uniform(-1, 1, count)
    side = rng.integers(0, 4, count)
    w, d = OUTER[0] / 2, OUTER[1]
    t = np.select([side == 0, side == 1], [np.full_like(u, -w), np.full_like(u, w)], w * u)
    h = np.select([side == 0, side == 1, side == 2], [-d / 2 + d / 2 * u] * 2 + [np.zeros_like(u)], np.full_like(u, -d))
    return np.column_stack([s, t + shift[0], h + shift[1] + rng.normal(0, 0.003, count)])


@pytest.mark.parametrize("shift", [(0.0, 0.0), (0.12, -0.1)])
def test_the_inner_cell_is_completed_from_the_design_even_when_the_axis_lies_off(rng, shift):
    axis = curved_axis()
    # the points lie ``shift`` off where the template's anchor puts the box, as they do
    # on an axis estimated from the cloud
    sth = _outer_faces(rng, shift=shift)
    result = mesh_instance(axis.from_sth(sth), "box_girder", 1, "sweep", axis, SweepHint(template=_box_template()))
    assert result.ok and is_watertight(result.mesh)
    assert result.params["voids"] == 1  # the cell no scanner saw
    assert result.params["completion"]["status"] == "design"
    # moved onto the points (and by half a pixel for the mask grown unevenly)
    assert result.params["completion"]["shift"] == pytest.approx(np.hypot(*shift), abs=0.1)
    length = np.ptp(sth[:, 0])
    assert mesh_volume(result.mesh) == pytest.approx(TRUE_AREA * length, rel=0.04)
    surface = result.params["surface"]
    # the cell's faces are design, the outer faces points
    cell_share = 2 * (CELL[0] + CELL[1]) / (2 * (CELL[0] + CELL[1]) + 2 * (OUTER[0] + OUTER[1]))
    assert surface["design"] == pytest.approx(cell_share, abs=0.08)
    assert surface["points"] + surface["design"] == pytest.approx(1.0, abs=1e-3) and surface["closed"] == 0.0
    as_matched = mesh_instance(axis.from_sth(sth), "box_girder", 1, "sweep", axis, SweepHint(template=_box_template()),
                               MeshConfig(design=DesignConfig(complete_from_design=False)))
    if shift != (0.0, 0.0):  # without registering, the matched place leaves the section off the points
        off = abs(mesh_volume(as_matched.mesh) / (TRUE_AREA * length) - 1)
        assert off > abs(mesh_volume(result.mesh) / (TRUE_AREA * length) - 1)


def test_a_design_section_reaching_far_beyond_the_points_is_refused_with_a_warning(rng):
    axis = curved_axis()
    sth = _outer_faces(rng)
    deep = np.zeros((50, 50), bool)  # the template of a box 2 m deeper than the one scanned
    deep[1:44, 1:44] = True
    deep[6:37, 7:36] = False
    template = Template(deep.astype(np.uint8) * 255, deep, "box_girder", PX, anchor=(-2.2, 0.2), name="deep_box")
    result = mesh_instance(axis.from_sth(sth), "box_girder", 1, "sweep", axis, SweepHint(template=template))
    assert result.ok and is_watertight(result.mesh)
    completion = result.params["completion"]
    assert completion["status"] == "refused" and completion["template"] == "deep_box"
    assert "completion_reach" in completion["reason"]
    assert result.params["profile"].startswith("points")
    assert result.params["surface"]["design"] == 0.0
    assert len(result.warnings) == 1 and "deep_box" in result.warnings[0] and "points alone" in result.warnings[0]


def test_a_template_with_no_outline_is_named_and_the_element_meshed_from_its_points(rng):
    axis = curved_axis()
    sth = _outer_faces(rng)
    empty = np.zeros((30, 50), bool)
    empty[3, 3] = True  # a speck: no outline survives the inward shift
    template = Template(empty.astype(np.uint8) * 255, empty, "box_girder", PX, anchor=(-2.2, 0.2), name="speck")
    result = mesh_instance(axis.from_sth(sth), "box_girder", 1, "sweep", axis, SweepHint(template=template))
    assert result.ok
    assert result.params["completion"]["template"] == "speck"
    assert result.params["completion"]["status"] in ("points only", "refused")
    assert result.warnings and "speck" in result.warnings[0]


def test_a_long_element_wandering_off_the_axis_is_swept_along_its_points(rng):
    # an estimated axis wanders off the design axis along a long bridge: here it drifts
    # 0.25 m across and 0.1 m up over 100 m, and sways 5 cm either way every 40 m
    axis = axis_frame(Alignment(np.column_stack([np.linspace(0, 100, 21), np.zeros(21), np.zeros(21)])))
    sth = _outer_faces(rng, length=100.0, count=60000)
    sth[:, 1] += 0.25 * sth[:, 0] / 100.0 + 0.05 * np.sin(2 * np.pi * sth[:, 0] / 40.0)
    sth[:, 2] += 0.1 * sth[:, 0] / 100.0
    xyz = axis.from_sth(sth)
    result = mesh_instance(xyz, "box_girder", 1, "sweep", axis, SweepHint(template=_box_template()))
    assert result.ok and is_watertight(result.mesh)
    pieces = result.params["completion"]["pieces"]
    assert len(pieces) == 20 and result.params["voids"] == 1  # about 5 m each
    moves = np.array([p["move"] for p in pieces])
    assert moves[-1, 0] - moves[0, 0] == pytest.approx(0.25 * 0.95, abs=0.04)  # first and last middles 95 m apart
    from bridgetwin.evaluate.mesh import point_mesh_distance

    pick = xyz[rng.choice(len(xyz), 5000, replace=False)]
    assert point_mesh_distance(pick, result.mesh.vertices, result.mesh.faces).mean() < 0.01
    assert mesh_volume(result.mesh) == pytest.approx(TRUE_AREA * np.ptp(sth[:, 0]), rel=0.02)


def test_an_axis_drifting_farther_than_one_search_reaches_is_followed_piece_by_piece(rng):
    # where a long stretch of the deck top was not scanned, the estimated axis height is
    # carried on at one grade and drifts off the design's: here 0.6 m up over 100 m, twice
    # the ``completion_search`` one registration tries from the whole element's place
    axis = axis_frame(Alignment(np.column_stack([np.linspace(0, 100, 21), np.zeros(21), np.zeros(21)])))
    sth = _outer_faces(rng, length=100.0, count=60000)
    sth[:, 2] += 0.6 * sth[:, 0] / 100.0
    xyz = axis.from_sth(sth)
    result = mesh_instance(xyz, "box_girder", 1, "sweep", axis, SweepHint(template=_box_template()))
    assert result.ok and is_watertight(result.mesh)
    moves = np.array([p["move"] for p in result.params["completion"]["pieces"]])
    assert moves[-1, 1] - moves[0, 1] == pytest.approx(0.6 * 0.95, abs=0.04)  # first and last middles 95 m apart
    from bridgetwin.evaluate.mesh import point_mesh_distance

    pick = xyz[rng.choice(len(xyz), 5000, replace=False)]
    assert point_mesh_distance(pick, result.mesh.vertices, result.mesh.faces).mean() < 0.01
    assert mesh_volume(result.mesh) == pytest.approx(TRUE_AREA * np.ptp(sth[:, 0]), rel=0.02)


def test_a_layer_thinner_than_a_pixel_keeps_its_design_thickness_from_the_exact_section(rng):
    """A pavement 8 cm thick seen only from above: its mask (one 10 cm row, grown for
    matching) cannot say how thick it is; the template's exact design section can."""
    axis = curved_axis()
    count, length = 40000, 10.0
    sth = np.column_stack([rng.uniform(0, length, count), rng.uniform(-2.0, 2.0, count),
                           rng.normal(0.0, 0.003, count)])
    mask = np.zeros((6, 45), bool)
    mask[1:4, 1:43] = True  # the layer's row (h 0 to -0.1 m) grown by a pixel
    layer = np.array([[0.2, -0.2], [4.2, -0.2], [4.2, -0.28], [0.2, -0.28]])  # from the corner (-2.2, 0.2)
    true_volume = 4.0 * 0.08 * np.ptp(sth[:, 0])
    volumes = {}
    for name, section in (("mask", None), ("exact", ((layer,),))):
        template = Template(mask.astype(np.uint8) * 255, mask, "pavement", PX, anchor=(-2.2, 0.2), name=name,
                            section=section)
        result = mesh_instance(axis.from_sth(sth), "pavement", 1, "sweep", axis, SweepHint(template=template))
        assert result.ok and is_watertight(result.mesh)
        volumes[name] = mesh_volume(result.mesh)
    assert volumes["exact"] == pytest.approx(true_volume, rel=0.02)
    assert abs(volumes["mask"] / true_volume - 1) > 0.1  # the mask alone is a pixel off
