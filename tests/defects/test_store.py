"""The inspection database on SQLite and on a real PostgreSQL server: defects are checked
against the model, every command is one transaction, documents are versioned and stored by
content, and the audit log gives back the state at a date."""

from __future__ import annotations

import datetime as dt
import json
import time

import numpy as np
import pytest
from sqlalchemy import func, select

from bridgetwin.core.errors import BridgetwinError, DefectError
from bridgetwin.defects import DefectFilter, DefectInput, DocumentFilter
from bridgetwin.defects.schema import Audit, Defect, Document, DocumentVersion

PNG = b"\x89PNG\r\n\x1a\n" + bytes(range(200))


def counts(project) -> tuple[int, int, int, int]:
    with project.database.transaction(write=False) as session:
        return tuple(session.scalar(select(func.count()).select_from(t)) for t in (Defect, Document, DocumentVersion, Audit))


def crack(bridge, **changes) -> DefectInput:
    values = dict(element=bridge.guids["pier"], type="crack", position=bridge.on_pier(0.3), radius=0.25, grade=4,
                  crack_width=0.3, crack_length=1.2)
    values.update(changes)
    return DefectInput(**values)


def test_a_defect_on_the_pier_gets_its_outward_normal_and_the_severity_of_its_grade(project, small_bridge):
    added = project.add(crack(small_bridge))
    [listed] = project.list()
    assert listed == added
    assert listed["severity"] == "high" and listed["grade"] == 4 and listed["version"] == 1
    normal = np.array(listed["normal"])
    outward = np.array([np.cos(0.3), np.sin(0.3), 0.0])
    assert np.dot(normal, outward) > 0.99
    assert listed["created_by"] == "anna"


@pytest.mark.parametrize(
    "changes, words",
    [
        ({"element": "0000000000000000000000"}, "unknown IFC GlobalId"),
        ({"type": "cracks"}, "unknown defect type"),
        ({"grade": 7}, "grade 7"),
        ({"type": "spalling"}, "crack width"),
    ],
)
def test_bad_defects_are_refused_by_name_and_change_nothing(project, small_bridge, changes, words):
    before = counts(project)
    with pytest.raises(DefectError, match=words):
        project.add(crack(small_bridge, **changes))
    assert counts(project) == before


def test_a_position_within_its_radius_is_moved_onto_the_surface_and_a_farther_one_refused(project, small_bridge):
    near = crack(small_bridge, position=small_bridge.on_pier(1.0, out=0.2), radius=0.25)
    stored = np.array(project.add(near)["position"])
    axis_distance = np.linalg.norm((stored - small_bridge.pier_centre)[:2])
    assert axis_distance == pytest.approx(small_bridge.pier_radius, abs=0.003)  # moved onto the mantle
    before = counts(project)
    far = crack(small_bridge, position=small_bridge.on_pier(1.0, out=0.4), radius=0.25)
    with pytest.raises(DefectError, match=r"0\.4\d\d m off the surface"):
        project.add(far)
    assert counts(project) == before


def test_an_import_is_all_or_nothing(project, small_bridge, tmp_path):
    pier = small_bridge.guids["pier"]
    rows = ["element,type,x,y,z,radius,grade,notes"]
    for angle in (0.0, 1.0, 2.0):
        x, y, z = small_bridge.on_pier(angle)
        rows.append(f"{pier},efflorescence,{x},{y},{z},0.3,2,white")
    x, y, z = small_bridge.on_pier(3.0, out=2.0)
    good = tmp_path / "good.csv"
    good.write_text("\n".join(rows) + "\n")
    bad = tmp_path / "bad.csv"
    bad.write_text("\n".join(rows + [f"{pier},efflorescence,{x},{y},{z},0.3,2,off"]) + "\n")
    with pytest.raises(DefectError, match="bad.csv: row 4"):
        project.import_file(bad)
    assert project.list() == []
    assert len(project.import_file(good)) == 3
    assert {d["severity"] for d in project.list()} == {"low"}


def test_a_csv_without_a_required_column_is_refused_before_reading_rows(project, small_bridge, tmp_path):
    path = tmp_path / "short.csv"
    path.write_text("element,type,x,y,z\nA,crack,1,2,3\n")
    with pytest.raises(BridgetwinError, match="missing column.*radius"):
        project.import_file(path)
    assert counts(project)[0] == 0


def test_a_json_import_takes_a_list_under_defects(project, small_bridge, tmp_path):
    x, y, z = small_bridge.on_pier(2.0, dz=-3.0)
    path = tmp_path / "d.json"
    path.write_text(json.dumps({"defects": [{"element": small_bridge.guids["pier"], "type": "spalling", "x": x, "y": y,
                                             "z": z, "radius": 0.4, "severity": "medium"}]}))
    [added] = project.import_file(path)
    assert added["type"] == "spalling" and added["grade"] == 3


def test_an_edit_on_a_stale_version_is_refused_and_changes_nothing(project, small_bridge):
    guid = project.add(crack(small_bridge))["guid"]
    assert project.edit(guid, 1, {"status": "monitored"})["version"] == 2
    before = counts(project)
    with pytest.raises(DefectError, match="version 2.*version 1"):
        project.edit(guid, 1, {"status": "repaired"})
    [defect] = project.list()
    assert defect["status"] == "monitored" and counts(project) == before


def test_the_audit_log_gives_back_the_state_at_a_date(project, small_bridge):
    guid = project.add(crack(small_bridge))["guid"]
    time.sleep(0.01)
    between = dt.datetime.now(dt.UTC).replace(tzinfo=None)
    time.sleep(0.01)
    project.edit(guid, 1, {"status": "repaired", "grade": 1})
    [then] = project.list(at=between)
    [now] = project.list()
    assert (then["status"], then["severity"], then["version"]) == ("open", "high", 1)
    assert (now["status"], now["severity"], now["version"]) == ("repaired", "low", 2)
    assert project.list(at=between - dt.timedelta(days=1)) == []


def test_documents_are_versioned_stored_once_by_content_and_filtered(project, small_bridge):
    guid = project.add(crack(small_bridge))["guid"]
    photo = project.attach_bytes(guid, "north.png", PNG, "photo")
    project.attach_bytes(guid, "../../etc/copy.png", PNG, "photo")
    report = project.attach_bytes(guid, "report.txt", b"crack 0.3 mm\n", "report")
    newer = project.attach_bytes(guid, "report-v2.txt", b"crack 0.4 mm\n", "report", document=report["guid"])
    assert newer["version"] == 2 and [v["version"] for v in newer["versions"]] == [1, 2]
    files = [p for p in project.documents.root.rglob("*") if p.is_file()]
    assert len(files) == 3  # two photos share one file
    assert all(project.documents.root in p.parents for p in files)
    listed = project.docs(guid)
    assert len(listed) == 3 and listed[0]["guid"] == photo["guid"] and listed[2]["guid"] == report["guid"]
    assert [d["type"] for d in project.docs(guid, DocumentFilter(type="report"))] == ["report"]
    assert [d["guid"] for d in project.docs(guid, DocumentFilter(version=2))] == [report["guid"]]
    future = dt.datetime.now(dt.UTC).replace(tzinfo=None) + dt.timedelta(hours=1)
    assert project.docs(guid, DocumentFilter(created_from=future)) == []
    sha = newer["versions"][1]["sha256"]
    assert project.documents.get(sha) == b"crack 0.4 mm\n"


@pytest.mark.parametrize(
    "name, data, kind, words",
    [
        ("photo.png", b"MZ\x90\x00 not an image", "photo", "not image/png"),
        ("photo.exe", b"MZ\x90\x00", "photo", "must be one of"),
        ("photo.png", b"", "photo", "empty"),
        ("notes.txt", b"\xff\xfe\x00bad", "report", "UTF-8"),
    ],
)
def test_uploads_of_the_wrong_type_are_refused_and_change_nothing(project, small_bridge, name, data, kind, words):
    guid = project.add(crack(small_bridge))["guid"]
    before = counts(project)
    with pytest.raises(DefectError, match=words):
        project.attach_bytes(guid, name, data, kind)
    assert counts(project) == before
    assert not project.documents.root.exists() or not any(p.is_file() for p in project.documents.root.rglob("*"))


def test_an_oversized_upload_is_refused(project, small_bridge, monkeypatch):
    from bridgetwin.defects import store

    guid = project.add(crack(small_bridge))["guid"]
    monkeypatch.setattr(store, "MAX_DOCUMENT_BYTES", 1000)
    with pytest.raises(DefectError, match="more than the 1000"):
        project.attach_bytes(guid, "big.png", PNG + bytes(1000), "photo")
    assert project.docs(guid) == []


def test_filters_of_the_defect_list(project, small_bridge):
    pier, girder = small_bridge.guids["pier"], small_bridge.guids["box_girder"]
    project.add(crack(small_bridge))
    top = (small_bridge.pier_centre[0] + 10, small_bridge.pier_centre[1], small_bridge.pier_centre[2] + 7.0)
    project.add(DefectInput(element=girder, type="rust_stain", position=tuple(top), radius=0.5, severity="low"))
    assert [d["type"] for d in project.list(DefectFilter(element=girder))] == ["rust_stain"]
    assert [d["element"] for d in project.list(DefectFilter(severity="high"))] == [pier]
    assert [d["type"] for d in project.list(DefectFilter(type="crack"))] == ["crack"]
    assert len(project.list(DefectFilter(version=1))) == 2
    assert project.list(DefectFilter(modified_to=dt.datetime(2000, 1, 1))) == []


def test_the_migrations_go_down_and_up_again(project):
    from bridgetwin.defects.database import migrate

    from alembic import command
    from alembic.config import Config

    from bridgetwin.defects.database import MIGRATIONS

    config = Config()
    config.set_main_option("script_location", str(MIGRATIONS))
    with project.database.engine.begin() as connection:
        config.attributes["connection"] = connection
        command.downgrade(config, "base")
    assert not project.database.is_current()
    migrate(project.database)
    assert project.database.is_current()


def test_the_state_at_the_date_of_an_inspection(project, small_bridge):
    from bridgetwin.defects.schema import Defect as DefectRow

    today = dt.datetime.now(dt.UTC).date()
    first = project.add_inspection(today - dt.timedelta(days=30), "Anna Muster", "principal")
    guid = project.add(crack(small_bridge, inspection=first))["guid"]
    # The defect was recorded during the inspection a month ago and repaired since.
    with project.database.transaction() as session:
        past = dt.datetime.combine(today - dt.timedelta(days=30), dt.time(10))
        session.query(Audit).filter(Audit.guid == guid).update({"at": past})
        session.query(DefectRow).filter(DefectRow.guid == guid).update({"created": past, "modified": past})
    project.edit(guid, 1, {"status": "repaired"})
    [then] = project.list(at=project.inspection_end(first))
    assert (then["status"], then["inspection"]) == ("open", first)
    assert project.list()[0]["status"] == "repaired"
    with pytest.raises(DefectError, match="no inspection 999"):
        project.add(crack(small_bridge, inspection=999))
    with pytest.raises(DefectError, match="kind"):
        project.add_inspection(today, "Anna Muster", "casual")
