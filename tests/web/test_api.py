"""The web API on a real project database: roles, passwords, uploads and optimistic
locking. Every refused request leaves the database as it was."""

from __future__ import annotations

import pytest

from bridgetwin.defects import DefectProject


def state(folder):
    with DefectProject(folder) as project:
        defects = project.list()
        return defects, {d["guid"]: project.docs(d["guid"]) for d in defects}


def test_a_wrong_password_is_refused(client):
    response = client.post("/api/login", json={"name": "anna", "password": "not-her-password"})
    assert response.status_code == 401 and "wrong user name or password" in response.json()["detail"]
    assert client.get("/api/defects").status_code == 401


def test_a_planner_reads_but_cannot_write(client, served_project, sample, login, png):
    folder, guids = served_project
    login("paul")
    assert len(client.get("/api/defects").json()) == 2
    before = state(folder)
    new = {"element": sample.guids["pier"], "type": "crack", "position": list(sample.on_pier(3.0)), "radius": 0.2,
           "grade": 2}
    assert client.post("/api/defects", json=new).status_code == 403
    assert client.patch(f"/api/defects/{guids['crack']}", json={"version": 1, "changes": {"status": "repaired"}}).status_code == 403
    upload = client.post(f"/api/defects/{guids['crack']}/documents", files={"file": ("a.png", png, "image/png")},
                         data={"type": "photo"})
    assert upload.status_code == 403
    assert client.get("/api/users").status_code == 403
    assert state(folder) == before


def test_documents_are_filtered_and_served_by_content(client, served_project, login):
    folder, guids = served_project
    login("paul")
    everything = client.get(f"/api/defects/{guids['crack']}/documents").json()
    assert [d["type"] for d in everything] == ["photo", "photo", "report"]
    assert [d["type"] for d in client.get(f"/api/defects/{guids['crack']}/documents?type=report").json()] == ["report"]
    assert [d["guid"] for d in client.get(f"/api/defects/{guids['crack']}/documents?version=2").json()] == [guids["report"]]
    assert client.get(f"/api/defects/{guids['crack']}/documents?created_from=2999-01-01").json() == []
    newest = client.get(f"/api/documents/{guids['report']}/file?download=true")
    assert newest.content == b"crack 0.4 mm\n"
    assert newest.headers["content-disposition"].startswith("attachment")
    first = client.get(f"/api/documents/{guids['report']}/file?version=1")
    assert first.content == b"crack 0.3 mm\n" and first.headers["content-type"].startswith("text/plain")


def test_an_inspector_places_a_defect_and_uploads_a_photo(client, served_project, sample, login, png):
    folder, _ = served_project
    login("anna")
    new = {"element": sample.guids["box_girder"], "type": "efflorescence",
           "position": list(sample.on_girder_soffit(4.0, 1.0)), "radius": 0.5, "severity": "medium"}
    created = client.post("/api/defects", json=new)
    assert created.status_code == 201, created.text
    guid = created.json()["guid"]
    upload = client.post(f"/api/defects/{guid}/documents", files={"file": ("../../../etc/evil.png", png, "image/png")},
                         data={"type": "photo"})
    assert upload.status_code == 201, upload.text
    stored = upload.json()["versions"][0]
    assert stored["filename"] == "evil.png"
    path = folder / "documents" / stored["sha256"][:2] / stored["sha256"]
    assert path.read_bytes() == png
    with DefectProject(folder) as project:
        [defect] = [d for d in project.list() if d["guid"] == guid]
        assert defect["created_by"] == "anna"


@pytest.mark.parametrize("name, data, media, words", [
    ("photo.png", b"GIF89a not a png", "image/png", "not image/png"),
    ("script.html", b"<script>alert(1)</script>", "text/html", "a photo must be one of"),
])
def test_wrongly_typed_uploads_are_refused(client, served_project, name, data, media, words, login):
    folder, guids = served_project
    login("anna")
    before = state(folder)
    response = client.post(f"/api/defects/{guids['crack']}/documents", files={"file": (name, data, media)},
                           data={"type": "photo"})
    assert response.status_code == 400 and words in response.json()["detail"]
    assert state(folder) == before


def test_an_oversized_upload_is_refused(client, served_project, monkeypatch, login, png):
    from bridgetwin.defects import store

    folder, guids = served_project
    login("anna")
    monkeypatch.setattr(store, "MAX_DOCUMENT_BYTES", 100_000)
    before = state(folder)
    response = client.post(f"/api/defects/{guids['crack']}/documents",
                           files={"file": ("big.png", png + bytes(200_000), "image/png")}, data={"type": "photo"})
    assert response.status_code == 400 and "100000" in response.json()["detail"]
    huge = client.post(f"/api/defects/{guids['crack']}/documents",
                       files={"file": ("huge.png", png + bytes(1_300_000), "image/png")}, data={"type": "photo"})
    assert huge.status_code == 413  # refused before the body is parsed
    assert state(folder) == before


def test_an_edit_on_a_stale_version_is_a_conflict(client, served_project, login):
    folder, guids = served_project
    login("anna")
    assert client.patch(f"/api/defects/{guids['stain']}", json={"version": 1, "changes": {"status": "monitored"}}).json()["version"] == 2
    before = state(folder)
    stale = client.patch(f"/api/defects/{guids['stain']}", json={"version": 1, "changes": {"status": "repaired"}})
    assert stale.status_code == 409 and "version 2" in stale.json()["detail"]
    assert state(folder) == before


def test_the_manager_manages_users_and_the_schema(client, login):
    login("maria")
    assert client.post("/api/users", json={"name": "ines", "password": "ines-inspects", "role": "inspector"}).status_code == 201
    assert {u["name"] for u in client.get("/api/users").json()} == {"anna", "paul", "maria", "ines"}
    assert client.get("/api/schema").json() == {"current": True}
    assert client.post("/api/defects", json={}).status_code in (403, 422)
    client.post("/api/logout")
    login_ines = client.post("/api/login", json={"name": "ines", "password": "ines-inspects"})
    assert login_ines.json()["role"] == "inspector"


def test_no_path_escapes_the_served_folders(client):
    for path in ("/static/../app.py", "/static/%2e%2e/app.py", "/vendor/three/build/../../../../app.py",
                 "/vendor/web-ifc/..%2f..%2f..%2fapp.py"):
        response = client.get(path)
        assert response.status_code == 404 or b"create_app" not in response.content, path
