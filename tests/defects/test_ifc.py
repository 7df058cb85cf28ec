"""Defects written into the IFC model: features of the right class on their element,
discs of their radius on the surface, severity colours, GUID properties, document
references; applying again updates in place; the result validates."""

from __future__ import annotations

import subprocess
from pathlib import Path

import ifcopenshell
import ifcopenshell.util.element
import numpy as np
import pytest

from bridgetwin.defects import DefectInput
from bridgetwin.defects.files import element_meshes
from bridgetwin.defects.ifc import DEFECT_PSET

PNG = b"\x89PNG\r\n\x1a\n" + bytes(64)
#: buildingSMART's rules, offline: shared/ lies beside the repository (CI's copy), or in the
#: workspace; the rules' mirror is fetched once into a .mirror folder beside either
_BESIDE = Path(__file__).resolve().parents[3]
VALIDATE = next((base / "shared" / "tools" / "ifc-validate" for base in (_BESIDE, Path("/work"))
                 if (base / "shared" / "tools" / "ifc-validate").exists()), _BESIDE / "shared" / "tools" / "ifc-validate")
#: the folder holding the fetched rules (a machine with a .mirror folder may lack them)
MIRRORS = next((base / ".mirror" for base in (_BESIDE, Path("/work"))
                if (base / ".mirror" / "buildingSMART+ifc-gherkin-rules" / "repo").is_dir()), None)


@pytest.fixture(scope="module")
def applied(small_bridge, tmp_path_factory):
    """(project folder, first output, second output after an edit, defects) on SQLite."""
    from bridgetwin.defects import DefectProject

    folder = tmp_path_factory.mktemp("applied")
    with DefectProject(folder / "project", who="anna", create=True) as project:
        project.init(small_bridge.ifc)
        pier = small_bridge.guids["pier"]
        crack = project.add(DefectInput(element=pier, type="crack", position=small_bridge.on_pier(0.0), radius=0.3,
                                        grade=2, crack_width=0.2))
        spall = project.add(DefectInput(element=pier, type="spalling", position=small_bridge.on_pier(2.0, dz=-2),
                                        radius=0.4, grade=5))
        stain = project.add(DefectInput(element=small_bridge.guids["abutment"], type="rust_stain",
                                        position=(small_bridge.pier_centre[0] - 7.5, small_bridge.pier_centre[1],
                                                  small_bridge.pier_centre[2] + 3), radius=0.5, severity="medium"))
        project.attach_bytes(crack["guid"], "crack.png", PNG, "photo")
        first = project.apply(small_bridge.ifc, folder / "out" / "bridge-inspected.ifc")
        project.edit(crack["guid"], 1, {"grade": 4})
        second_path = folder / "out" / "bridge-inspected-2.ifc"
        second = project.apply(folder / "out" / "bridge-inspected.ifc", second_path)
    return folder, first, second, second_path, {"crack": crack, "spall": spall, "stain": stain}


def _features(path):
    model = ifcopenshell.open(str(path))
    return model, {ifcopenshell.util.element.get_psets(f)[DEFECT_PSET]["DefectGUID"]: f
                   for f in model.by_type("IfcFeatureElement")}


def test_each_defect_is_a_feature_of_its_class_on_its_element(applied, small_bridge):
    folder, first, _, _, defects = applied
    assert (first.created, first.updated, first.documents) == (3, 0, 1)
    model, features = _features(folder / "out" / "bridge-inspected.ifc")
    crack, spall = features[defects["crack"]["guid"]], features[defects["spall"]["guid"]]
    assert crack.is_a("IfcSurfaceFeature") and crack.PredefinedType == "DEFECT"
    assert crack.AdheresToElement[0].RelatingElement.GlobalId == small_bridge.guids["pier"]
    assert spall.is_a("IfcVoidingFeature")
    assert spall.VoidsElements[0].RelatingBuildingElement.GlobalId == small_bridge.guids["pier"]


def test_a_defect_disc_lies_on_the_surface_with_its_radius(applied, small_bridge):
    folder, *_, defects = applied
    model, features = _features(folder / "out" / "bridge-inspected.ifc")
    feature = features[defects["crack"]["guid"]]
    [(vertices, _)] = element_meshes(model, [feature.GlobalId]).values()
    centre = np.array(defects["crack"]["position"])
    distances = np.linalg.norm(vertices - centre, axis=1)
    assert distances.max() == pytest.approx(0.3, abs=0.01)  # rim and a thin lid
    normal = np.array(defects["crack"]["normal"])
    assert np.abs((vertices - centre) @ normal).max() < 0.006


def test_severity_colours_and_documents(applied):
    folder, *_, defects = applied
    model, features = _features(folder / "out" / "bridge-inspected.ifc")

    def colour(feature):
        item = feature.Representation.Representations[0].Items[0]
        shading = item.StyledByItem[0].Styles[0].Styles[0]
        return shading.SurfaceColour.Red, shading.SurfaceColour.Green

    red, green = colour(features[defects["crack"]["guid"]])
    assert green > red  # low = green
    red, green = colour(features[defects["spall"]["guid"]])
    assert red > 0.8 and green < 0.2  # high = red
    [reference] = [r.RelatingDocument for r in features[defects["crack"]["guid"]].HasAssociations
                   if r.is_a("IfcRelAssociatesDocument")]
    location = Path(reference.Location)
    assert not location.is_absolute()
    assert (folder / "out" / location).read_bytes() == PNG


def test_applying_again_updates_in_place_and_never_duplicates(applied):
    folder, first, second, second_path, defects = applied
    assert (second.created, second.updated, second.removed) == (0, 3, 0)
    one, features_one = _features(folder / "out" / "bridge-inspected.ifc")
    two, features_two = _features(second_path)
    for kind in ("IfcFeatureElement", "IfcRelAdheresToElement", "IfcRelVoidsElement", "IfcDocumentReference",
                 "IfcPropertySet", "IfcSurfaceStyle", "IfcShapeRepresentation"):
        assert len(two.by_type(kind)) == len(one.by_type(kind)), kind
    crack = ifcopenshell.util.element.get_psets(features_two[defects["crack"]["guid"]])[DEFECT_PSET]
    assert (crack["ConditionGrade"], crack["Severity"], crack["RecordVersion"]) == (4, "high", 2)
    assert features_two[defects["crack"]["guid"]].GlobalId == features_one[defects["crack"]["guid"]].GlobalId


@pytest.mark.skipif(not VALIDATE.exists() or MIRRORS is None,
                    reason="the offline IFC validator or its fetched rules are not on this machine")
def test_the_inspected_model_validates(applied):
    import os

    *_, second_path, _ = applied
    run = subprocess.run([str(VALIDATE), str(second_path)], capture_output=True, text=True,
                         env={**os.environ, "IFCVAL_MIRRORS": str(MIRRORS)})
    assert run.returncode == 0, run.stdout[-2000:]


def test_a_defect_whose_type_now_loses_material_becomes_a_void_with_the_same_globalid(small_bridge, tmp_path):
    from bridgetwin.defects import DefectProject

    with DefectProject(tmp_path / "project", who="anna", create=True) as project:
        project.init(small_bridge.ifc)
        defect = project.add(DefectInput(element=small_bridge.guids["pier"], type="delamination",
                                         position=small_bridge.on_pier(1.0), radius=0.3, grade=3))
        first = tmp_path / "one.ifc"
        project.apply(small_bridge.ifc, first)
        project.edit(defect["guid"], 1, {"type": "spalling"})
        second = tmp_path / "two.ifc"
        result = project.apply(first, second)
    assert (result.created, result.updated) == (1, 0)  # a new entity of the other class ...
    one, features_one = _features(first)
    two, features_two = _features(second)
    assert features_one[defect["guid"]].is_a("IfcSurfaceFeature")
    assert features_two[defect["guid"]].is_a("IfcVoidingFeature")
    assert features_two[defect["guid"]].GlobalId == features_one[defect["guid"]].GlobalId  # ... under the same GlobalId
    assert len(two.by_type("IfcFeatureElement")) == 1 and len(two.by_type("IfcRelAdheresToElement")) == 0
