"""`bridgetwin synth` writes truth, templates and a labelled scan; bad input exits 2."""

import json
import subprocess
import sys

import numpy as np
import trimesh

from bridgetwin.io import read_cloud
from bridgetwin.io.axis import read_axis_csv
from bridgetwin.io.mesh import read_mesh
from bridgetwin.synth.output import read_truth


def _run(*args):
    return subprocess.run(
        [sys.executable, "-c", "from bridgetwin.cli import main; main()", "synth", *args],
        capture_output=True, text=True,
    )


def test_a_bad_preset_name_exits_with_code_2_and_one_line_and_writes_nothing(tmp_path):
    result = _run("suspension", "-o", str(tmp_path / "out"))
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and "suspension" in lines[0] and "demo" in lines[0]
    assert not (tmp_path / "out").exists()


def test_an_unknown_parameter_exits_with_code_2_naming_it(tmp_path):
    result = _run("demo", "-o", str(tmp_path / "out"), "--set", "colour=red")
    assert result.returncode == 2 and "'colour'" in result.stderr
    assert not (tmp_path / "out").exists()


def test_synth_without_scan_writes_closed_truth_meshes_axis_and_templates(tmp_path):
    out = tmp_path / "out"
    result = _run("skewed", "-o", str(out), "--no-scan", "--set", "spans=4")
    assert result.returncode == 0, result.stderr
    truth = read_truth(out)
    assert truth["instances"]["pier"] == 3 and truth["instances"]["bearing"] == 10
    assert truth["params"]["pier_skew_deg"] == 12.0 and truth["crs"] == "EPSG:2056"
    for name in truth["elements"]:
        mesh = read_mesh(out / "truth" / f"{name}.ply")
        assert mesh.name == name
        tm = trimesh.Trimesh(mesh.vertices - mesh.vertices.mean(axis=0), mesh.faces, process=False)
        assert tm.is_watertight and tm.volume > 0, name
    axis = read_axis_csv(out / "truth" / "axis.csv")
    assert axis.length == __import__("pytest").approx(truth["axis_length"], rel=1e-4)
    assert len(list((out / "templates").glob("*.json"))) == 13  # one per class; two guardrails, abutment seat and wall, pier and abutment bearings, pier shaft and top; the pier bearing in elevation
    assert not (out / "scan.laz").exists()


def test_synth_writes_a_labelled_scan_with_every_visible_class(tmp_path):
    out = tmp_path / "out"
    result = _run("demo", "-o", str(out), "--set", "spans=1", "--set", "span_length=30",
                  "--spacing", "0.4", "--seed", "5")
    assert result.returncode == 0, result.stderr
    cloud = read_cloud(out / "scan.laz")
    truth = json.loads((out / "truth" / "truth.json").read_text())
    assert len(cloud) == truth["points"] > 1000
    names = {cloud.classes[int(k)] for k in np.unique(cloud.label)}
    assert {"box_girder", "abutment", "guardrail", "pavement", "ground"} <= names
    girder = [k for k, v in cloud.classes.items() if v == "box_girder"][0]
    assert set(np.unique(cloud.instance[cloud.label == girder])) == {1}


def test_an_unknown_incomplete_class_exits_with_code_2_before_anything_is_written(tmp_path):
    result = _run("demo", "-o", str(tmp_path / "out"), "--incomplete", "0.4",
                  "--incomplete-classes", "pier,bridge")
    assert result.returncode == 2 and "incomplete_classes" in result.stderr and "bridge" in result.stderr
    assert not (tmp_path / "out").exists()
