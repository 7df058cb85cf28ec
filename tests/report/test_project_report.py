"""The report of a whole run on a small synthetic bridge, as a bridge engineer reads it."""

import base64
import html
import io
import json
import re

import numpy as np
from PIL import Image

from bridgetwin.report.figures import ClassColours

#: words of the research paper's tables that no heading may use
JARGON_WORDS = {"table", "paper", "success_rate", "miou", "iou", "t1", "t2", "operations"}


def page(small_run):
    folder, result = small_run
    text = result.project.report.read_text()
    data = json.loads(result.project.report.with_suffix(".json").read_text())
    return folder, result, text, data


def headings(text: str) -> list[str]:
    return [html.unescape(re.sub("<[^>]+>", "", h)) for h in re.findall(r"<h[1-4][^>]*>(.*?)</h[1-4]>", text)]


def table(data: dict, title: str) -> dict:
    return next(t for t in data["tables"] if t["title"] == title)


def test_the_chapters_have_plain_headings_and_no_researchers_jargon(small_run):
    _, _, text, data = page(small_run)
    chapters = [s["title"] for s in data["sections"]]
    assert {"Segmentation quality", "Geometry accuracy", "Time and memory"} <= set(chapters)
    for heading in headings(text):
        assert not set(re.findall(r"[a-z0-9_]+", heading.lower())) & JARGON_WORDS, heading
    visible = html.unescape(re.sub("<[^>]+>", " ", re.sub(r"<style>.*?</style>", "", text, flags=re.S)))
    assert "success_rate" not in visible and "miou" not in visible


def test_volume_errors_per_element_are_on_the_page(small_run):
    _, _, text, data = page(small_run)
    with_truth = [m for m in data["data"]["meshes"] if m["true_volume"] is not None]
    assert with_truth
    rows = {row[0]: row for row in table(data, "Volume per element")["rows"]}
    for mesh in with_truth:
        row = rows[f"{mesh['class'].replace('_', ' ')} {mesh['instance']}"]
        expected = "" if mesh["volume_error"] is None else round(100 * mesh["volume_error"], 1)
        assert row[3] == expected
    assert "<h3>Volume per element</h3>" in text
    assert any(f["title"] == "Volume error per element" for f in data["figures"])


def test_every_step_reports_its_own_memory_and_the_page_says_how_it_was_measured(small_run):
    _, result, text, data = page(small_run)
    steps = {name: data["data"]["times"][name] for name in ("prepare", "segment", "mesh", "build")}
    for step in steps.values():
        assert step["method"] in ("peak counter", "sampled")
        assert step["peak_rss_mib"] >= step["start_rss_mib"] > 0
        assert step["added_mib"] == max(step["peak_rss_mib"] - step["start_rss_mib"], 0)
    assert len({round(s["peak_rss_mib"], 3) for s in steps.values()}) > 1  # not the process's peak so far
    rows = {row[0]: row for row in table(data, "Time and memory per step")["rows"]}
    for name, step in steps.items():
        assert rows[name][3] == round(step["peak_rss_mib"]) and rows[name][4] == round(step["added_mib"])
    assert "resident memory" in text and "reset when the step began" in text


def test_each_count_has_one_definition_and_matches_its_source(small_run):
    _, result, text, data = page(small_run)
    matching = json.loads((result.project.segmented / "matching.json").read_text())
    numbers = data["data"]["counts"]
    assert numbers["template searches"]["value"] == matching["operations"]
    assert numbers["matches"]["value"] == len(matching["matches"])
    assert numbers["class checks"]["value"] == data["data"]["segmentation"]["operations"]
    assert numbers["matches kept"]["value"] == sum(m["kept"] for m in matching["matches"])
    counted = {row[0]: row[1] for row in table(data, "How things are counted")["rows"]}
    assert counted == {name: c["value"] for name, c in numbers.items()}
    assert f"{matching['operations']} template searches" in text


def test_no_path_of_the_build_machine_is_in_the_report(small_run):
    folder, _, text, data = page(small_run)
    raw = json.dumps(data)
    for prefix in {str(folder), str(folder.resolve())}:
        assert prefix not in text and prefix not in raw
    assert data["facts"]["IFC model"] == "out/bridge.ifc"
    assert data["facts"]["input cloud"] == "synth/scan.laz"
    assert data["data"]["summaries"]["prepare"]["out_path"] == "out/prepared.laz"


def test_the_model_and_cloud_pictures_show_every_meshed_class_in_its_legend_colour(small_run):
    _, result, text, data = page(small_run)
    from bridgetwin.io import read_cloud

    colours = ClassColours.from_table(read_cloud(result.project.labeled).classes)
    images = re.findall(r"data:image/png;base64,([A-Za-z0-9+/=]+)", text)
    assert len(images) == len(data["figures"])
    titles = [f["title"] for f in data["figures"]]
    meshed = {m["class"] for m in data["data"]["meshes"] if m["error"] is None}
    for title in ("The model, from its element meshes", "The labeled point cloud"):
        rgb = np.asarray(Image.open(io.BytesIO(base64.b64decode(images[titles.index(title)]))).convert("RGB")).reshape(-1, 3)
        for name in meshed:
            target = np.round(np.asarray(colours.of(name)) * 255)
            assert (np.abs(rgb - target).max(axis=1) <= 2).sum() >= 20, (title, name)
    assert sum(t.startswith("Cross-section at station") for t in titles) >= 2
