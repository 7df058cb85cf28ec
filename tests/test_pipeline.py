"""The whole pipeline on a small synthetic bridge, and project files that must be refused."""

import json
import subprocess
import sys
from pathlib import Path

import ifcopenshell
import pytest

from bridgetwin.core.errors import BridgetwinError, ProjectError
from bridgetwin.pipeline import load_project, run_project, write_project_file
from bridgetwin.synth.output import write_synth
from bridgetwin.synth.run import synthesize


def project_values(express_rules=False, **mesh):
    return {
        "project": {
            "name": "small bridge",
            "cloud": "synth/scan.laz",
            "templates": "synth/templates",
            "truth": "synth/truth",
            "epsg": 2056,
            "output": "out",
        },
        "prepare": {"spacing": 0.05},
        "mesh": {"method": "auto", **mesh},
        "report": {"express_rules": express_rules},
    }


@pytest.fixture(scope="module")
def small_bridge(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("small")
    made = synthesize("demo", ["spans=2", "span_length=20"], {"spacing": 0.05}, seed=3)
    write_synth(made.bridge, folder / "synth", made.cloud, made.templates)
    return folder


@pytest.fixture(scope="module")
def first_run(small_bridge):
    project = load_project(write_project_file(small_bridge / "project.toml", project_values(express_rules=True)))
    return run_project(project)


def test_a_run_writes_a_valid_ifc_bridge_and_a_report(first_run):
    project = first_run.project
    assert first_run.ran == ["prepare", "segment", "mesh", "build"]
    model = ifcopenshell.open(str(project.ifc))
    assert model.schema_identifier == "IFC4X3_ADD2"
    parts = {part.PredefinedType for part in model.by_type("IfcBridgePart")}
    assert parts == {"SUBSTRUCTURE", "SUPERSTRUCTURE", "DECK"}
    assert model.by_type("IfcColumn") and model.by_type("IfcElementAssembly")
    report = json.loads(project.report.with_suffix(".json").read_text())
    assert report["data"]["validation"]["schema_errors"] == 0
    assert report["data"]["validation"]["ids_failed"] == []
    assert report["data"]["validation"]["express_rules"]
    assert report["data"]["segmentation"]["iou"]["box_girder"] > 0.6
    assert all(row["watertight"] for row in report["data"]["meshes"] if row["error"] is None)
    assert "data:image/png;base64," in project.report.read_text()


def test_a_second_run_reuses_every_stage_and_a_changed_option_reruns_from_its_stage(first_run, small_bridge):
    project = load_project(write_project_file(small_bridge / "project.toml", project_values()))
    again = run_project(project)
    assert again.ran == [] and again.reused == ["prepare", "segment", "mesh", "build"]
    changed = load_project(write_project_file(small_bridge / "project.toml", project_values(**{"simplify.simplify_tolerance": 0.0})))
    third = run_project(changed)
    assert third.reused == ["prepare", "segment"] and third.ran == ["mesh", "build"]


@pytest.mark.parametrize(
    "section, key, value, message",
    [
        ("prepare", "spacin", 0.05, r"\[prepare\]: unknown option 'spacin'"),
        ("segment", "match.t1", "high", r"\[segment\].match.t1: expected a number"),
        ("segment", "match.t11", 0.8, r"\[segment\].match: unknown option 't11'; did you mean t1"),
        ("segment", "matc.t1", 0.8, r"\[segment\]: unknown group 'matc'"),
        ("mesh", "partition.cells", "2,0,1", r"\[mesh\] mesh: partition.cells must be"),
        ("project", "cloud", "missing.laz", r"cloud = 'missing.laz'.*not found"),
        ("project", "epsg", 999999, r"999999"),
        ("mesh", "method", "magic", r"magic"),
    ],
)
def test_a_bad_project_file_is_refused_before_any_work(small_bridge, tmp_path, section, key, value, message):
    values = project_values()
    values["project"] = {**values["project"], "cloud": str(small_bridge / "synth/scan.laz"),
                         "templates": str(small_bridge / "synth/templates"), "truth": None,
                         "output": str(tmp_path / "out")}
    values.setdefault(section, {})[key] = value
    path = write_project_file(tmp_path / "project.toml", values)
    with pytest.raises(BridgetwinError, match=message):
        load_project(path, allow_outside=True)
    assert not (tmp_path / "out").exists()


def test_an_ontology_with_an_unknown_ifc_class_is_refused_by_the_cli_in_one_line(small_bridge, tmp_path):
    ontology = Path(__file__).resolve().parents[1] / "src/bridgetwin/data/ontology/bridge.ttl"
    broken = tmp_path / "broken.ttl"
    broken.write_text(ontology.read_text().replace('"IfcColumn"', '"IfcColumnn"', 1))
    values = project_values()
    values["project"].update(cloud=str(small_bridge / "synth/scan.laz"), templates=str(small_bridge / "synth/templates"),
                             truth=None, ontology=str(broken), output=str(tmp_path / "out"))
    path = write_project_file(tmp_path / "project.toml", values)
    result = subprocess.run([sys.executable, "-c", "from bridgetwin.cli import main; main()", "run", str(path),
                             "--allow-outside"], capture_output=True, text=True)
    assert result.returncode == 2
    assert len(result.stderr.strip().splitlines()) == 1 and "IfcColumnn" in result.stderr
    assert not (tmp_path / "out").exists()


def test_an_unknown_section_is_a_project_error(tmp_path):
    path = tmp_path / "project.toml"
    path.write_text("[projekt]\nname = 'x'\n")
    with pytest.raises(ProjectError, match=r"unknown section \[projekt\]"):
        load_project(path)
