"""The bridge ontology: the default one describes the paper's structure; broken ones are
rejected with a message that names the offending triple."""

from __future__ import annotations

import pytest

from bridgetwin.core.errors import OntologyError
from bridgetwin.model.ontology import default_ontology_path, load_ontology


def test_the_default_ontology_has_site_bridge_and_three_bridge_parts():
    ontology = load_ontology()
    assert ontology.root.ifc_class == "IfcSite"
    bridge = ontology.children(ontology.root.key)
    assert [node.ifc_class for node in bridge] == ["IfcBridge"]
    parts = {node.predefined_type for node in ontology.children(bridge[0].key)}
    assert parts == {"SUBSTRUCTURE", "SUPERSTRUCTURE", "DECK"}


@pytest.mark.parametrize(
    ("key", "ifc_class", "predefined", "part"),
    [
        ("abutment", "IfcElementAssembly", "ABUTMENT", "SUBSTRUCTURE"),
        ("bearing", "IfcBearing", "ELASTOMERIC", "SUBSTRUCTURE"),
        ("pier", "IfcColumn", "PIERSTEM", "SUBSTRUCTURE"),
        ("box_girder", "IfcElementAssembly", "GIRDER", "SUPERSTRUCTURE"),
        ("drain_pipe", "IfcPipeSegment", "RIGIDSEGMENT", "DECK"),
        ("guardrail", "IfcRailing", "GUARDRAIL", "DECK"),
        ("road_divider", "IfcWall", "USERDEFINED", "DECK"),
        ("pavement", "IfcPavement", "FLEXIBLE", "DECK"),
        ("deck_slab", "IfcSlab", "USERDEFINED", "SUPERSTRUCTURE"),
        ("girder", "IfcBeam", "GIRDER_SEGMENT", "SUPERSTRUCTURE"),
        ("pier_cap", "IfcBeam", "PIERCAP", "SUBSTRUCTURE"),
        ("back_wall", "IfcWall", "USERDEFINED", "SUBSTRUCTURE"),
        ("wing_wall", "IfcWall", "RETAININGWALL", "SUBSTRUCTURE"),
        ("approach_slab", "IfcSlab", "APPROACH_SLAB", "SUBSTRUCTURE"),
        ("railing", "IfcRailing", "HANDRAIL", "DECK"),
    ],
)
def test_every_element_class_has_its_ifc_class_and_its_bridge_part(key, ifc_class, predefined, part):
    ontology = load_ontology()
    element = ontology.element(key)
    assert (element.ifc_class, element.predefined_type) == (ifc_class, predefined)
    assert ontology.node(element.container).predefined_type == part
    assert element.material and all(0.0 <= c <= 1.0 for c in element.colour)


def test_a_type_the_enumeration_lacks_becomes_userdefined_with_an_object_type():
    ontology = load_ontology()
    assert ontology.element("road_divider").object_type == "ROADDIVIDER"
    assert ontology.element("pier").object_type is None


def test_element_names_follow_the_kuba_pattern():
    ontology = load_ontology()
    assert ontology.element("pier").element_name(3) == "Pfeiler 3"
    assert ontology.element("abutment").element_name(1) == "Widerlager 1"


def _broken(tmp_path, old: str, new: str):
    text = default_ontology_path().read_text(encoding="utf-8")
    assert old in text, f"test setup: {old!r} not in the default ontology"
    path = tmp_path / "broken.ttl"
    path.write_text(text.replace(old, new, 1), encoding="utf-8")
    return path


def _error(path) -> str:
    with pytest.raises(OntologyError) as caught:
        load_ontology(path)
    message = str(caught.value)
    assert "\n" not in message
    assert str(path) in message
    return message


def test_an_unknown_ifc_class_is_rejected_naming_the_triple(tmp_path):
    path = _broken(tmp_path, 'bt:ifcClass "IfcColumn"', 'bt:ifcClass "IfcPillar"')
    assert "'bt:Pier bt:ifcClass \"IfcPillar\"'" in _error(path)


def test_a_spatial_class_used_for_an_element_is_rejected(tmp_path):
    path = _broken(tmp_path, 'bt:ifcClass "IfcColumn"', 'bt:ifcClass "IfcBridgePart"')
    message = _error(path)
    assert "bt:Pier bt:ifcClass" in message and "IfcElement" in message


def test_an_unknown_enumeration_value_is_rejected_naming_the_triple(tmp_path):
    path = _broken(tmp_path, 'bt:predefinedType "PIERSTEM"', 'bt:predefinedType "PILLAR"')
    message = _error(path)
    assert "'bt:Pier bt:predefinedType \"PILLAR\"'" in message
    assert "USERDEFINED" in message


def test_an_element_class_without_a_place_is_rejected(tmp_path):
    path = _broken(tmp_path, "bt:containedIn bt:Substructure ;\n    bt:material \"Elastomer\"", 'bt:material "Elastomer"')
    message = _error(path)
    assert "bt:Bearing" in message and "bt:containedIn" in message


def test_an_element_placed_in_something_that_is_not_a_spatial_element_is_rejected(tmp_path):
    path = _broken(tmp_path, "bt:containedIn bt:Deck", "bt:containedIn bt:Pier")
    assert "bt:containedIn bt:Pier'" in _error(path)


def test_a_cycle_in_the_spatial_structure_is_rejected_naming_the_triple(tmp_path):
    path = _broken(tmp_path, 'bt:ifcClass "IfcSite" ;', 'bt:ifcClass "IfcSite" ; bt:partOf bt:Deck ;')
    message = _error(path)
    assert "cycle" in message and "bt:partOf" in message


def test_a_property_the_standard_set_lacks_is_rejected(tmp_path):
    path = _broken(tmp_path, 'bt:name "LoadBearing" ; bt:value true ] ,\n                                 [ bt:name "Status"',
                   'bt:name "Strength" ; bt:value true ] ,\n                                 [ bt:name "Status"')
    message = _error(path)
    assert "Pset_ColumnCommon" in message and "Strength" in message


def test_an_enumerated_property_value_outside_its_enumeration_is_rejected(tmp_path):
    path = _broken(tmp_path, 'bt:name "Status" ; bt:value "EXISTING" ] ] .\n\nbt:Bearing',
                   'bt:name "Status" ; bt:value "OLD" ] ] .\n\nbt:Bearing')
    assert "'OLD'" in _error(path)


def test_a_file_that_is_not_turtle_is_rejected_in_one_line(tmp_path):
    path = tmp_path / "bad.ttl"
    path.write_text("bt:Pier a owl:Class ; this is not turtle", encoding="utf-8")
    assert "not valid Turtle" in _error(path)


def test_a_bridge_part_directly_in_the_site_is_rejected(tmp_path):
    path = _broken(tmp_path, 'bt:kubaName "Unterbau" ;\n    bt:partOf bt:Bridge', 'bt:kubaName "Unterbau" ;\n    bt:partOf bt:Site')
    message = _error(path)
    assert "'bt:Substructure bt:partOf bt:Site'" in message and "IfcBridge" in message


def test_a_root_that_is_not_a_site_is_rejected(tmp_path):
    path = _broken(tmp_path, 'bt:ifcClass "IfcSite"', 'bt:ifcClass "IfcBuilding"')
    assert "must be an IfcSite" in _error(path)


def test_every_class_and_spatial_element_has_its_name_in_four_languages():
    ontology = load_ontology()
    for item in (*ontology.elements, *ontology.nodes):
        assert {language for language, _ in item.labels} == {"de", "fr", "it", "en"}, item.key
    pier = ontology.element("pier")
    assert pier.names() == {"de": "Pfeiler", "fr": "Pile", "it": "Pila", "en": "Pier"}
    assert pier.element_name(2, "it") == "Pila 2"
    assert ontology.node("Substructure").name_in("fr") == "Infrastructure"


def _variant(tmp_path, extra: str):
    path = tmp_path / "bridge.ttl"
    path.write_text(default_ontology_path().read_text(encoding="utf-8") + "\n" + extra, encoding="utf-8")
    return path


def test_two_names_in_one_language_are_refused(tmp_path):
    path = _variant(tmp_path, 'bt:Pier rdfs:label "Stütze"@de .\n')
    with pytest.raises(OntologyError, match=r"bt:Pier has two rdfs:label@de"):
        load_ontology(path)


def test_a_list_property_that_is_not_a_list_of_booleans_is_refused(tmp_path):
    text = default_ontology_path().read_text(encoding="utf-8").replace(
        '"DisplacementAccommodated" ; bt:value "true true false"', '"DisplacementAccommodated" ; bt:value "yes no"'
    )
    path = tmp_path / "bridge.ttl"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(OntologyError, match=r"DisplacementAccommodated is a list of IfcBoolean"):
        load_ontology(path)


def test_a_spatial_element_takes_its_property_sets_from_the_ontology(tmp_path):
    path = _variant(tmp_path, """
bt:Bridge bt:propertySet [ bt:name "Pset_BridgeCommon" ;
                           bt:property [ bt:name "StructureIndicator" ; bt:value "COMPOSITE" ] ] .
""")
    bridge = load_ontology(path).node("Bridge")
    (pset,) = bridge.property_sets
    assert (pset.name, pset.as_dict()) == ("Pset_BridgeCommon", {"StructureIndicator": "COMPOSITE"})
