"""The report's pieces: the HTML/JSON writer, class colours and legends in the figures,
one name per count, and paths relative to the project."""

import io
import json
from pathlib import Path

import numpy as np
import pytest
import trimesh
from PIL import Image

from bridgetwin.report import Figure, Report, Section, Table, write_report
from bridgetwin.report.build import _chosen_sections, counts, relative, relative_paths
from bridgetwin.report.figures import (
    ClassColours,
    MeshPart,
    View,
    cloud_figure,
    model_figure,
    plan_figure,
    section_figure,
    timing_figure,
    volume_figure,
)

CLASSES = {0: "unlabeled", 1: "deck", 2: "pier", 3: "bearing"}


def pixels(png: bytes) -> np.ndarray:
    return np.asarray(Image.open(io.BytesIO(png)).convert("RGB")).reshape(-1, 3).astype(int)


def shows_colour(png: bytes, rgb, tolerance: int = 2) -> bool:
    """Whether a flat patch of colour ``rgb`` (0-1) is in the picture (a legend patch is)."""
    target = np.round(np.asarray(rgb) * 255).astype(int)
    return int((np.abs(pixels(png) - target).max(axis=1) <= tolerance).sum()) >= 20


@pytest.fixture
def bridge_meshes():
    """A 30 m deck box on a pier box, with a bearing between, in a national grid."""
    origin = np.array([2.6e6, 1.2e6, 400.0])
    deck = trimesh.creation.box([30, 6, 1.5], trimesh.transformations.translation_matrix([15, 0, 8]))
    pier = trimesh.creation.box([1.5, 4, 7], trimesh.transformations.translation_matrix([15, 0, 3.5]))
    bearing = trimesh.creation.box([0.6, 0.6, 0.3], trimesh.transformations.translation_matrix([15, 1.5, 7.1]))
    return [MeshPart(name, mesh.vertices + origin, mesh.faces) for name, mesh in
            (("deck", deck), ("pier", pier), ("bearing", bearing))]


def test_report_html_holds_chapters_tables_and_inline_figures_and_json_holds_the_data(tmp_path, rng):
    xyz = rng.uniform(0, 100, (500, 3)) + [2.6e6, 1.2e6, 400]
    axis = np.column_stack([np.linspace(0, 100, 20), np.full(20, 50), np.full(20, 10)]) + [2.6e6, 1.2e6, 400]
    section = Section("Time and memory", ["Each step of the run."],
                      [Table("Time per step", ["step", "seconds"], [["segment", 1.5], ["mesh", 2.25]])],
                      [Figure("Plan", plan_figure(xyz, axis, xyz.min(axis=0)))], {"seconds": "wall-clock time"})
    report = Report(
        title="Bridge demo",
        facts={"points": 500},
        sections=[section],
        figures=[Figure("Timing", timing_figure([("a", 1.0)]))],
        data={"share_right": 0.995},
    )
    html_path, json_path = write_report(report, tmp_path / "report.html")
    text = html_path.read_text()
    assert "<h2>Time and memory</h2>" in text and "<dt>seconds</dt><dd>wall-clock time</dd>" in text
    assert "<td>segment</td><td class='n'>1.5</td>" in text
    assert text.count("data:image/png;base64,") == 2
    assert "<script" not in text and "http" not in text  # nothing to load from elsewhere
    data = json.loads(json_path.read_text())
    assert data["data"]["share_right"] == 0.995
    assert data["tables"][0]["rows"][1] == ["mesh", 2.25]
    assert data["sections"][0]["tables"] == ["Time per step"] and data["sections"][0]["figures"] == ["Plan"]


def test_every_class_has_its_own_colour_and_unlabeled_points_are_grey():
    colours = ClassColours.from_table({**CLASSES, 4: "abutment", 5: "guardrail"})
    named = [colours.of(n) for n in ("deck", "pier", "bearing", "abutment", "guardrail")]
    assert len(set(named)) == 5
    assert colours.of("unlabeled") == (0.8, 0.8, 0.8)
    assert ClassColours.from_table(CLASSES).of("pier") == colours.of("pier")  # by the class table, stable


def test_the_model_picture_shows_each_class_in_its_legend_colour(bridge_meshes):
    colours = ClassColours.from_table(CLASSES)
    view = View.of_points(np.concatenate([p.vertices for p in bridge_meshes]))
    png = model_figure(bridge_meshes, colours, view)
    for name in ("deck", "pier", "bearing"):
        assert shows_colour(png, colours.of(name)), name
    # the lit faces are shades of their class colour: the deck's blue dominates the picture
    rgb = pixels(png)
    coloured = rgb[rgb.std(axis=1) > 20]
    assert len(coloured) > 5000


def test_the_cloud_section_and_plan_pictures_use_the_same_class_colours_as_the_model(rng):
    colours = ClassColours.from_table(CLASSES)
    xyz = np.column_stack([rng.uniform(0, 30, 6000), rng.uniform(-3, 3, 6000), rng.uniform(0, 9, 6000)]) + [2.6e6, 1.2e6, 400]
    names = np.array(["deck", "pier", "bearing", "unlabeled"], dtype=object)[rng.integers(0, 4, 6000)]
    view = View.of_points(xyz)
    axis = np.array([[0, 0, 8], [30, 0, 8]], float) + [2.6e6, 1.2e6, 400]
    mapping = np.zeros((40, 60, 3), np.uint8)
    mapping[10:20, 5:50] = (160, 160, 160)
    mapping[12:18, 10:40] = (255, 0, 0)
    pictures = {
        "cloud": cloud_figure(xyz, names, colours, view),
        "plan": plan_figure(xyz, axis, xyz.min(axis=0), names=names, colours=colours),
        "section": section_figure(mapping, (-3.0, 3.0, 0.0, 4.0), xyz[:, 1:] - [1.2e6, 400], names, colours),
    }
    for kind, png in pictures.items():
        for name in ("deck", "pier", "bearing"):
            assert shows_colour(png, colours.of(name)), (kind, name)
    # the section's left half explains its two colours: occupied grey and matched red
    assert shows_colour(pictures["section"], (160 / 255,) * 3) and shows_colour(pictures["section"], (1, 0, 0))


def test_volume_and_time_pictures_carry_both_series_of_their_legend():
    volume = volume_figure(["pier 1", "deck 1"], [-0.1, 0.05], [0.02, 0.05])
    assert shows_colour(volume, (0x4A / 255, 0x7A / 255, 0xB5 / 255)) and shows_colour(volume, (0xE0 / 255, 0x8A / 255, 0x2C / 255))
    from bridgetwin.evaluate.timing import StepTimes

    times = StepTimes()
    with times.step("prepare"):
        np.ones(2_000_000).sum()
    times.reuse("segment", 3.0)
    timing = timing_figure(times.steps)
    for colour in ("#4a7ab5", "#b9c7da", "#c9d9c4", "#3f8f3a"):  # ran, reused, peak, added
        assert shows_colour(timing, tuple(int(colour[i:i + 2], 16) / 255 for i in (1, 3, 5))), colour


MATCHING = {
    "operations": 30,
    "classes": ["deck", "pier"],
    "inputs": {"config": {"t1": 0.75, "t2": 0.5, "uncertain": "accept"}},
    "cross_sections": {"start": 0.0, "thickness": 1.0, "count": 10},
    "matches": [
        {"class": "deck", "status": "accepted", "kept": True, "view": "cross", "section": s} for s in range(10)
    ] + [
        {"class": "pier", "status": "uncertain", "kept": True, "view": "cross", "section": 4},
        {"class": "pier", "status": "uncertain", "kept": False, "view": "cross", "section": 6},
    ],
}


def test_each_count_has_one_name_and_the_value_of_its_source():
    evaluation = {"sections": 10, "operations": 20, "success": 19, "failure": 1}
    numbers = counts(MATCHING, evaluation)
    assert numbers["template searches"]["value"] == 30  # what segment calls operations
    assert numbers["class checks"]["value"] == 20  # what the evaluation calls operations
    assert numbers["matches"]["value"] == 12
    assert numbers["matches kept"]["value"] == 11
    assert numbers["matches accepted automatically"]["value"] + numbers["uncertain matches"]["value"] == 12
    assert numbers["right checks"]["value"] + numbers["wrong checks"]["value"] == numbers["class checks"]["value"]
    assert not any("operation" in name for name in numbers)
    assert all(c["meaning"] for c in numbers.values())
    assert "class checks" not in counts(MATCHING, None)


def test_the_sections_shown_cover_every_matched_class():
    chosen = _chosen_sections(MATCHING)
    assert 4 in chosen  # the only section where a pier was kept
    assert len(chosen) >= 2


def test_paths_are_relative_to_the_project_folder(tmp_path):
    base = tmp_path / "project"
    assert relative(base / "out" / "bridge.ifc", base) == "out/bridge.ifc"
    assert relative(tmp_path / "scans" / "scan.laz", base) == "../scans/scan.laz"
    data = relative_paths({"prepare": {"out_path": str(base / "out" / "prepared.laz"), "points": 5, "name": "a/b"}}, base)
    assert data == {"prepare": {"out_path": "out/prepared.laz", "points": 5, "name": "a/b"}}
    assert str(Path(tmp_path)) not in json.dumps(data)


def test_the_report_reads_the_run_result_without_importing_the_pipeline():
    import subprocess
    import sys

    code = "import sys, bridgetwin.report.build; print('bridgetwin.pipeline' in sys.modules)"
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert done.stdout.strip() == "False"
    from bridgetwin.core.run import RunResult
    from bridgetwin.pipeline import RunResult as PipelineRunResult

    assert PipelineRunResult is RunResult
