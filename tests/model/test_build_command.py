"""`bridgetwin build LABELED MESHES -o bridge.ifc`: the last stage alone, from files."""

from __future__ import annotations

import json
import sys

import numpy as np
import pytest

from bridgetwin.io.mesh import write_mesh


@pytest.fixture(scope="module")
def inputs(meshes, tmp_path_factory):
    """(folder, labeled cloud path, mesh folder) with the small bridge's meshes as PLY."""
    folder = tmp_path_factory.mktemp("build")
    mesh_dir = folder / "meshes"
    for mesh in meshes:
        write_mesh(mesh, mesh_dir / f"{mesh.name}.ply")
    records = [
        {"class": m.class_name, "instance": m.instance, "status": "ok", "method": "partition", "watertight": True,
         "file": f"{m.name}.ply", "mean_deviation": 0.012}
        for m in meshes
    ]
    (mesh_dir / "meshes.json").write_text(json.dumps(records), encoding="utf-8")
    cloud = folder / "labeled.xyz"
    cloud.write_text("2600123.4 1200456.7 451.2\n", encoding="utf-8")
    return folder, cloud, mesh_dir


class _Result:
    def __init__(self, returncode: int, stderr: str, stdout: str = ""):
        self.returncode = returncode
        self.stderr = stderr
        self.stdout = stdout


@pytest.fixture
def run(monkeypatch, capsys):
    """Run the console entry point in-process; returns (exit code, stderr)."""
    from bridgetwin.cli import main

    def invoke(*args, cwd):
        monkeypatch.chdir(cwd)
        monkeypatch.setattr(sys, "argv", ["bridgetwin", *map(str, args)])
        capsys.readouterr()
        try:
            main()
            code = 0
        except SystemExit as stop:
            code = stop.code
        captured = capsys.readouterr()
        return _Result(code, captured.err, captured.out)

    return invoke


def test_build_writes_a_model_with_every_mesh_and_its_provenance(inputs, run):
    import ifcopenshell
    import ifcopenshell.util.element as element_util

    folder, cloud, mesh_dir = inputs
    result = run("build", cloud, mesh_dir, "-o", folder / "bridge.ifc", "--epsg", "2056", cwd=folder)
    assert result.returncode == 0, result.stderr
    model = ifcopenshell.open(str(folder / "bridge.ifc"))
    elements = model.by_type("IfcElement")
    assert len(elements) == len(list(mesh_dir.glob("*.ply")))
    provenance = element_util.get_psets(elements[0])["BridgeTwin_Provenance"]
    assert provenance["Method"] == "partition"
    assert provenance["MeanDeviation"] == pytest.approx(0.012)
    assert provenance["Source"] == "labeled.xyz"


@pytest.mark.parametrize(
    ("extra", "expected"),
    [
        (["--epsg", "99999"], "EPSG:99999 does not exist"),
        (["--epsg", "4326"], "not a projected CRS"),
    ],
)
def test_a_bad_epsg_code_is_one_line_and_exit_code_2(inputs, run, extra, expected):
    folder, cloud, mesh_dir = inputs
    target = folder / "bad.ifc"
    result = run("build", cloud, mesh_dir, "-o", target, *extra, cwd=folder)
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and expected in lines[0]
    assert not target.exists()


def test_a_broken_ontology_is_one_line_and_exit_code_2(inputs, run, tmp_path):
    from bridgetwin.model.ontology import default_ontology_path

    folder, cloud, mesh_dir = inputs
    broken = tmp_path / "broken.ttl"
    text = default_ontology_path().read_text(encoding="utf-8")
    broken.write_text(text.replace('"IfcBearing"', '"IfcBearingDevice"'), encoding="utf-8")
    target = folder / "broken.ifc"
    result = run("build", cloud, mesh_dir, "-o", target, "--epsg", "2056", "--ontology", broken, cwd=folder)
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1
    assert "bt:Bearing bt:ifcClass \"IfcBearingDevice\"" in lines[0]
    assert not target.exists()


def test_build_keeps_every_mesh_closed_as_the_mesh_stage_wrote_it(inputs, run):
    import ifcopenshell

    folder, cloud, mesh_dir = inputs
    target = folder / "closed.ifc"
    result = run("build", cloud, mesh_dir, "-o", target, "--epsg", "EPSG:2056", cwd=folder)
    assert result.returncode == 0, result.stderr
    model = ifcopenshell.open(str(target))
    assert all(item.Closed for item in model.by_type("IfcTriangulatedFaceSet"))


def test_a_cloud_without_a_crs_builds_in_its_local_frame_and_says_so_in_one_line(inputs, run):
    import ifcopenshell

    folder, cloud, mesh_dir = inputs
    target = folder / "local.ifc"
    result = run("build", cloud, mesh_dir, "-o", target, cwd=folder)
    assert result.returncode == 0, result.stderr
    model = ifcopenshell.open(str(target))
    assert not model.by_type("IfcMapConversion") and not model.by_type("IfcProjectedCRS")
    said = [line for line in (result.stdout + result.stderr).splitlines() if "no CRS" in line]
    assert len(said) == 1 and "local frame" in said[0] and "IfcMapConversion" in said[0]
    # the coordinates stay those of the scan's frame
    points = np.concatenate([np.asarray(p.CoordList) for p in model.by_type("IfcCartesianPointList3D")])
    assert points[:, 0].max() > 2_600_000


def test_the_build_options_set_language_author_and_organisation(inputs, run):
    import ifcopenshell

    folder, cloud, mesh_dir = inputs
    target = folder / "fr.ifc"
    result = run("build", cloud, mesh_dir, "-o", target, "--epsg", "2056", "--language", "fr",
                 "--author", "Jeanne Dupont", "--organisation", "Bureau Dupont", cwd=folder)
    assert result.returncode == 0, result.stderr
    model = ifcopenshell.open(str(target))
    assert {p.Name for p in model.by_type("IfcColumn")} == {"Pile 1", "Pile 2"}
    header = model.header.file_name
    assert (tuple(header.author), tuple(header.organization), header.authorization) == (
        ("Jeanne Dupont",), ("Bureau Dupont",), "Jeanne Dupont")


def test_an_unknown_language_is_one_line_and_exit_code_2(inputs, run):
    folder, cloud, mesh_dir = inputs
    target = folder / "xx.ifc"
    result = run("build", cloud, mesh_dir, "-o", target, "--epsg", "2056", "--language", "rm", cwd=folder)
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and "'rm'" in lines[0] and "en, de, fr, it" in lines[0]
    assert not target.exists()


def test_an_axis_that_ends_before_an_element_is_one_line_naming_it(inputs, run):
    from bridgetwin.io.axis import write_axis_csv
    from model_samples import bridge_axis

    folder, cloud, mesh_dir = inputs
    short = folder / "short.csv"
    write_axis_csv(bridge_axis(start=-5.0, end=5.0), short)  # ends 35 m before pier 2
    target = folder / "short.ifc"
    result = run("build", cloud, mesh_dir, "-o", target, "--epsg", "2056", "--axis", short, cwd=folder)
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, lines
    assert "beyond the axis" in lines[0] and "element " in lines[0]
    assert not target.exists()


def test_the_axis_beside_the_labeled_cloud_becomes_the_alignment(inputs, run, tmp_path):
    import shutil

    import ifcopenshell

    from bridgetwin.io.axis import write_axis_csv
    from model_samples import bridge_axis

    folder, cloud, mesh_dir = inputs
    segment = tmp_path / "segment"
    segment.mkdir()
    shutil.copy(cloud, segment / cloud.name)
    write_axis_csv(bridge_axis(), segment / "axis.csv")
    target = tmp_path / "aligned.ifc"
    result = run("build", segment / cloud.name, mesh_dir, "-o", target, "--epsg", "2056", cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    model = ifcopenshell.open(str(target))
    assert len(model.by_type("IfcAlignment")) == 1
    assert {e.ObjectPlacement.is_a() for e in model.by_type("IfcElement")} == {"IfcLinearPlacement"}
    # the cloud's link is relative to the model's folder
    assert {ref.Location for ref in model.by_type("IfcDocumentReference")} == {f"segment/{cloud.name}"}


def test_the_project_file_s_model_section_is_checked_before_any_data_is_read(tmp_path):
    from bridgetwin.core.errors import ProjectError
    from bridgetwin.pipeline import load_project

    (tmp_path / "scan.laz").write_bytes(b"")
    (tmp_path / "templates").mkdir()
    project = tmp_path / "project.toml"
    base = '[project]\ncloud = "scan.laz"\ntemplates = "templates"\n'
    project.write_text(base + '[model]\nlanguage = "it"\nauthor = "Lucia Rossi"\norganisation = "Studio Rossi"\n',
                       encoding="utf-8")
    loaded = load_project(project)
    assert (loaded.model.language, loaded.model.author, loaded.model.organisation) == ("it", "Lucia Rossi", "Studio Rossi")
    project.write_text(base + '[model]\nlanguage = "xx"\n', encoding="utf-8")
    with pytest.raises(ProjectError, match=r"\[model\] language: 'xx'"):
        load_project(project)
