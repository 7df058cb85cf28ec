"""Inputs written by an attacker or by accident: names that point outside their folder,
NaN and absurd sizes, results that come out empty. Each ends in one line, a non-zero exit
and nothing written outside the output folder."""

import contextlib
import io
import json
import sys

import numpy as np
import pytest
import trimesh

from bridgetwin.cli import main
from bridgetwin.core.errors import ProjectError
from bridgetwin.core.types import PointCloud
from bridgetwin.io import write_cloud
from bridgetwin.io.mesh import write_mesh
from bridgetwin.core.types import ElementMesh
from bridgetwin.pipeline import load_project, write_project_file


def run(*args):
    """(exit code, stderr) of `bridgetwin ARGS` run in this process."""
    err = io.StringIO()
    argv, sys.argv = sys.argv, ["bridgetwin", *map(str, args)]
    code = 0
    try:
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
            main()
    except SystemExit as stop:
        code = stop.code
    finally:
        sys.argv = argv
    return code, err.getvalue()


def one_line(code, err, word, exit_code=2):
    """The exit code, and one error line (after any progress lines) that says ``word``."""
    errors = [line for line in err.strip().splitlines() if line.startswith("bridgetwin:")]
    assert code == exit_code and len(errors) == 1 and word in errors[0] and "Traceback" not in err, err


def box_cloud(rng, classes, centre=(2_600_000.0, 1_200_000.0, 450.0)):
    points = trimesh.sample.sample_surface(trimesh.creation.box((3.0, 1.0, 2.0)), 4000, seed=1)[0]
    label = np.full(len(points), 2, np.uint8)
    return PointCloud(points + centre, label=label, instance=np.ones(len(points), np.int32), classes=classes)


@pytest.mark.parametrize("hostile", ["../../evil", "/tmp/evil_abs", "sub/evil"])
def test_a_class_name_that_points_outside_never_becomes_a_mesh_file(tmp_path, rng, hostile):
    work = tmp_path / "work"
    work.mkdir()
    write_cloud(box_cloud(rng, {2: hostile}), work / "labeled.laz")
    code, err = run("mesh", work / "labeled.laz", "-o", work / "meshes", "--method", "partition")
    one_line(code, err, "cannot be used as a file name")
    assert not list(tmp_path.rglob("*evil*")) and not list((tmp_path.parent).glob("evil*"))


def test_a_mesh_index_that_points_outside_is_refused_and_an_unlisted_mesh_is_not_built(tmp_path):
    meshes = tmp_path / "meshes"
    meshes.mkdir()
    box = trimesh.creation.box((2.0, 2.0, 2.0))
    mesh = ElementMesh(np.asarray(box.vertices) + [2_600_000.0, 1_200_000.0, 450.0], np.asarray(box.faces), "pier", 1)
    write_mesh(mesh, meshes / "pier_1.ply")
    write_mesh(ElementMesh(mesh.vertices + 10, mesh.faces, "pier", 2), meshes / "pier_2.ply")  # stale
    cloud = tmp_path / "labeled.xyz"
    cloud.write_text("2600000 1200000 450\n")
    record = {"class": "pier", "instance": 1, "status": "ok", "file": "../pier_1.ply"}
    (meshes / "meshes.json").write_text(json.dumps([record]))
    code, err = run("build", cloud, meshes, "-o", tmp_path / "bridge.ifc", "--epsg", "2056")
    one_line(code, err, "not a plain file name")
    assert not (tmp_path / "bridge.ifc").exists()

    (meshes / "meshes.json").write_text(json.dumps([{**record, "file": "pier_1.ply"}]))
    code, err = run("build", cloud, meshes, "-o", tmp_path / "bridge.ifc", "--epsg", "2056")
    assert code == 0, err
    import ifcopenshell

    assert len(ifcopenshell.open(str(tmp_path / "bridge.ifc")).by_type("IfcColumn")) == 1


@pytest.mark.parametrize("shape", [[], [1, 2], {"class": "pier"}, [{"class": 5, "instance": 1, "status": "ok", "file": "a.ply"}]])
def test_a_mesh_index_of_another_shape_is_one_clear_error(tmp_path, shape):
    meshes = tmp_path / "meshes"
    meshes.mkdir()
    (meshes / "meshes.json").write_text(json.dumps(shape))
    cloud = tmp_path / "labeled.xyz"
    cloud.write_text("2600000 1200000 450\n")
    one_line(*run("build", cloud, meshes, "-o", tmp_path / "bridge.ifc", "--epsg", "2056"), "meshes.json")


@pytest.mark.parametrize(
    "options, word",
    [(["--overlap", "nan"], "overlap"), (["--overlap", "-1"], "overlap"),
     (["--cells", "100000,100,100"], "partition cells"), (["--cells", "0,1,1"], "cells")],
)
def test_mesh_options_that_cannot_work_are_refused_before_the_cloud_is_read(tmp_path, options, word):
    code, err = run("mesh", tmp_path / "not-read.laz", "-o", tmp_path / "m", *options)
    one_line(code, err, word)
    assert not (tmp_path / "m").exists()


def test_every_instance_failing_is_an_error_not_an_empty_success(tmp_path):
    three = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0]]) + [2_600_000.0, 1_200_000.0, 450.0]
    cloud = PointCloud(three, label=np.full(3, 2, np.uint8), instance=np.ones(3, np.int32))
    write_cloud(cloud, tmp_path / "labeled.laz")
    one_line(*run("mesh", tmp_path / "labeled.laz", "-o", tmp_path / "m"), "every one of 1 instances failed")


@pytest.mark.parametrize(
    "xyz",
    [np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0]]),  # three points: no neighbours to test
     np.zeros((500, 3)) + 5.0],  # identical points: one voxel, one point
    ids=["three-points", "identical-points"],
)
def test_prepare_that_would_keep_no_point_fails_and_writes_nothing(tmp_path, xyz):
    write_cloud(PointCloud(xyz), tmp_path / "in.laz")
    one_line(*run("prepare", tmp_path / "in.laz", "-o", tmp_path / "out.laz"), "removed all")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["in.laz"]


@pytest.mark.parametrize("spacing", ["1e-6", "1e300", "nan", "0"])
def test_prepare_refuses_an_absurd_spacing(tmp_path, spacing):
    write_cloud(PointCloud(np.random.default_rng(0).uniform(0, 10, (100, 3))), tmp_path / "in.laz")
    one_line(*run("prepare", tmp_path / "in.laz", "-o", tmp_path / "out.laz", "--spacing", spacing), "spacing")
    assert not (tmp_path / "out.laz").exists()


def _project(folder, **paths):
    values = {"project": {"name": "x", "cloud": "scan.laz", "templates": "templates", "output": "out", **paths}}
    return write_project_file(folder / "project.toml", values)


@pytest.mark.parametrize("key, value", [("output", "../../elsewhere"), ("output", "/tmp/bridgetwin-elsewhere"),
                                        ("templates", "../templates"), ("ontology", "/etc/passwd")])
def test_project_paths_must_stay_inside_the_project_folder(tmp_path, key, value):
    folder = tmp_path / "project"
    (folder / "templates").mkdir(parents=True)
    (tmp_path / "templates").mkdir()
    (folder / "scan.laz").write_bytes(b"")
    with pytest.raises(ProjectError, match=f"{key} = .*outside the project folder.*--allow-outside"):
        load_project(_project(folder, **{key: value}))


def test_the_cloud_may_lie_anywhere_and_an_explicit_option_lets_the_output_out(tmp_path):
    folder = tmp_path / "project"
    (folder / "templates").mkdir(parents=True)
    (tmp_path / "scans").mkdir()
    (tmp_path / "scans" / "scan.laz").write_bytes(b"")
    project = load_project(_project(folder, cloud="../scans/scan.laz"))
    assert project.cloud == (tmp_path / "scans" / "scan.laz").resolve()
    assert project.output == (folder / "out").resolve()
    outside = load_project(_project(folder, cloud="../scans/scan.laz", output="../results"), allow_outside=True)
    assert outside.output == (tmp_path / "results").resolve()


@pytest.mark.parametrize("key, value", [("overlap", float("nan")), ("overlap", -1.0), ("cells", [100000, 100, 100])])
def test_mesh_options_of_a_project_are_checked_before_any_data_is_read(tmp_path, key, value):
    (tmp_path / "templates").mkdir()
    (tmp_path / "scan.laz").write_bytes(b"")
    path = _project(tmp_path)
    text = path.read_text() + f"\n[mesh]\n{key} = {json.dumps(value) if key == 'cells' else repr(value)}\n"
    path.write_text(text)
    with pytest.raises(ProjectError, match=rf"\[mesh\].*{key}"):
        load_project(path)
    assert not (tmp_path / "out").exists()


def test_an_output_folder_that_would_overwrite_the_inputs_is_refused(tmp_path):
    (tmp_path / "templates").mkdir()
    (tmp_path / "scan.laz").write_bytes(b"")
    with pytest.raises(ProjectError, match="would write over the templates"):
        load_project(_project(tmp_path, output="templates"))
    (tmp_path / "out" / "segment").mkdir(parents=True)
    (tmp_path / "out" / "segment" / "scan.laz").write_bytes(b"")
    with pytest.raises(ProjectError, match="would write over the cloud"):
        load_project(_project(tmp_path, cloud="out/segment/scan.laz"))
    assert load_project(_project(tmp_path, output=".")).output == tmp_path.resolve()


def _las_with_offset(path, offset, scale=0.01):
    import laspy

    header = laspy.LasHeader(point_format=3, version="1.4")
    header.offsets, header.scales = [offset, 0.0, 0.0], [scale, 0.01, 0.01]
    las = laspy.LasData(header)
    las.X, las.Y, las.Z = (np.arange(100, dtype=np.int32) * k for k in (1, 2, 3))
    las.write(path)


@pytest.mark.parametrize("kind", ["xyz", "las-offset"])
def test_a_coordinate_that_is_no_place_on_earth_is_refused_and_nothing_is_written(tmp_path, kind):
    if kind == "xyz":
        source = tmp_path / "in.xyz"
        source.write_text("".join(f"{i} {i % 7} 1\n" for i in range(50)) + "1e300 2 3\n")
    else:  # a corrupt header offset puts every point 1e300 m away
        source = tmp_path / "in.las"
        _las_with_offset(source, 1e300)
    code, err = run("prepare", source, "-o", tmp_path / "out.laz", "--spacing", "0.1")
    one_line(code, err, "from the CRS's origin")
    assert "RuntimeWarning" not in err and not (tmp_path / "out.laz").exists()


@pytest.mark.parametrize(
    "xyz",
    [np.array([[2_600_000.0, 1_200_000.0, 450.0]]),  # one point
     np.full((200, 3), 5.0),  # all points identical
     np.array([[0.0, 0.0, 0.0], [1e7, 1e7, 1.0]])],  # a stray point 14,000 km away
    ids=["one-point", "identical-points", "far-outlier"],
)
def test_an_axis_cannot_be_estimated_from_a_cloud_without_extent_or_with_a_far_outlier(tmp_path, xyz):
    write_cloud(PointCloud(xyz), tmp_path / "in.xyz")  # LAS cannot span 14,000 km at 1 mm
    (tmp_path / "templates").mkdir()
    write_template_box(tmp_path / "templates")
    code, err = run("segment", tmp_path / "in.xyz", "--templates", tmp_path / "templates", "-o", tmp_path / "out")
    one_line(code, err, "axis:")
    assert not (tmp_path / "out").exists()


def write_template_box(folder):
    from bridgetwin.core.types import Template
    from bridgetwin.io.templates import write_template

    mask = np.zeros((10, 10), bool)
    mask[2:8, 2:8] = True
    write_template(Template(mask.astype(np.uint8) * 255, mask, "pier", 0.1, name="pier"), folder)


@pytest.mark.parametrize("row", ["1e300,0,450", "nan,0,450"])
def test_an_axis_file_with_absurd_coordinates_is_one_line_for_every_stage(tmp_path, row):
    axis = tmp_path / "axis.csv"
    axis.write_text(f"x,y,z\n0,0,450\n{row}\n")
    write_cloud(PointCloud(np.random.default_rng(0).uniform(0, 10, (100, 3))), tmp_path / "in.laz")
    (tmp_path / "templates").mkdir()
    write_template_box(tmp_path / "templates")
    code, err = run("segment", tmp_path / "in.laz", "--templates", tmp_path / "templates", "-o", tmp_path / "out",
                    "--axis", axis)
    one_line(code, err, "axis.csv")
    assert not (tmp_path / "out").exists()


def test_an_axis_thousands_of_kilometres_long_is_refused_before_its_frame_is_built(tmp_path):
    from bridgetwin.core.errors import AxisError
    from bridgetwin.io.axis import read_axis_csv

    axis = tmp_path / "axis.csv"
    axis.write_text("x,y,z\n2600000,1200000,450\n2600000,900000000,450\n")  # 899,000 km
    with pytest.raises(AxisError, match="axis.csv: the axis is 898,800 km long"):
        read_axis_csv(axis)


@pytest.fixture
def section_image(tmp_path):
    import cv2

    image = np.zeros((40, 50), np.uint8)
    image[10:20, 10:20] = 255
    cv2.imwrite(str(tmp_path / "cross.png"), image)
    cv2.imwrite(str(tmp_path / "mask.png"), image)
    return tmp_path / "cross.png"


@pytest.mark.parametrize(
    "options, word",
    [(["--pixel-size", "nan"], "pixel_size"), (["--pixel-size", "0"], "pixel_size"),
     (["--expected-count", "0"], "expected_count"), (["--expected-count", "1000000000"], "expected_count")],
)
def test_template_cut_never_writes_a_template_that_segment_would_refuse(tmp_path, section_image, options, word):
    code, err = run("template", "cut", section_image, "--rect", "5,5,20,20", "--class", "pier",
                    "--mask", tmp_path / "mask.png", "-o", tmp_path / "templates", *options)
    one_line(code, err, word)
    assert not (tmp_path / "templates").exists()


def test_template_cut_into_a_file_or_from_a_missing_image_is_one_line(tmp_path, section_image):
    (tmp_path / "file").write_text("not a folder")
    cut = ("--rect", "5,5,20,20", "--class", "pier", "--mask", tmp_path / "mask.png")
    one_line(*run("template", "cut", section_image, *cut, "-o", tmp_path / "file"), "not a templates folder")
    code, err = run("template", "cut", tmp_path / "missing.png", *cut, "-o", tmp_path / "templates")
    one_line(code, err, "missing.png: image not found")
    assert len(err.strip().splitlines()) == 1  # no warning of the image library before it


def _one_mesh_folder(tmp_path):
    meshes = tmp_path / "meshes"
    meshes.mkdir()
    box = trimesh.creation.box((2.0, 2.0, 2.0))
    mesh = ElementMesh(np.asarray(box.vertices) + [2_600_000.0, 1_200_000.0, 450.0], np.asarray(box.faces), "pier", 1)
    write_mesh(mesh, meshes / "pier_1.ply")
    record = {"class": "pier", "instance": 1, "status": "ok", "file": "pier_1.ply"}
    (meshes / "meshes.json").write_text(json.dumps([record]))
    cloud = tmp_path / "labeled.xyz"
    cloud.write_text("2600000 1200000 450\n")
    return cloud, meshes, mesh


@pytest.mark.parametrize(
    "damage, word",
    [("comment bridgetwin junk", "does not name"), ("comment bridgetwin class=pier", "does not name"),
     ("comment bridgetwin class=pier instance=one", "does not name"), ("nan", "NaN"), ("1e300", "NaN"),
     ("face", "a face refers to a vertex")],
)
def test_a_damaged_mesh_file_is_one_line_naming_it(tmp_path, damage, word):
    cloud, meshes, mesh = _one_mesh_folder(tmp_path)
    ply = meshes / "pier_1.ply"
    if damage.startswith("comment"):
        ply.write_bytes(ply.read_bytes().replace(b"comment bridgetwin class=pier instance=1", damage.encode()))
    elif damage == "face":
        faces = mesh.faces.copy()
        faces[0, 0] = 1000
        write_mesh(ElementMesh(mesh.vertices, faces, "pier", 1), ply)
    else:
        vertices = mesh.vertices.copy()
        vertices[0, 0] = float(damage)
        write_mesh(ElementMesh(vertices, mesh.faces, "pier", 1), ply)
    code, err = run("build", cloud, meshes, "-o", tmp_path / "bridge.ifc", "--epsg", "2056")
    one_line(code, err, word)
    assert "pier_1.ply" in err and not (tmp_path / "bridge.ifc").exists()


@pytest.mark.parametrize(
    "options, word",
    [(["--seed", "-1"], "seed"), (["--pixel-size", "1e-6"], "pixel_size"), (["--spacing", "50"], "spacing")],
)
def test_synth_refuses_values_that_would_fail_or_make_an_empty_scan(tmp_path, options, word):
    one_line(*run("synth", "demo", "-o", tmp_path / "out", *options), word)
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("command", [("export", "ifc4"), ("analyse",)])
def test_a_corrupt_ifc_file_is_one_line(tmp_path, command):
    (tmp_path / "bridge.ifc").write_text("ISO-10303-21;\nnot an IFC file\n")
    extra = ("-o", tmp_path / "ifc4.ifc") if command[0] == "export" else ()
    one_line(*run(*command, tmp_path / "bridge.ifc", *extra), "not a readable IFC file")
    assert not (tmp_path / "ifc4.ifc").exists()


def test_a_name_the_file_system_refuses_is_one_line(tmp_path):
    write_cloud(PointCloud(np.random.default_rng(0).uniform(0, 10, (100, 3))), tmp_path / "in.laz")
    code, err = run("prepare", tmp_path / "in.laz", "-o", tmp_path / ("a" * 300 + ".laz"))
    one_line(code, err, "File name too long")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["in.laz"]


def test_a_las_header_with_a_scale_of_zero_is_refused_as_corrupt(tmp_path):
    _las_with_offset(tmp_path / "in.las", 0.0, scale=0.0)  # every x would read as the offset
    code, err = run("prepare", tmp_path / "in.las", "-o", tmp_path / "out.laz", "--spacing", "0.1")
    one_line(code, err, "scale of 0")
    assert not (tmp_path / "out.laz").exists()
