"""``instances.json``: the template that made each instance, its anchor and score, read
back with a shape check."""

import json

import numpy as np
import pytest

from bridgetwin.core.errors import InputFileError
from bridgetwin.segment.config import MatchConfig, SectionConfig, SegmentConfig
from bridgetwin.segment.folder import instance_records, read_instances, write_outputs
from bridgetwin.segment.objects import segment_cloud


@pytest.fixture(scope="module")
def segmented(straight_bridge, templates):
    cloud, axis = straight_bridge
    return segment_cloud(cloud, templates, axis)


def test_each_instance_names_the_template_that_labeled_it(segmented, templates):
    records = {(r["class"], r["number"]): r for r in instance_records(segmented)}
    made_by = {key: r["template"] for key, r in records.items()}
    assert made_by == {
        ("box_girder", 1): "box_girder",
        ("guardrail", 1): "guardrail_left",
        ("guardrail", 2): "guardrail_right",
        ("pier", 1): "pier",
        ("pier", 2): "pier",
    }
    anchors = {t.name: t.anchor for t in templates}
    for record in records.values():
        assert record["view"] == "cross" and not record["mirrored"]
        assert record["anchor"] == pytest.approx(anchors[record["template"]])
        # the design section is where the bridge was built: the matches sit at the anchor
        assert np.abs(np.subtract(record["matched_anchor"], record["anchor"])).max() <= 0.25
        assert record["share"] > 0.9 and 0.5 <= record["score"] <= 1.0 and record["matches"] >= 1
    assert records[("pier", 1)]["s_max"] < records[("pier", 2)]["s_min"]


def test_instances_json_is_written_and_read_back_checked(segmented, tmp_path):
    out = write_outputs(segmented, tmp_path / "seg", {})
    records = read_instances(out)
    assert records == read_instances(out / "instances.json") == json.loads(json.dumps(instance_records(segmented)))
    broken = [dict(records[0], anchor=[1.0])] + records[1:]
    (out / "instances.json").write_text(json.dumps(broken))
    with pytest.raises(InputFileError, match="anchor of box_girder 1 must be two numbers"):
        read_instances(out)
    (out / "instances.json").write_text(json.dumps([{"class": "pier"}]))
    with pytest.raises(InputFileError, match="instances.json.*'number' is missing"):
        read_instances(out)


def test_a_mirrored_match_is_recorded_as_mirrored(rng):
    from test_refinement import _cloud, _left_bearing_template, _support_picture

    picture = _support_picture()
    cloud, alignment = _cloud(picture, rng)
    result = segment_cloud(cloud, [_left_bearing_template(picture)], alignment,
                           SegmentConfig(section=SectionConfig(thickness=1.0), match=MatchConfig(uncertain="reject")))
    records = [r for r in instance_records(result) if r["class"] == "bearing"]
    sides = {r["mirrored"]: r["matched_anchor"][0] for r in records}
    assert len(records) == 2 and set(sides) == {False, True}
    assert sides[True] > 0 > sides[False]  # the right bearing is the mirror of the left template
