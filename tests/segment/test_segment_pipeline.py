import numpy as np
import pytest

from bridgetwin.axis import axis_frame
from bridgetwin.segment.config import MatchConfig, SectionConfig, SegmentConfig
from bridgetwin.segment.objects import segment_cloud
from bridgetwin.segment.sections import cross_sections


def iou(result, cloud, name):
    key = {v: k for k, v in cloud.classes.items()}[name]
    pred, true = result.cloud.label == key, cloud.label == key
    return (pred & true).sum() / (pred | true).sum()


def test_sections_cover_every_point_exactly_once(straight_bridge):
    cloud, axis = straight_bridge
    sth = axis_frame(axis).to_sth(cloud.xyz)
    slicing = cross_sections(sth, 0.7, SegmentConfig())
    counts = np.bincount(slicing.section, minlength=len(slicing.centres))
    assert counts.sum() == len(cloud) and (slicing.section >= 0).all()
    start = slicing.centres - slicing.thickness / 2
    inside = (sth[:, 0] >= start[slicing.section]) & (sth[:, 0] < start[slicing.section] + 0.7)
    assert inside.all()


@pytest.mark.parametrize("origin", [0.25, -3.6])
def test_sections_are_cut_from_their_origin(straight_bridge, origin):
    cloud, axis = straight_bridge
    sth = axis_frame(axis).to_sth(cloud.xyz)
    slicing = cross_sections(sth, 0.7, SegmentConfig(section=SectionConfig(origin=origin)))
    boundaries = slicing.centres - 0.35
    steps = (boundaries - origin) / 0.7
    assert np.allclose(steps, np.round(steps)), steps
    inside = (sth[:, 0] >= boundaries[slicing.section]) & (sth[:, 0] < boundaries[slicing.section] + 0.7)
    assert inside.all() and (slicing.section >= 0).all()


def test_a_stray_point_far_along_the_axis_is_named_before_the_sections_are_allocated(straight_bridge):
    from bridgetwin.core.errors import ParameterError

    cloud, axis = straight_bridge
    sth = axis_frame(axis).to_sth(cloud.xyz)
    stray = np.vstack([sth, [[2.0e6, 0.0, 0.0]]])  # 2,000 km down the axis: a corrupt point
    with pytest.raises(ParameterError, match=r"span 2,000,\d{3} m along the axis.*crop it to the bridge"):
        cross_sections(stray, 1.0, SegmentConfig())


def test_every_pixel_maps_back_to_its_points(straight_bridge):
    cloud, axis = straight_bridge
    sth = axis_frame(axis).to_sth(cloud.xyz)
    slicing = cross_sections(sth, 1.0, SegmentConfig())
    k = len(slicing.centres) // 2
    points = slicing.points_of(k)
    image = slicing.images[k]
    row, col = image.pixel_of(sth[points, 1], sth[points, 2])
    assert (row == slicing.row[points]).all() and (col == slicing.col[points]).all()
    assert (image.image[row, col] == 255).all()
    assert int((image.image > 0).sum()) == len(set(zip(row.tolist(), col.tolist())))


def test_planted_elements_are_found_and_their_points_labeled(straight_bridge, templates):
    cloud, axis = straight_bridge
    result = segment_cloud(cloud, templates, axis)
    assert iou(result, cloud, "box_girder") > 0.9
    assert iou(result, cloud, "pier") > 0.9
    assert iou(result, cloud, "guardrail") > 0.8
    ground = {v: k for k, v in cloud.classes.items()}["ground"]
    labeled_ground = {v: k for k, v in result.cloud.classes.items()}["ground"]
    # no template of the ground: its points are told by the terrain, not by a match
    assert (result.cloud.label[cloud.label == ground] == labeled_ground).mean() > 0.99


def test_the_terrain_label_can_be_left_off(straight_bridge, templates):
    from bridgetwin.segment.config import GroundConfig, SegmentConfig

    cloud, axis = straight_bridge
    result = segment_cloud(cloud, templates, axis, SegmentConfig(ground=GroundConfig(terrain_label=None)))
    ground = {v: k for k, v in cloud.classes.items()}["ground"]
    assert (result.cloud.label[cloud.label == ground] == 0).mean() > 0.99  # unmatched stays unlabeled


def test_instances_are_numbered_by_station_and_guardrails_by_side(straight_bridge, templates):
    cloud, axis = straight_bridge
    result = segment_cloud(cloud, templates, axis)
    piers = [i for i in result.instances if i.class_name == "pier"]
    assert [i.number for i in piers] == [1, 2]
    assert piers[0].s_max < piers[1].s_min
    assert abs((piers[0].s_min + piers[0].s_max) / 2 - 20.0) < 1.0
    rails = {i.side: i.number for i in result.instances if i.class_name == "guardrail"}
    assert rails == {"left": 1, "right": 2}


def test_uncertain_matches_follow_the_policy_and_the_decisions(straight_bridge, templates):
    cloud, axis = straight_bridge
    strict = SegmentConfig(match=MatchConfig(t1=0.99, t2=0.5, uncertain="reject"))
    rejected = segment_cloud(cloud, templates, axis, strict)
    uncertain = rejected.uncertain()
    assert uncertain and not rejected.kept[[m.status == "uncertain" for m in rejected.matches]].any()
    decisions = {m.key: True for m in uncertain}
    accepted = segment_cloud(cloud, templates, axis, strict, decisions)
    assert accepted.kept.all()
    assert (accepted.cloud.label > 0).sum() > (rejected.cloud.label > 0).sum()
