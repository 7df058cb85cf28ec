"""Defects as BCF 2.1 and 3.0 topics: an export read back gives the same defects, an
import updates known ones and adds new ones where the viewpoint looks at the element."""

from __future__ import annotations

import numpy as np
import pytest

from bridgetwin.core.errors import DefectError
from bridgetwin.defects import DefectInput, DefectProject


@pytest.fixture
def sqlite_project(tmp_path, small_bridge):
    with DefectProject(tmp_path / "project", who="anna", create=True) as project:
        project.init(small_bridge.ifc)
        yield project


@pytest.mark.parametrize("version", ["2.1", "3.0"])
def test_topics_read_back_into_an_empty_database_give_the_same_defects(sqlite_project, small_bridge, tmp_path, version):
    pier = small_bridge.guids["pier"]
    first = sqlite_project.add(DefectInput(element=pier, type="crack", position=small_bridge.on_pier(0.5, dz=1.0),
                                           radius=0.3, grade=3, notes="vertical crack"))
    second = sqlite_project.add(DefectInput(element=pier, type="efflorescence", position=small_bridge.on_pier(2.5),
                                            radius=0.6, severity="low"))
    path = tmp_path / f"defects-{version}.bcf"
    assert sqlite_project.export_bcf(path, version) == 2
    with DefectProject(tmp_path / "other", who="bert", create=True) as other:
        other.init(small_bridge.ifc)
        assert other.import_bcf(path) == (2, 0)
        back = {d["guid"]: d for d in other.list()}
    for original in (first, second):
        copy = back[original["guid"]]
        for key in ("element", "type", "severity", "grade", "radius", "notes", "status"):
            assert copy[key] == original[key], key
        assert np.linalg.norm(np.subtract(copy["position"], original["position"])) < 0.01


def test_an_import_updates_known_defects_and_is_all_or_nothing(sqlite_project, small_bridge, tmp_path):
    pier = small_bridge.guids["pier"]
    defect = sqlite_project.add(DefectInput(element=pier, type="crack", position=small_bridge.on_pier(0.5), radius=0.3, grade=3))
    path = tmp_path / "d.bcf"
    sqlite_project.export_bcf(path, "3.0")
    sqlite_project.edit(defect["guid"], 1, {"status": "repaired", "notes": "injected with epoxy"})
    assert sqlite_project.import_bcf(path) == (0, 1)  # the topic's older state wins: it is what the planner saw
    [now] = sqlite_project.list()
    assert (now["status"], now["notes"], now["version"]) == ("open", "", 3)


def test_a_topic_of_an_unknown_type_is_refused_and_nothing_changes(sqlite_project, small_bridge, tmp_path):
    import bcf.v3.bcfxml

    pier = small_bridge.guids["pier"]
    sqlite_project.add(DefectInput(element=pier, type="crack", position=small_bridge.on_pier(0.5), radius=0.3, grade=3))
    path = tmp_path / "d.bcf"
    sqlite_project.export_bcf(path, "3.0")
    with DefectProject(tmp_path / "other", who="bert", create=True) as other:
        other.init(small_bridge.ifc)
        bcf_file = bcf.v3.bcfxml.BcfXml.load(path)
        [handler] = bcf_file.topics.values()
        handler.topic.topic_type = "graffiti"
        broken = tmp_path / "broken.bcf"
        bcf_file.save(broken)
        with pytest.raises(DefectError, match="unknown defect type 'graffiti'"):
            other.import_bcf(broken)
        assert other.list() == []
