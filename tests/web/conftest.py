"""A served defect project on the sample bridge, with an inspector, a planner and a
manager, and a headless Debian Chromium driven by Playwright."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from bridgetwin.defects.sample import write_sample_bridge
from bridgetwin.web.app import CHROMIUM_FLAGS

CHROMIUM = Path("/usr/bin/chromium")
PASSWORDS = {"anna": ("inspector", "anna-inspects"), "paul": ("planner", "paul-plans-it"),
             "maria": ("manager", "maria-manages")}
PNG = b"\x89PNG\r\n\x1a\n" + bytes(range(256))


@pytest.fixture(scope="session")
def sample(tmp_path_factory):
    return write_sample_bridge(tmp_path_factory.mktemp("model") / "bridge.ifc")


def make_project(folder: Path, sample):
    """A project with users and two defects on the pier, the first with three documents
    (two photos, one report in two versions)."""
    from bridgetwin.defects import DefectInput, DefectProject

    with DefectProject(folder, who="anna", create=True) as project:
        project.init(sample.ifc)
        for name, (role, password) in PASSWORDS.items():
            project.add_user(name, password, role)
        pier = sample.guids["pier"]
        crack = project.add(DefectInput(element=pier, type="crack", position=sample.on_pier(0.0, dz=2.0), radius=0.4,
                                        grade=4, crack_width=0.3, notes="vertical crack"))
        stain = project.add(DefectInput(element=pier, type="rust_stain", position=sample.on_pier(1.2, dz=-1.0),
                                        radius=0.3, severity="low"))
        project.attach_bytes(crack["guid"], "north.png", PNG, "photo")
        project.attach_bytes(crack["guid"], "detail.png", PNG + b"detail", "photo")
        report = project.attach_bytes(crack["guid"], "report.txt", b"crack 0.3 mm\n", "report")
        project.attach_bytes(crack["guid"], "report.txt", b"crack 0.4 mm\n", "report", document=report["guid"])
    return {"crack": crack["guid"], "stain": stain["guid"], "report": report["guid"]}


@pytest.fixture
def served_project(tmp_path, sample):
    folder = tmp_path / "project"
    return folder, make_project(folder, sample)


@pytest.fixture
def client(served_project):
    from fastapi.testclient import TestClient

    from bridgetwin.web.app import create_app

    folder, _ = served_project
    with TestClient(create_app(folder)) as test_client:
        yield test_client


@pytest.fixture
def login(client):
    """login(name): log the test client in as one of the project's users."""

    def log_in(name: str) -> None:
        response = client.post("/api/login", json={"name": name, "password": PASSWORDS[name][1]})
        assert response.status_code == 200, response.text

    return log_in


@pytest.fixture
def passwords() -> dict[str, str]:
    return {name: password for name, (_, password) in PASSWORDS.items()}


@pytest.fixture
def png() -> bytes:
    return PNG


@pytest.fixture
def live_server(served_project):
    """(base URL, project folder, defect GUIDs) of the app run by uvicorn in a thread."""
    from bridgetwin.web.app import serving_in_thread, vendor_missing

    if vendor_missing():
        pytest.skip(f"the viewer's npm packages are not installed ({', '.join(vendor_missing())}); run scripts/bootstrap")
    folder, guids = served_project
    with serving_in_thread(folder) as url:
        yield url, folder, guids


@pytest.fixture(scope="session")
def browser():
    if not CHROMIUM.exists() and shutil.which("chromium") is None:
        pytest.skip("Debian's chromium is not installed; scripts/bootstrap installs it")
    from playwright.sync_api import sync_playwright

    with sync_playwright() as playwright:
        chromium = playwright.chromium.launch(executable_path=str(CHROMIUM if CHROMIUM.exists() else shutil.which("chromium")),
                                              args=CHROMIUM_FLAGS, headless=True)
        yield chromium
        chromium.close()


@pytest.fixture
def page(browser):
    context = browser.new_context(viewport={"width": 1280, "height": 800})
    page = context.new_page()
    errors = []
    page.on("pageerror", lambda error: errors.append(str(error)))
    yield page
    context.close()
    assert errors == [], errors
