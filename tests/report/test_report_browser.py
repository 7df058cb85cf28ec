"""The report opened in a real headless Chromium: no console error, every picture loads."""

import shutil
from pathlib import Path

import pytest

CHROMIUM = Path("/usr/bin/chromium")


@pytest.fixture(scope="module")
def browser():
    executable = CHROMIUM if CHROMIUM.exists() else shutil.which("chromium")
    if executable is None:
        pytest.skip("Debian's chromium is not installed; scripts/bootstrap installs it")
    sync_api = pytest.importorskip("playwright.sync_api")
    from bridgetwin.web.app import CHROMIUM_FLAGS

    with sync_api.sync_playwright() as playwright:
        chromium = playwright.chromium.launch(executable_path=str(executable), args=CHROMIUM_FLAGS, headless=True)
        yield chromium
        chromium.close()


def test_the_report_opens_offline_without_console_errors_and_every_image_loads(small_run, browser, tmp_path):
    import json

    _, result = small_run
    figures = json.loads(result.project.report.with_suffix(".json").read_text())["figures"]
    context = browser.new_context(viewport={"width": 1280, "height": 900}, offline=True)
    page = context.new_page()
    messages, requests = [], []
    page.on("console", lambda message: messages.append((message.type, message.text)))
    page.on("pageerror", lambda error: messages.append(("pageerror", str(error))))
    page.on("request", lambda request: requests.append(request.url))
    page.goto(result.project.report.resolve().as_uri())
    page.wait_for_load_state("load")
    images = page.eval_on_selector_all(
        "img", "imgs => imgs.map(i => ({complete: i.complete, width: i.naturalWidth, alt: i.alt}))")
    shot = page.screenshot(path=str(tmp_path / "report.png"), full_page=True)
    context.close()
    assert [m for m in messages if m[0] in ("error", "pageerror")] == []
    assert len(images) == len(figures) >= 6
    assert all(i["complete"] and i["width"] > 100 for i in images), images
    assert [i["alt"] for i in images] == [f["title"] for f in figures]
    assert all(url.startswith(("file:", "data:")) for url in requests), requests
    assert len(shot) > 50_000 and (tmp_path / "report.png").stat().st_size == len(shot)
