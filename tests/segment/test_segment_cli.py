"""The segment, review, template and evaluate commands, and their bad-input errors."""

import contextlib
import io
import json
import shutil
import sys
from dataclasses import dataclass

import numpy as np
import pytest

from bridgetwin.cli import main
from bridgetwin.io import read_cloud, write_cloud
from bridgetwin.io.axis import write_axis_csv
from bridgetwin.io.templates import write_template


@dataclass
class Done:
    returncode: int
    stdout: str
    stderr: str


def run(*args, stdin=""):
    """Run the command line in this process (as `bridgetwin ARGS`), capturing its output."""
    out, err = io.StringIO(), io.StringIO()
    argv, old_stdin = sys.argv, sys.stdin
    sys.argv, sys.stdin = ["bridgetwin", *map(str, args)], io.StringIO(stdin)
    code = 0
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            main()
    except SystemExit as exit_:
        code = exit_.code if isinstance(exit_.code, int) else 1
    finally:
        sys.argv, sys.stdin = argv, old_stdin
    return Done(code, out.getvalue(), err.getvalue())


@pytest.fixture(scope="module")
def inputs(tmp_path_factory, straight_bridge, templates):
    folder = tmp_path_factory.mktemp("inputs")
    cloud, axis = straight_bridge
    write_cloud(cloud, folder / "scan.laz")
    write_axis_csv(axis, folder / "axis.csv")
    for template in templates:
        write_template(template, folder / "templates")
    return folder


@pytest.fixture(scope="module")
def segmented(inputs, tmp_path_factory):
    out = tmp_path_factory.mktemp("out") / "seg"
    done = run("segment", inputs / "scan.laz", "--templates", inputs / "templates", "-o", out,
               "--axis", inputs / "axis.csv", "--t1", "0.9")
    assert done.returncode == 0, done.stderr
    return out


def test_segment_writes_labels_images_review_and_matching_table(segmented, straight_bridge):
    cloud, _ = straight_bridge
    labeled = read_cloud(segmented / "labeled.laz")
    assert len(labeled) == len(cloud) and labeled.instance is not None
    assert {"box_girder", "pier", "guardrail"} <= set(labeled.classes.values())
    assert (segmented / "sections" / "cross_0030_mapping.png").is_file()
    review = json.loads((segmented / "review.json").read_text())
    assert review["items"] and all((segmented / i["thumbnail"]).is_file() for i in review["items"])
    matching = json.loads((segmented / "matching.json").read_text())
    assert matching["operations"] > 0 and matching["matches"]


def test_evaluate_segmentation_reports_table_one_and_iou_as_json(segmented, inputs):
    done = run("evaluate", "segmentation", segmented / "labeled.laz", "--truth", inputs / "scan.laz", "--json")
    assert done.returncode == 0, done.stderr
    report = json.loads(done.stdout)
    assert 0.9 < report["success_rate"] <= 1.0 and 0.0 < report["miou"] <= 1.0
    assert report["iou"]["box_girder"] > 0.9
    assert report["instances"]["pier"] == [2, 2]


def test_an_interrupted_review_keeps_its_decisions(segmented, tmp_path):
    out = tmp_path / "seg"
    shutil.copytree(segmented, out)
    items = json.loads((out / "review.json").read_text())["items"]
    done = run("review", out, stdin="r\nq\n")
    assert done.returncode == 0, done.stderr
    after = json.loads((out / "review.json").read_text())["items"]
    assert after[0]["decision"] == "reject" and all(i["decision"] is None for i in after[1:])
    assert len(after) == len(items)
    matching = json.loads((out / "matching.json").read_text())
    first = next(m for m in matching["matches"] if m["key"] == after[0]["key"])
    assert first["kept"] is False  # re-labeled with the decision


def test_template_derive_makes_templates_that_segment_the_bridge_again(segmented, inputs, tmp_path):
    done = run("template", "derive", inputs / "scan.laz", "--station", "20.0", "-o", tmp_path / "derived",
               "--axis", inputs / "axis.csv")
    assert done.returncode == 0, done.stderr
    names = sorted(p.stem for p in (tmp_path / "derived").glob("*.json"))
    assert {"box_girder_s20.0", "pier_s20.0"} <= set(names)
    assert "guardrail_s20.0_1" in names and "guardrail_s20.0_2" in names
    out = tmp_path / "again"
    done = run("segment", inputs / "scan.laz", "--templates", tmp_path / "derived", "-o", out, "--axis", inputs / "axis.csv")
    assert done.returncode == 0, done.stderr
    report = json.loads(run("evaluate", "segmentation", out / "labeled.laz", "--truth", inputs / "scan.laz", "--json").stdout)
    assert report["iou"]["box_girder"] > 0.8 and report["iou"]["pier"] > 0.8


def test_template_cut_takes_a_rectangle_and_a_mask_image(segmented, tmp_path):
    import cv2

    section = segmented / "sections" / "cross_0030.png"
    image = cv2.imread(str(section), cv2.IMREAD_GRAYSCALE)
    mask = np.zeros_like(image)
    mask[10:20, 100:120] = 255
    cv2.imwrite(str(tmp_path / "mask.png"), mask)
    done = run("template", "cut", section, "--rect", "95,5,30,20", "--class", "kerb", "--mask", tmp_path / "mask.png",
               "-o", tmp_path / "cut")
    assert done.returncode == 0, done.stderr
    meta = json.loads((tmp_path / "cut" / "kerb.json").read_text())
    assert meta["class"] == "kerb" and meta["anchor"] is not None
    assert cv2.imread(str(tmp_path / "cut" / "kerb.mask.png"), 0).shape == (20, 30)


def test_template_cut_from_an_elevation_keeps_its_view_and_slab_offset(tmp_path):
    import cv2

    sections = tmp_path / "sections"
    sections.mkdir()
    image = np.zeros((40, 300), np.uint8)
    image[5:15] = 255  # a girder web
    image[18:30, 100:140] = 255  # a pier head
    image[15:18, 115:123] = 255  # a bearing's side face between them
    cv2.imwrite(str(sections / "longitudinal_0000.png"), image)
    index = [{"file": "longitudinal_0000.png", "view": "longitudinal", "section": 0, "pixel_size": 0.1,
              "t0": 40.0, "h0": -1.0, "station": -3.05, "thickness": 2.0}]
    (sections / "index.json").write_text(json.dumps(index))
    mask = np.zeros_like(image)
    mask[15:18, 115:123] = 255
    cv2.imwrite(str(tmp_path / "mask.png"), mask)
    done = run("template", "cut", sections / "longitudinal_0000.png", "--rect", "100,2,40,30", "--class", "bearing",
               "--mask", tmp_path / "mask.png", "-o", tmp_path / "cut")
    assert done.returncode == 0, done.stderr
    meta = json.loads((tmp_path / "cut" / "bearing.json").read_text())
    assert meta["view"] == "longitudinal" and meta["offset"] == -3.05
    assert meta["anchor"] == [50.0, pytest.approx(-1.2)]  # station and height of the window's corner


def _bad(done, word):
    lines = done.stderr.strip().splitlines()
    assert done.returncode == 2 and len(lines) == 1 and word in lines[0], done.stderr


def test_bad_inputs_give_one_line_exit_2_and_write_nothing(inputs, tmp_path):
    scan, templates = inputs / "scan.laz", inputs / "templates"
    (tmp_path / "empty").mkdir()
    _bad(run("segment", scan, "--templates", tmp_path / "empty", "-o", tmp_path / "o1"), "no templates")

    big = tmp_path / "big"
    shutil.copytree(templates, big)
    meta = json.loads((big / "pier.json").read_text())
    import cv2

    cv2.imwrite(str(big / "huge.png"), np.full((3000, 40), 255, np.uint8))
    cv2.imwrite(str(big / "huge.mask.png"), np.full((3000, 40), 255, np.uint8))
    (big / "huge.json").write_text(json.dumps({**meta, "mask": "huge.mask.png", "anchor": None}))
    _bad(run("segment", scan, "--templates", big, "-o", tmp_path / "o2", "--axis", inputs / "axis.csv"), "larger than every")

    lonely = tmp_path / "lonely"
    lonely.mkdir()
    shutil.copy(templates / "pier.json", lonely / "pier.json")
    _bad(run("segment", scan, "--templates", lonely, "-o", tmp_path / "o3"), "not found")

    orphan = tmp_path / "orphan"
    shutil.copytree(templates, orphan)
    (orphan / "pier.json").unlink()
    _bad(run("segment", scan, "--templates", orphan, "-o", tmp_path / "o8"), "without its JSON sidecar")

    broken = tmp_path / "broken"
    shutil.copytree(templates, broken)
    (broken / "pier.json").write_text("{ not json")
    _bad(run("segment", scan, "--templates", broken, "-o", tmp_path / "o4"), "broken JSON")

    blank = tmp_path / "blank"
    shutil.copytree(templates, blank)
    cv2.imwrite(str(blank / "pier.mask.png"), np.zeros((95, 60), np.uint8))
    _bad(run("segment", scan, "--templates", blank, "-o", tmp_path / "o5"), "mask is empty")

    rng = np.random.default_rng(0)
    from bridgetwin.core.types import PointCloud

    flat = PointCloud(np.column_stack([rng.uniform(0, 80, 5000), rng.uniform(0, 30, 5000), rng.normal(0, 0.02, 5000)]))
    write_cloud(flat, tmp_path / "flat.laz")
    _bad(run("segment", tmp_path / "flat.laz", "--templates", templates, "-o", tmp_path / "o6"), "no deck")

    (tmp_path / "far.csv").write_text("x,y,z\n9000,9000,0\n9100,9000,0\n")
    _bad(run("segment", scan, "--templates", templates, "-o", tmp_path / "o7", "--axis", tmp_path / "far.csv"),
         "does not overlap")
    for k in range(1, 9):
        assert not (tmp_path / f"o{k}").exists()


def _labeled_copy(cloud, path, keep=None, classes=None, shift=(0.0, 0.0, 0.0)):
    """``cloud`` written to ``path`` with labels only where ``keep`` (else all), another
    class table, or moved by ``shift`` metres."""
    from dataclasses import replace

    label = cloud.label.copy()
    if keep is not None:
        label[~keep] = 0
    write_cloud(replace(cloud, xyz=cloud.xyz + shift, label=label, classes=classes or cloud.classes), path)
    return path


def test_derive_takes_several_stations_names_each_template_uniquely_and_never_overwrites(inputs, tmp_path):
    out = tmp_path / "derived"
    done = run("template", "derive", inputs / "scan.laz", "--station", "20.0", "--station", "30.0",
               "-o", out, "--axis", inputs / "axis.csv")
    assert done.returncode == 0, done.stderr
    names = sorted(p.stem for p in out.glob("*.json"))
    assert "pier_s20.0" in names and "box_girder_s20.0" in names and "box_girder_s30.0" in names
    assert not any(name.startswith(("ground", "vegetation")) for name in names)
    before = {p.name: p.stat().st_mtime_ns for p in out.iterdir()}
    _bad(run("template", "derive", inputs / "scan.laz", "--station", "20.0", "-o", out, "--axis", inputs / "axis.csv"),
         "exists")
    assert {p.name: p.stat().st_mtime_ns for p in out.iterdir()} == before


def test_derive_refuses_stations_and_files_it_cannot_use(inputs, straight_bridge, tmp_path):
    import numpy as np

    cloud, alignment = straight_bridge
    from bridgetwin.axis.frame import axis_frame

    s = axis_frame(alignment).to_sth(cloud.xyz)[:, 0]
    axis = inputs / "axis.csv"
    one_section = _labeled_copy(cloud, tmp_path / "one.laz", keep=np.abs(s - 20.0) < 1.0)
    _bad(run("template", "derive", one_section, "--station", "30.0", "-o", tmp_path / "t1", "--axis", axis),
         "no labeled point at station 30")
    pier_id = next(k for k, v in cloud.classes.items() if v == "pier")
    only_ground = _labeled_copy(cloud, tmp_path / "ground.laz", keep=cloud.label == pier_id,
                                classes={**cloud.classes, pier_id: "ground"})
    _bad(run("template", "derive", only_ground, "--station", "20.0", "-o", tmp_path / "t2", "--axis", axis),
         "no part of the bridge")
    far = _labeled_copy(cloud, tmp_path / "far.laz", shift=(10_000.0, 0.0, 0.0))
    _bad(run("template", "derive", far, "--station", "20.0", "-o", tmp_path / "t3", "--axis", axis), "do not overlap")
    hostile = _labeled_copy(cloud, tmp_path / "hostile.laz", classes={k: "../../evil" for k in cloud.classes})
    _bad(run("template", "derive", hostile, "--station", "20.0", "-o", tmp_path / "t4", "--axis", axis),
         "cannot be used as a file name")
    assert not list(tmp_path.parent.glob("evil*")) and not any((tmp_path / f"t{k}").exists() for k in range(1, 5))
    for skew in ("100,0", "nan,0", "5"):
        _bad(run("template", "derive", inputs / "scan.laz", "--station", "20.0", "-o", tmp_path / "t5", "--axis", axis,
                 "--skew", skew), "skew_deg")
    assert not (tmp_path / "t5").exists()


def test_segment_refuses_a_template_class_the_ontology_lacks_and_sizes_it_cannot_hold(inputs, tmp_path):
    templates = tmp_path / "templates"
    shutil.copytree(inputs / "templates", templates)
    meta = json.loads((templates / "pier.json").read_text())
    (templates / "pier.json").write_text(json.dumps({**meta, "class": "kerb"}))
    scan, axis = inputs / "scan.laz", inputs / "axis.csv"
    _bad(run("segment", scan, "--templates", templates, "-o", tmp_path / "o1", "--axis", axis), "does not know")
    good = inputs / "templates"
    _bad(run("segment", scan, "--templates", good, "-o", tmp_path / "o2", "--axis", axis, "--pixel-size", "1e-4"),
         "max_template_pixels")
    _bad(run("segment", scan, "--templates", good, "-o", tmp_path / "o3", "--axis", axis, "--thickness", "1e-6"),
         "GiB")
    _bad(run("segment", scan, "--templates", good, "-o", tmp_path / "o4", "--t1", "nan"), "t1")
    assert not any((tmp_path / f"o{k}").exists() for k in range(1, 5))


def test_template_cut_refuses_a_name_that_leaves_the_folder(segmented, tmp_path):
    section = segmented / "sections" / "cross_0030.png"
    (tmp_path / "cut").mkdir()
    for name in ("../../x", "/tmp/x", "a/b"):
        _bad(run("template", "cut", section, "--rect", "95,5,30,20", "--class", "pier", "--name", name,
                 "-o", tmp_path / "cut"), "cannot be used as a file name")
    assert not list(tmp_path.rglob("x.png")) and not list(tmp_path.parent.glob("x.*"))


def test_templates_derived_with_one_axis_are_found_with_another(inputs, tmp_path):
    """A design axis 4 m above the estimated one and 1.5 m aside: the derived
    templates' anchors are re-expressed in its frame, so they are looked for where the
    elements are."""
    from bridgetwin.io.axis import read_axis_csv

    derived = tmp_path / "derived"
    done = run("template", "derive", inputs / "scan.laz", "--station", "20.0", "-o", derived, "--axis", inputs / "axis.csv")
    assert done.returncode == 0, done.stderr
    axis = read_axis_csv(inputs / "axis.csv")
    from dataclasses import replace

    write_axis_csv(replace(axis, points=axis.points + [0.0, 1.5, 4.0]), tmp_path / "design.csv")
    out = tmp_path / "seg"
    done = run("segment", inputs / "scan.laz", "--templates", derived, "-o", out, "--axis", tmp_path / "design.csv")
    assert done.returncode == 0, done.stderr
    report = json.loads(run("evaluate", "segmentation", out / "labeled.laz", "--truth", inputs / "scan.laz", "--json").stdout)
    assert report["iou"]["box_girder"] > 0.8 and report["iou"]["pier"] > 0.8
