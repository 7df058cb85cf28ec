"""The viewer in Debian's Chromium (headless, driven by Playwright) against the app run by
uvicorn: the model and its defects render, a click on a defect lists its documents and
filters them, an inspector places a defect by clicking the model, a planner cannot."""

from __future__ import annotations

import numpy as np

from bridgetwin.defects import DefectProject


def open_viewer(page, base: str, user: str, password: str) -> None:
    page.goto(base + "/")
    page.fill("#login-name", user)
    page.fill("#login-password", password)
    page.click("#login-button")
    page.wait_for_function("window.bridgetwin && window.bridgetwin.loaded === true")


def look_at_defect(page, folder, guid: str) -> dict:
    with DefectProject(folder) as project:
        [defect] = [d for d in project.list() if d["guid"] == guid]
    page.evaluate("([p, n]) => window.bridgetwin.lookAt(p, n, 6)", [defect["position"], defect["normal"]])
    page.evaluate("() => window.bridgetwin.rendered()")
    return page.evaluate("(g) => window.bridgetwin.screenPositionOfDefect(g)", guid)


def rows(page) -> int:
    return page.locator("#documents tbody tr").count()


def test_a_planner_clicks_a_defect_and_filters_its_documents(live_server, page, passwords):
    base, folder, guids = live_server
    open_viewer(page, base, "paul", passwords["paul"])
    assert page.evaluate("() => window.bridgetwin.firstRenderMs") > 0
    assert page.locator("#place-button").is_hidden()
    where = look_at_defect(page, folder, guids["crack"])
    page.mouse.click(where["x"], where["y"])
    page.wait_for_selector("#defect-panel:not([hidden])")
    page.wait_for_function("document.querySelectorAll('#documents tbody tr').length === 3")
    assert "crack" in page.text_content("#defect-title")
    page.select_option("#filter-type", "report")
    page.click("#filter-button")
    page.wait_for_function("document.querySelectorAll('#documents tbody tr').length === 1")
    assert page.text_content("#documents tbody tr td:nth-child(2)") == "report.txt"
    page.select_option("#filter-type", "")
    page.fill("#filter-created-from", "2999-01-01")
    page.click("#filter-button")
    page.wait_for_function("document.querySelectorAll('#documents tbody tr').length === 0")
    page.fill("#filter-created-from", "")
    page.fill("#filter-version", "2")
    page.click("#filter-button")
    page.wait_for_function("document.querySelectorAll('#documents tbody tr').length === 1")
    with page.expect_download() as download:
        page.click("#documents tbody tr a:text('download')")
    assert open(download.value.path(), "rb").read() == b"crack 0.4 mm\n"


def test_a_click_on_an_element_lists_its_defects_and_properties(live_server, page, passwords):
    base, folder, guids = live_server
    open_viewer(page, base, "paul", passwords["paul"])
    with DefectProject(folder) as project:
        pier = project.list()[0]["element"]
    point = page.evaluate("(g) => window.bridgetwin.screenPointOnElement(g)", pier)
    assert point is not None
    page.mouse.click(point["x"], point["y"])
    page.wait_for_selector("#element-panel:not([hidden])")
    page.wait_for_function("document.querySelectorAll('#element-defects a').length === 2")
    assert "IfcColumn" in page.text_content("#element-class")
    assert page.locator("#element-properties h4").count() > 0


def test_an_inspector_places_a_defect_with_a_photo(live_server, page, sample, passwords, png):
    base, folder, _ = live_server
    open_viewer(page, base, "anna", passwords["anna"])
    girder = sample.guids["box_girder"]
    page.evaluate("([p, n]) => window.bridgetwin.lookAt(p, n, 8)", [list(sample.on_girder_soffit(5.0)), [0.2, 0.1, -1.0]])
    page.evaluate("() => window.bridgetwin.rendered()")
    page.click("#place-button")
    point = page.evaluate("(g) => window.bridgetwin.screenPointOnElement(g)", girder)
    assert point is not None
    page.mouse.click(point["x"], point["y"])
    page.wait_for_selector("#new-defect-panel:not([hidden])")
    page.select_option("#new-type", "efflorescence")
    page.select_option("#new-severity", "high")
    page.fill("#new-radius", "0.5")
    page.fill("#new-notes", "white deposits")
    page.set_input_files("#new-photo", files=[{"name": "soffit.png", "mimeType": "image/png", "buffer": png}])
    page.click("#new-save")
    page.wait_for_function("document.getElementById('message').textContent.includes('saved')")
    with DefectProject(folder) as project:
        [new] = [d for d in project.list() if d["element"] == girder]
        docs = project.docs(new["guid"])
    assert (new["type"], new["severity"], new["notes"], new["created_by"]) == ("efflorescence", "high", "white deposits", "anna")
    assert abs(new["position"][2] - sample.on_girder_soffit()[2]) < 0.01  # on the soffit
    assert np.dot(new["normal"], [0, 0, -1]) > 0.99  # facing down
    assert [d["versions"][0]["filename"] for d in docs] == ["soffit.png"]
    assert page.locator("#documents tbody tr").count() == 1


def test_a_planner_is_refused_writing(live_server, page, sample, passwords):
    base, folder, guids = live_server
    open_viewer(page, base, "paul", passwords["paul"])
    with DefectProject(folder) as project:
        before = project.list()
    status = page.evaluate(
        """async (body) => (await fetch('/api/defects', {method: 'POST', headers: {'content-type': 'application/json'},
                                                         body: JSON.stringify(body)})).status""",
        {"element": sample.guids["pier"], "type": "crack", "position": list(sample.on_pier(2.0)), "radius": 0.2, "grade": 2},
    )
    assert status == 403
    with DefectProject(folder) as project:
        assert project.list() == before


def test_an_inspector_edits_a_defect_adds_a_document_version_and_meets_a_stale_edit(live_server, page, passwords):
    base, folder, guids = live_server
    open_viewer(page, base, "anna", passwords["anna"])
    where = look_at_defect(page, folder, guids["crack"])
    page.mouse.click(where["x"], where["y"])
    page.wait_for_selector("#edit-form:not([hidden])")
    page.wait_for_function("document.querySelectorAll('#documents tbody tr').length === 3")
    page.select_option("#edit-status", "monitored")
    page.click("#edit-save")
    page.wait_for_function("document.getElementById('message').textContent.includes('version 2')")
    page.select_option("#upload-type", "report")
    page.select_option("#upload-document", guids["report"])
    page.set_input_files("#upload-file", files=[{"name": "report-3.txt", "mimeType": "text/plain", "buffer": b"crack 0.5 mm\n"}])
    page.click("#upload-button")
    page.wait_for_function("[...document.querySelectorAll('#documents tbody tr td:nth-child(3)')].some(td => td.textContent === '3')")
    # Someone else changes the defect meanwhile: this page's version is stale.
    with DefectProject(folder, who="bert") as project:
        project.edit(guids["crack"], 2, {"notes": "seen by bert"})
        before = [d for d in project.list() if d["guid"] == guids["crack"]]
    page.select_option("#edit-status", "repaired")
    page.click("#edit-save")
    page.wait_for_function("document.getElementById('message').className === 'error'")
    assert "version 3" in page.text_content("#message")
    with DefectProject(folder) as project:
        assert [d for d in project.list() if d["guid"] == guids["crack"]] == before
        [report] = [d for d in project.docs(guids["crack"]) if d["guid"] == guids["report"]]
    assert report["version"] == 3 and report["versions"][-1]["author"] == "anna"


def test_the_manager_sees_the_users(live_server, page, passwords):
    base, _, _ = live_server
    page.goto(base + "/")
    page.fill("#login-name", "maria")
    page.fill("#login-password", passwords["maria"])
    page.click("#login-button")
    page.wait_for_function("window.bridgetwin && window.bridgetwin.loaded === true")
    page.click("#users-button")
    page.wait_for_function("document.querySelectorAll('#users tbody tr').length === 3")
    assert "newest schema" in page.text_content("#schema-state")
