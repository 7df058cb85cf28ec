"""What infrastructure tools expect of the model: an IfcAlignment with the elements placed
along it, type objects, KUBA classification, bearing semantics, property sets on the
bridge and its parts, the header, names in the chosen language, a model without CRS;
and the model validates and streams in web-ifc."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from bridgetwin.core.errors import OntologyError, ParameterError
from bridgetwin.model import ModelSettings, build_model, load_ontology, write_ifc
from bridgetwin.model.alignment import ARC_PIECE, AlignmentCoverageError, quiet_kernel
from bridgetwin.model.ontology import default_ontology_path

from model_samples import EAST, bridge_axis, bridge_meshes

REPOSITORY = Path(__file__).resolve().parents[2]
WEB_IFC = REPOSITORY / "src" / "bridgetwin" / "web" / "vendor" / "node_modules" / "web-ifc"
STREAM_SCRIPT = REPOSITORY / "bench" / "webifc_stream.cjs"
#: buildingSMART's rules, offline (as in tests/defects/test_ifc.py)
_BESIDE = REPOSITORY.parent
VALIDATE = next((base / "shared" / "tools" / "ifc-validate" for base in (_BESIDE, Path("/work"))
                 if (base / "shared" / "tools" / "ifc-validate").exists()), _BESIDE / "shared" / "tools" / "ifc-validate")
#: the folder holding the fetched rules (a machine with a .mirror folder may lack them)
MIRRORS = next((base / ".mirror" for base in (_BESIDE, Path("/work"))
                if (base / ".mirror" / "buildingSMART+ifc-gherkin-rules" / "repo").is_dir()), None)


def _psets(entity):
    import ifcopenshell.util.element

    return ifcopenshell.util.element.get_psets(entity)


# --- alignment and linear placement --------------------------------------------------------


def test_the_axis_becomes_an_alignment_with_horizontal_and_vertical_layouts(built):
    import ifcopenshell.api.alignment as alignment_api

    model, _ = built
    (alignment,) = model.by_type("IfcAlignment")
    horizontal = alignment_api.get_horizontal_layout(alignment)
    vertical = alignment_api.get_vertical_layout(alignment)
    segments = [s.DesignParameters for s in alignment_api.get_layout_segments(horizontal)]
    assert segments[-1].SegmentLength == 0.0  # the closing zero-length segment
    arcs = [s for s in segments if s.SegmentLength > 0]
    assert {s.PredefinedType for s in arcs} == {"CIRCULARARC"}
    assert all(s.StartRadiusOfCurvature == pytest.approx(800.0, rel=0.05) for s in arcs)
    assert all(s.SegmentLength <= ARC_PIECE + 1e-9 for s in arcs)  # web-ifc draws short arcs true
    gradients = [s.DesignParameters for s in alignment_api.get_layout_segments(vertical)]
    assert gradients[0].StartGradient == pytest.approx(0.02, abs=1e-3)
    assert alignment_api.get_curve(alignment).is_a("IfcGradientCurve")
    (referent,) = model.by_type("IfcReferent")
    assert _psets(referent)["Pset_Stationing"]["Station"] == 0.0
    fit = _psets(alignment)["BridgeTwin_AlignmentFit"]
    assert fit["PlanDeviation"] <= fit["Tolerance"]


def test_the_bridge_elements_are_placed_along_the_alignment_at_their_station(built, meshes):
    model, _ = built
    by_tag = {e.Tag: e for e in model.by_type("IfcElement")}
    for mesh in meshes:
        placement = by_tag[mesh.name].ObjectPlacement
        assert placement.is_a("IfcLinearPlacement"), mesh.name
        assert placement.CartesianPosition is not None
    # the axis starts 20 m before pier 1 and pier 2 stands 40 m further on
    stations = {tag: by_tag[tag].ObjectPlacement.RelativePlacement.Location.DistanceAlong.wrappedValue
                for tag in ("pier_1", "pier_2")}
    assert stations["pier_1"] == pytest.approx(20.0, abs=0.5)
    assert stations["pier_2"] - stations["pier_1"] == pytest.approx(40.0, abs=0.5)


def test_the_fallback_position_is_where_the_linear_placement_lies(built):
    import ifcopenshell.util.placement

    model, _ = built
    for element in model.by_type("IfcElement"):
        placement = element.ObjectPlacement
        with quiet_kernel():
            computed = ifcopenshell.util.placement.get_local_placement(placement)
        fallback = ifcopenshell.util.placement.get_axis2placement(placement.CartesianPosition)
        assert np.allclose(computed, fallback, atol=1e-6), element.Tag


def test_an_axis_that_stops_with_the_deck_is_carried_on_to_cover_the_abutments(meshes):
    import ifcopenshell.api.alignment as alignment_api

    # the axis starts at pier 1 (x = 0); the abutment reaches back to x = -14
    model = build_model(meshes, load_ontology(), ModelSettings(project_name="kurz"), axis=bridge_axis(start=0.0))
    (alignment,) = model.by_type("IfcAlignment")
    segments = [s.DesignParameters for s in alignment_api.get_layout_segments(alignment_api.get_horizontal_layout(alignment))]
    assert segments[0].PredefinedType == "LINE" and 14.0 <= segments[0].SegmentLength <= 15.5
    (referent,) = model.by_type("IfcReferent")
    assert _psets(referent)["Pset_Stationing"]["Station"] == -segments[0].SegmentLength
    distances = [e.ObjectPlacement.RelativePlacement.Location.DistanceAlong.wrappedValue
                 for e in model.by_type("IfcElement")]
    assert min(distances) >= 0.0


def test_an_element_far_beyond_the_axis_is_one_error_naming_it(meshes):
    short = bridge_axis(start=-5.0, end=5.0)  # pier 2 and its bearing stand 35 m past its end
    with pytest.raises(AlignmentCoverageError, match=r"element (bearing_2|pier_2) lies at station .* more than 30 m beyond"):
        build_model(meshes, load_ontology(), ModelSettings(project_name="kurz"), axis=short)


# --- types, bearings, classification ------------------------------------------------------


def test_every_class_has_one_type_object_that_types_all_its_elements(built, meshes):
    import ifcopenshell.util.element

    model, _ = built
    ontology = load_ontology()
    classes = {m.class_name for m in meshes}
    types = {}
    for element in model.by_type("IfcElement"):
        element_type = ifcopenshell.util.element.get_type(element)
        spec = ontology.element(_psets(element)["BridgeTwin_Provenance"]["ElementClass"])
        assert element_type.is_a(f"{spec.ifc_class}Type"), element.Tag
        types.setdefault(spec.key, set()).add(element_type.id())
    assert set(types) == classes and all(len(ids) == 1 for ids in types.values())
    assert len(model.by_type("IfcTypeObject")) == len(classes)
    declared = {e for rel in model.by_type("IfcRelDeclares") for e in rel.RelatedDefinitions}
    assert set(model.by_type("IfcTypeObject")) <= declared


def test_bearings_are_elastomeric_with_the_ontology_s_pset_bearingcommon(built):
    import ifcopenshell.util.element

    model, _ = built
    bearings = model.by_type("IfcBearing")
    assert len(bearings) == 2
    (bearing_type,) = {ifcopenshell.util.element.get_type(b) for b in bearings}
    assert bearing_type.is_a("IfcBearingType") and bearing_type.PredefinedType == "ELASTOMERIC"
    assert {ifcopenshell.util.element.get_predefined_type(b) for b in bearings} == {"ELASTOMERIC"}
    common = _psets(bearing_type)["Pset_BearingCommon"]
    assert common["DisplacementAccommodated"] == [True, True, False]
    assert common["RotationAccommodated"] == [True, True, True]
    assert _psets(bearings[0])["Pset_BearingCommon"] == common  # inherited from the type


def test_every_element_has_its_kuba_reference_with_names_in_every_language(built):
    import ifcopenshell.util.classification

    model, _ = built
    (system,) = model.by_type("IfcClassification")
    assert system.Name == "KUBA"
    for element in model.by_type("IfcElement"):
        (reference,) = ifcopenshell.util.classification.get_references(element)
        assert ifcopenshell.util.classification.get_classification(reference) == system
    (pier_reference,) = ifcopenshell.util.classification.get_references(model.by_type("IfcColumn")[0])
    assert pier_reference.Name == "Pier"
    assert pier_reference.Identification is None  # the default ontology records no KUBA code
    for text in ("de: Pfeiler", "fr: Pile", "it: Pila", "en: Pier"):
        assert text in pier_reference.Description


def _ontology_with(tmp_path, extra: str) -> Path:
    path = tmp_path / "bridge.ttl"
    path.write_text(default_ontology_path().read_text(encoding="utf-8") + "\n" + extra, encoding="utf-8")
    return path


def test_a_kuba_code_of_the_catalogue_becomes_the_reference_s_identification(tmp_path):
    import ifcopenshell.util.classification

    path = _ontology_with(tmp_path, """
bt:Pier bt:kubaCode "P-1" .
bt:kubaPier a bt:KubaCatalogueEntry ; bt:code "P-1" ; rdfs:label "Pfeiler"@de , "Pile"@fr , "Pila"@it .
""")
    meshes = [m for m in bridge_meshes() if m.class_name == "pier"]
    model = build_model(meshes, load_ontology(path), ModelSettings(project_name="codes"))
    (reference,) = ifcopenshell.util.classification.get_references(model.by_type("IfcColumn")[0])
    assert reference.Identification == "P-1"


def test_a_kuba_code_the_catalogue_lacks_is_one_clear_error(tmp_path):
    path = _ontology_with(tmp_path, 'bt:Pier bt:kubaCode "999" .\n')
    with pytest.raises(OntologyError, match=r"bt:Pier bt:kubaCode \"999\".*has no code 999"):
        load_ontology(path)


# --- the bridge and its parts, header, documents -------------------------------------------


def test_the_bridge_and_its_parts_carry_their_extent_and_quantities(built, meshes):
    model, _ = built
    (bridge,) = model.by_type("IfcBridge")
    extent = _psets(bridge)["BridgeTwin_Extent"]
    assert extent["ElementCount"] == len(meshes)
    # along the (nearly straight) axis: from the abutment's back to the girder's end
    low = min(m.vertices[:, 0].min() for m in meshes)
    high = max(m.vertices[:, 0].max() for m in meshes)
    assert extent["Length"] == pytest.approx(high - low, abs=0.5)
    assert extent["StationStart"] == pytest.approx(low - (EAST - 20.0), abs=0.5)  # the axis starts 20 m before pier 1
    volumes = sum(abs(m.to_trimesh().volume) for m in meshes)
    assert extent["Volume"] == pytest.approx(volumes, rel=1e-6)
    parts = model.by_type("IfcBridgePart")
    assert sum(_psets(p)["BridgeTwin_Extent"]["ElementCount"] for p in parts) == len(meshes)
    for part in parts:
        quantities = _psets(part)["Qto_FacilityPartBaseQuantities"]
        assert quantities["Length"] > 0 and quantities["Height"] > 0


def test_the_header_names_the_author_and_organisation_never_nobody(built):
    _, path = built
    header = path.read_text(encoding="utf-8").split("ENDSEC;")[0]
    assert "Nobody" not in header
    assert "Anna Muster" in header and "Ingenieurb" in header


def test_document_locations_are_relative_to_the_model_s_folder(meshes, tmp_path):
    settings = ModelSettings(
        project_name="links", point_cloud=str(tmp_path / "segment" / "labeled.laz"),
        report=str(tmp_path / "out" / "report.html"), document_base=str(tmp_path / "out"),
    )
    model = build_model(meshes, load_ontology(), settings)
    locations = {ref.Location for ref in model.by_type("IfcDocumentReference")}
    assert locations == {"../segment/labeled.laz", "report.html"}


# --- languages, local frame ----------------------------------------------------------------


@pytest.mark.parametrize(("language", "pier", "part"), [("de", "Pfeiler 1", "Unterbau"), ("fr", "Pile 1", "Infrastructure"),
                                                        ("it", "Pila 1", "Sottostruttura")])
def test_names_are_written_in_the_language_of_the_project(language, pier, part):
    import ifcopenshell.util.element

    meshes = [m for m in bridge_meshes() if m.name == "pier_1"]
    model = build_model(meshes, load_ontology(), ModelSettings(project_name="n", language=language))
    (column,) = model.by_type("IfcColumn")
    assert column.Name == pier
    assert ifcopenshell.util.element.get_container(column).Name == part


def test_an_unknown_language_is_refused_naming_it():
    with pytest.raises(ParameterError, match=r"'rm' is not a language.*en, de, fr, it"):
        ModelSettings(language="rm")


def test_a_model_without_crs_keeps_the_scan_s_frame_and_validates(meshes):
    import ifcopenshell.validate

    model = build_model(meshes, load_ontology(), ModelSettings(project_name="lokal", epsg=None), axis=bridge_axis())
    assert not model.by_type("IfcMapConversion") and not model.by_type("IfcCoordinateReferenceSystem")
    (site,) = model.by_type("IfcSite")
    assert site.RefLatitude is None
    logger = ifcopenshell.validate.json_logger()
    ifcopenshell.validate.validate(model, logger)  # the WHERE rules run on the georeferenced model
    assert [s for s in logger.statements if s.get("level") == "error"] == []


# --- validation and web-ifc ----------------------------------------------------------------


@pytest.mark.skipif(not VALIDATE.exists() or MIRRORS is None,
                    reason="the offline IFC validator or its fetched rules are not on this machine")
def test_the_model_with_its_alignment_validates(built):
    """buildingSMART's normative rules (alignment, linear placement, classification,
    georeferencing ...); the EXPRESS WHERE rules run in-process in test_ifc_writer.py."""
    _, path = built
    run = subprocess.run([str(VALIDATE), "--no-express-rules", str(path)], capture_output=True, text=True,
                         env={**os.environ, "IFCVAL_MIRRORS": str(MIRRORS), "IFCVAL_QUIET": "1"})
    assert run.returncode == 0, run.stdout[-3000:]
    assert "0 errors" in run.stdout


@pytest.mark.skipif(shutil.which("node") is None, reason="node is not installed")
@pytest.mark.skipif(not WEB_IFC.is_dir(), reason="web-ifc is not installed (scripts/bootstrap runs npm ci)")
def test_web_ifc_streams_every_element_where_ifcopenshell_places_it(built, meshes):
    model, path = built
    run = subprocess.run(["node", str(STREAM_SCRIPT), str(path), str(WEB_IFC)], capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    streamed = json.loads(run.stdout)
    elements = {e.GlobalId: e for e in model.by_type("IfcElement")}
    assert streamed["elements"] == len(elements)
    assert set(streamed["by_element"]) == set(elements)
    faces = sum(len(item.CoordIndex) for item in model.by_type("IfcTriangulatedFaceSet"))
    assert streamed["triangles"] == faces
    conversion = model.by_type("IfcMapConversion")[0]
    origin = np.array([conversion.Eastings, conversion.Northings, conversion.OrthogonalHeight])
    by_tag = {m.name: m for m in meshes}
    for guid, seen in streamed["by_element"].items():
        mesh = by_tag[elements[guid].Tag]
        # web-ifc evaluates the arc of the alignment as a polyline: a few centimetres
        assert np.allclose(np.asarray(seen["low"]) + origin, mesh.vertices.min(axis=0), atol=0.05), mesh.name
        assert np.allclose(np.asarray(seen["high"]) + origin, mesh.vertices.max(axis=0), atol=0.05), mesh.name


def test_the_closing_segment_continues_the_last_one_whichever_way_the_axis_heads(meshes):
    import math

    import ifcopenshell.api.alignment as alignment_api

    from bridgetwin.core.types import Alignment

    westward = Alignment(bridge_axis().points[::-1].copy())
    model = build_model(meshes, load_ontology(), ModelSettings(project_name="west"), axis=westward)
    (alignment,) = model.by_type("IfcAlignment")
    segments = [s.DesignParameters for s in alignment_api.get_layout_segments(alignment_api.get_horizontal_layout(alignment))]
    last, closing = segments[-2], segments[-1]
    heading = last.StartDirection + (last.SegmentLength / last.StartRadiusOfCurvature if last.StartRadiusOfCurvature else 0.0)
    assert math.cos(closing.StartDirection - heading) == pytest.approx(1.0, abs=1e-9)
