"""IFC 4.3 -> IFC4: the mapping table covers the schema gap and the export keeps the model."""

import ifcopenshell
import ifcopenshell.ifcopenshell_wrapper as wrapper
import ifcopenshell.util.element
import pytest

from bridgetwin.model.ifc4 import ORIGIN_PSET, load_mapping, to_ifc4


def test_the_table_maps_every_ifc4x3_only_entity_to_a_concrete_ifc4_one():
    ifc4 = wrapper.schema_by_name("IFC4")
    names4 = {d.name() for d in ifc4.declarations()}
    only = {d.name() for d in wrapper.schema_by_name("IFC4X3_ADD2").entities() if d.name() not in names4}
    mapping = load_mapping()
    assert only == set(mapping.entities) | mapping.tessellate | mapping.drop
    for rule in mapping.entities.values():
        assert not ifc4.declaration_by_name(rule.target).is_abstract(), rule


@pytest.fixture(scope="module")
def exported(built):
    model, _ = built
    ifc4, summary = to_ifc4(model)
    return model, ifc4, summary


def test_the_bridge_becomes_a_building_and_its_parts_storeys(exported):
    model, ifc4, summary = exported
    assert ifc4.schema == "IFC4"
    assert len(ifc4.by_type("IfcBuilding")) == 1 and ifc4.by_type("IfcBuilding")[0].ObjectType == "BRIDGE (GIRDER)"
    storeys = sorted(s.ObjectType for s in ifc4.by_type("IfcBuildingStorey"))
    assert storeys == ["BRIDGEPART (DECK)", "BRIDGEPART (SUBSTRUCTURE)", "BRIDGEPART (SUPERSTRUCTURE)"]
    assert summary.reassigned["IfcBridge -> IfcBuilding"] == 1


def test_classes_and_enumerations_ifc4_lacks_keep_their_meaning(exported):
    model, ifc4, _ = exported
    bearings = [e for e in ifc4.by_type("IfcBuildingElementProxy") if e.ObjectType == "BEARING"]
    assert len(bearings) == len(model.by_type("IfcBearing"))
    assert ifcopenshell.util.element.get_psets(bearings[0])[ORIGIN_PSET]["OriginalEntity"] == "IfcBearing"
    piers = ifc4.by_type("IfcColumn")
    types = {ifcopenshell.util.element.get_type(p) for p in piers}
    assert {(t.PredefinedType, t.ElementType) for t in types} == {("USERDEFINED", "PIERSTEM")}


def test_geometry_properties_quantities_materials_and_georeferencing_are_kept(exported):
    model, ifc4, _ = exported
    for entity in ("IfcTriangulatedFaceSet", "IfcElementQuantity", "IfcMaterial", "IfcRelAssociatesMaterial"):
        assert len(ifc4.by_type(entity)) == len(model.by_type(entity)), entity
    kept = [p for p in ifc4.by_type("IfcPropertySet") if p.Name != ORIGIN_PSET]
    assert len(kept) == len(model.by_type("IfcPropertySet"))
    old, new = model.by_type("IfcMapConversion")[0], ifc4.by_type("IfcMapConversion")[0]
    assert (new.Eastings, new.Northings, new.OrthogonalHeight) == (old.Eastings, old.Northings, old.OrthogonalHeight)
    assert new.TargetCRS.Name == old.TargetCRS.Name
    names = {p.Name for p in ifc4.by_type("IfcPropertySetDefinition")}
    assert "Pset_PavementCommon" not in names and "BridgeTwin_PavementCommon" in names


def test_the_export_has_no_schema_error(exported):
    import ifcopenshell.validate

    _, ifc4, _ = exported
    logger = ifcopenshell.validate.json_logger()
    ifcopenshell.validate.validate(ifc4, logger)
    assert [s for s in logger.statements if s.get("level") == "error"] == []
    # the WHERE rule IFC4 adds for USERDEFINED (checked in full by ifc-validate on the demo)
    for product in ifc4.by_type("IfcProduct"):
        if getattr(product, "PredefinedType", None) == "USERDEFINED":
            assert product.ObjectType, product


def test_a_model_that_is_not_ifc4x3_is_refused():
    from bridgetwin.core.errors import ModelError

    with pytest.raises(ModelError, match="expected an IFC4X3 model"):
        to_ifc4(ifcopenshell.file(schema="IFC4"))


def test_an_alignment_becomes_an_annotation_with_its_axis_as_a_polyline(meshes):
    import ifcopenshell.api.alignment
    import ifcopenshell.validate

    from bridgetwin.model import ModelSettings, build_model, load_ontology

    model = build_model(meshes, load_ontology(), ModelSettings(project_name="Achse", epsg=2056))
    ifcopenshell.api.alignment.create_by_pi_method(
        model, "Achse", [(0.0, 0.0), (100.0, 0.0), (200.0, 50.0)], [300.0],
        vpoints=[(0.0, 0.0), (100.0, 2.0), (223.0, 0.0)], lengths=[60.0],
    )
    ifc4, summary = to_ifc4(model)
    (annotation,) = ifc4.by_type("IfcAnnotation")
    assert annotation.ObjectType == "ALIGNMENT"
    axis = [r for r in annotation.Representation.Representations if r.RepresentationType == "Curve3D"][0]
    end = axis.Items[0].Points[-1].Coordinates
    assert end[:2] == pytest.approx((200.0, 50.0), abs=1e-6)
    assert summary.dropped["IfcAlignmentHorizontal"] == 1
    logger = ifcopenshell.validate.json_logger()
    ifcopenshell.validate.validate(ifc4, logger)
    assert [s for s in logger.statements if s.get("level") == "error"] == []
