"""Mesh takes each instance's template from the segment's ``instances.json``."""

import json
import shutil
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parents[1] / "segment"))

from synthetic import GIRDER, GUARD_LEFT, GUARD_RIGHT, PIER, design_template, make_bridge  # noqa: E402

from bridgetwin.io.templates import write_template  # noqa: E402
from bridgetwin.mesh.workflow import mesh_files  # noqa: E402
from bridgetwin.segment.folder import write_outputs  # noqa: E402
from bridgetwin.segment.objects import segment_cloud  # noqa: E402

LENGTH = 30.0


@pytest.fixture(scope="module")
def segment_folder(tmp_path_factory):
    """A bridge segmented with one guardrail template drawn on the left, expecting two: the
    right guardrail is found by its mirror."""
    import numpy as np

    cloud, axis = make_bridge(np.random.default_rng(3), length=LENGTH, piers=(15.0,))
    templates = [
        design_template("box_girder", "box_girder", GIRDER, (-6.5, -3.0, 6.5, 0.5), 1),
        design_template("guardrail", "guardrail", GUARD_LEFT, (-6.5, -0.8, -4.5, 1.3), 2),
        design_template("pier", "pier", PIER, (-3.0, -11.5, 3.0, -2.0), 1),
    ]
    root = tmp_path_factory.mktemp("bridge")
    for template in templates:
        write_template(template, root / "templates")
    write_outputs(segment_cloud(cloud, templates, axis), root / "seg", {})
    return root


def _guardrail(folder, number):
    records = json.loads((folder / "meshes.json").read_text())
    return next(r for r in records if r["class"] == "guardrail" and r["instance"] == number)


def _area() -> float:
    x, y = GUARD_RIGHT[:, 0], GUARD_RIGHT[:, 1]
    return 0.5 * abs(float(x @ (y[[1, 2, 3, 0]]) - y @ (x[[1, 2, 3, 0]])))


def test_the_mirrored_template_of_instances_json_gives_the_right_guardrail_its_profile(segment_folder):
    seg = segment_folder / "seg"
    made = {(r["class"], r["number"]): r for r in json.loads((seg / "instances.json").read_text())}
    assert made[("guardrail", 2)]["template"] == "guardrail" and made[("guardrail", 2)]["mirrored"]
    out = segment_folder / "meshes"
    mesh_files(seg / "labeled.laz", out, axis=seg / "axis.csv", templates=segment_folder / "templates",
               allow_partial=True)
    right = _guardrail(out, 2)
    assert right["params"]["template"] == {"name": "guardrail", "from": "segment"}
    assert right["params"]["profile"].startswith("template guardrail")
    # the profile is the design section's (0.2 x 1.0 m), not a hull of the points
    assert right["params"]["profile_area"] == pytest.approx(_area(), rel=0.15)


def test_without_instances_json_a_repeated_template_is_placed_at_each_instance(segment_folder, tmp_path):
    """The one guardrail template, drawn on the left and expected twice, is mirrored and
    moved onto the right guardrail's points: its profile is the design section's."""
    seg = tmp_path / "seg"
    shutil.copytree(segment_folder / "seg", seg)
    (seg / "instances.json").unlink()
    out = tmp_path / "meshes"
    mesh_files(seg / "labeled.laz", out, axis=seg / "axis.csv", templates=segment_folder / "templates",
               allow_partial=True)
    right = _guardrail(out, 2)
    assert right["params"]["template"] == {"name": "guardrail", "from": "nearest offset"}
    assert right["params"]["profile"].startswith("template guardrail")
    assert right["params"]["profile_area"] == pytest.approx(_area(), rel=0.15)
    assert _guardrail(out, 1)["params"]["profile"].startswith("template guardrail")
