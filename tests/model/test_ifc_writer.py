"""The IFC 4.3 writer: a valid, georeferenced, structured bridge model whose geometry,
quantities and GlobalIds match the input meshes."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from bridgetwin.core.errors import ModelError, ParameterError
from bridgetwin.core.types import ElementMesh
from bridgetwin.model import ModelSettings, build_model, load_ontology, write_ifc


def test_the_written_file_is_ifc4x3_add2_with_one_project_site_and_bridge(built):
    model, _ = built
    assert model.schema_identifier == "IFC4X3_ADD2"
    assert len(model.by_type("IfcProject")) == 1
    assert len(model.by_type("IfcSite")) == 1
    assert len(model.by_type("IfcBridge")) == 1


def test_the_written_file_has_no_schema_or_where_rule_error(built):
    import ifcopenshell.validate

    model, _ = built
    logger = ifcopenshell.validate.json_logger()
    ifcopenshell.validate.validate(model, logger, express_rules=True)
    errors = [s for s in logger.statements if s.get("level") == "error"]
    assert errors == []


def test_every_element_sits_in_the_bridge_part_the_ontology_names(built, meshes):
    import ifcopenshell.util.element as element_util

    model, _ = built
    ontology = load_ontology()
    elements = model.by_type("IfcElement")
    assert len(elements) == len(meshes)
    for element in elements:
        class_name = element.Tag.rsplit("_", 1)[0]
        spec = ontology.element(class_name)
        part = element_util.get_container(element)
        assert part.is_a("IfcBridgePart")
        assert part.PredefinedType == ontology.node(spec.container).predefined_type
        assert element.is_a(spec.ifc_class)
        assert element_util.get_aggregate(part).is_a("IfcBridge")


def test_piers_are_pier_stems_in_the_substructure_named_in_english_by_default(built):
    import ifcopenshell.util.element as element_util

    model, _ = built
    piers = sorted(model.by_type("IfcColumn"), key=lambda e: e.Name)
    assert [p.Name for p in piers] == ["Pier 1", "Pier 2"]
    assert {element_util.get_predefined_type(p) for p in piers} == {"PIERSTEM"}
    assert {element_util.get_container(p).PredefinedType for p in piers} == {"SUBSTRUCTURE"}
    assert {element_util.get_container(p).Name for p in piers} == {"Substructure"}


def test_a_road_divider_is_typed_by_a_userdefined_wall_type_with_its_element_type(built):
    import ifcopenshell.util.element as element_util

    model, _ = built
    (wall,) = model.by_type("IfcWall")
    wall_type = element_util.get_type(wall)
    assert (wall_type.PredefinedType, wall_type.ElementType) == ("USERDEFINED", "ROADDIVIDER")
    assert (wall.PredefinedType, wall.ObjectType) == (None, None)  # the type carries it (OJT001)


def test_the_site_is_georeferenced_and_coordinates_stay_small(built, meshes):
    model, _ = built
    (conversion,) = model.by_type("IfcMapConversion")
    assert conversion.TargetCRS.Name == "EPSG:2056"
    origin = np.array([conversion.Eastings, conversion.Northings, conversion.OrthogonalHeight])
    assert np.allclose(origin[:2] % 100.0, 0.0)
    points = np.concatenate([np.asarray(p.CoordList) for p in model.by_type("IfcCartesianPointList3D")])
    assert np.abs(points).max() < 1000.0
    # the model starts at z = 0: the map conversion carries the true height of its base
    lowest = min(m.vertices[:, 2].min() for m in meshes)
    assert 0.0 <= lowest - conversion.OrthogonalHeight < 0.1 + 1e-9
    world = _world_vertices(model)
    for mesh in meshes:
        placed = world[mesh.name] + origin
        assert np.allclose(placed.min(axis=0), mesh.vertices.min(axis=0), atol=1e-6), mesh.name
        assert np.allclose(placed.max(axis=0), mesh.vertices.max(axis=0), atol=1e-6), mesh.name


def _world_vertices(model) -> dict[str, np.ndarray]:
    """Element Tag -> (V, 3) vertices as IfcOpenShell places them (local frame)."""
    import ifcopenshell.geom

    from bridgetwin.model.alignment import quiet_kernel

    settings = ifcopenshell.geom.settings()
    settings.set("use-world-coords", True)
    out = {}
    with quiet_kernel():
        iterator = ifcopenshell.geom.iterator(settings, model, 1)
        assert iterator.initialize()
        while True:
            shape = iterator.get()
            entity = model.by_guid(shape.guid)
            if entity.is_a("IfcElement"):
                out[entity.Tag] = np.asarray(shape.geometry.verts, dtype=float).reshape(-1, 3)
            if not iterator.next():
                break
    return out


def test_every_body_is_a_closed_triangulated_face_set(built):
    model, _ = built
    for element in model.by_type("IfcElement"):
        (representation,) = element.Representation.Representations
        assert representation.RepresentationIdentifier == "Body"
        (item,) = representation.Items
        assert item.is_a("IfcTriangulatedFaceSet") and item.Closed is True


def test_the_geometry_iterator_gives_every_element_its_mesh_volume(built, meshes):
    import ifcopenshell.geom

    model, _ = built
    expected = {m.name: abs(m.to_trimesh().volume) for m in meshes}
    settings = ifcopenshell.geom.settings()
    settings.set("use-world-coords", True)
    iterator = ifcopenshell.geom.iterator(settings, model, 1)
    volumes = {}
    assert iterator.initialize()
    while True:
        shape = iterator.get()
        if not model.by_guid(shape.guid).is_a("IfcElement"):  # the alignment's curves
            if not iterator.next():
                break
            continue
        verts = np.asarray(shape.geometry.verts).reshape(-1, 3)
        faces = np.asarray(shape.geometry.faces).reshape(-1, 3)
        a, b, c = verts[faces[:, 0]], verts[faces[:, 1]], verts[faces[:, 2]]
        volume = np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6.0
        volumes[model.by_guid(shape.guid).Tag] = volume
        if not iterator.next():
            break
    assert volumes.keys() == expected.keys()
    for name, volume in expected.items():
        assert volumes[name] == pytest.approx(volume, rel=0.005), name


def test_quantities_are_measured_from_the_meshes(built, meshes):
    import ifcopenshell.util.element as element_util

    model, _ = built
    by_tag = {e.Tag: e for e in model.by_type("IfcElement")}
    for mesh in meshes:
        tm = mesh.to_trimesh()
        qtos = element_util.get_psets(by_tag[mesh.name], qtos_only=True)
        body = qtos["Qto_BodyGeometryValidation"]
        assert body["NetVolume"] == pytest.approx(abs(tm.volume), rel=1e-9)
        assert body["NetSurfaceArea"] == pytest.approx(tm.area, rel=1e-9)
    pier = element_util.get_psets(by_tag["pier_1"], qtos_only=True)["Qto_ColumnBaseQuantities"]
    assert pier["Length"] == pytest.approx(20.0, rel=1e-6)


def test_elements_carry_material_colour_and_provenance(built):
    import ifcopenshell.util.element as element_util

    model, _ = built
    (pier,) = [e for e in model.by_type("IfcColumn") if e.Tag == "pier_1"]
    assert element_util.get_material(pier).Name == "Stahlbeton"
    psets = element_util.get_psets(pier)
    assert psets["BridgeTwin_Provenance"]["ElementClass"] == "pier"
    assert psets["BridgeTwin_Provenance"]["Source"] == "scan.laz"
    assert psets["Pset_ColumnCommon"]["LoadBearing"] is True
    colours = {
        (round(s.SurfaceColour.Red, 2), round(s.SurfaceColour.Green, 2), round(s.SurfaceColour.Blue, 2))
        for s in model.by_type("IfcSurfaceStyleShading")
    }
    assert (0.7, 0.7, 0.68) in colours and (0.8, 0.55, 0.1) in colours


def test_the_point_cloud_and_the_report_are_linked_as_documents(built):
    model, _ = built
    locations = {ref.Location for ref in model.by_type("IfcDocumentReference")}
    assert locations == {"scan.laz", "report.html"}
    (bridge,) = model.by_type("IfcBridge")
    linked = [rel for rel in bridge.HasAssociations if rel.is_a("IfcRelAssociatesDocument")]
    assert len(linked) == 2


def test_global_ids_are_stable_across_builds_and_mesh_order(meshes):
    ontology = load_ontology()
    settings = ModelSettings(project_name="Testbrücke")
    first = build_model(meshes, ontology, settings)
    second = build_model(list(reversed(meshes)), ontology, settings)
    other = build_model(meshes, ontology, ModelSettings(project_name="Andere Brücke"))

    def ids(model):
        return sorted((e.is_a(), e.GlobalId) for e in model.by_type("IfcRoot"))

    assert ids(first) == ids(second)
    assert len({g for _, g in ids(first)}) == len(ids(first))
    assert not {g for _, g in ids(first)} & {g for _, g in ids(other)}
    tags = {e.Tag: e.GlobalId for e in first.by_type("IfcElement")}
    assert tags == {e.Tag: e.GlobalId for e in second.by_type("IfcElement")}


def test_the_model_passes_the_shipped_ids(built):
    from importlib import resources

    from ifctester import ids

    model, _ = built
    path = resources.files("bridgetwin") / "data" / "ids" / "bridgetwin.ids"
    specification = ids.open(str(path), validate=True)
    specification.validate(model)
    failed = [s.name for s in specification.specifications if not s.status]
    assert failed == []


def test_the_ids_catches_an_element_without_material(built, tmp_path):
    import ifcopenshell
    import ifcopenshell.api.material
    from importlib import resources

    from ifctester import ids

    _, path = built
    model = ifcopenshell.open(str(path))
    (pier,) = [e for e in model.by_type("IfcColumn") if e.Tag == "pier_1"]
    ifcopenshell.api.material.unassign_material(model, products=[pier])
    specification = ids.open(str(resources.files("bridgetwin") / "data" / "ids" / "bridgetwin.ids"))
    specification.validate(model)
    failed = {s.name for s in specification.specifications if not s.status}
    assert failed == {"Physical elements"}


def test_an_open_mesh_is_written_as_an_open_face_set_without_volume():
    import trimesh

    box = trimesh.creation.box([1.0, 1.0, 1.0])
    box.apply_translation([2_600_000.0, 1_200_000.0, 400.0])
    open_box = ElementMesh(np.asarray(box.vertices), np.asarray(box.faces[:-2]), "bearing", 1)
    model = build_model([open_box], load_ontology(), ModelSettings())
    (face_set,) = model.by_type("IfcTriangulatedFaceSet")
    assert face_set.Closed is False
    import ifcopenshell.util.element as element_util

    (bearing,) = model.by_type("IfcBearing")
    assert "NetVolume" not in element_util.get_psets(bearing)["Qto_BodyGeometryValidation"]


def test_a_mesh_of_a_class_the_ontology_lacks_is_rejected_by_name(meshes):
    mesh = meshes[0]
    stray = ElementMesh(mesh.vertices, mesh.faces, "lamp_post", 4)
    with pytest.raises(ModelError, match="lamp_post_4.*not in the ontology"):
        build_model([mesh, stray], load_ontology(), ModelSettings())


def test_an_epsg_code_that_does_not_exist_is_rejected_before_building(meshes):
    with pytest.raises(ParameterError, match="EPSG:99999 does not exist"):
        build_model(meshes, load_ontology(), ModelSettings(epsg=99999))


def test_a_failed_write_leaves_no_file(built, tmp_path):
    model, _ = built
    target = tmp_path / "bridge.ifc"

    class Failing:
        header = SimpleNamespace(file_name=SimpleNamespace(name=""))

        def write(self, path):
            with open(path, "w") as handle:
                handle.write("ISO-10303-21;\n")
            raise OSError(28, "No space left on device")

    with pytest.raises(ModelError, match="cannot write"):
        write_ifc(Failing(), target)
    assert list(tmp_path.iterdir()) == []


def test_a_mesh_with_split_seams_is_merged_into_a_closed_face_set():
    import trimesh

    box = trimesh.creation.box([2.0, 1.0, 0.5])
    box.apply_translation([2_600_000.0, 1_200_000.0, 400.0])
    box.unmerge_vertices()
    split = ElementMesh(np.asarray(box.vertices), np.asarray(box.faces), "bearing", 1)
    assert not split.to_trimesh().is_watertight
    model = build_model([split], load_ontology(), ModelSettings())
    (face_set,) = model.by_type("IfcTriangulatedFaceSet")
    assert face_set.Closed is True
    assert len(face_set.Coordinates.CoordList) == 8


def test_an_inside_out_mesh_is_turned_outward(meshes):
    import ifcopenshell.util.element as element_util

    pier = meshes[0]
    inverted = ElementMesh(pier.vertices, pier.faces[:, ::-1], "pier", 1)
    model = build_model([inverted], load_ontology(), ModelSettings())
    (column,) = model.by_type("IfcColumn")
    volume = element_util.get_psets(column)["Qto_BodyGeometryValidation"]["NetVolume"]
    assert volume == pytest.approx(abs(pier.to_trimesh().volume), rel=1e-9)


def test_a_shell_that_touches_itself_is_not_declared_closed():
    import trimesh

    from bridgetwin.model.geometry import shell_is_closed

    one = trimesh.creation.box([1.0, 1.0, 1.0])
    two = one.copy()
    two.apply_translation([1.0, 0.0, 0.0])  # shares a face's worth of coordinates with `one`
    joined = trimesh.util.concatenate([one, two])
    assert shell_is_closed(one.vertices, one.faces)
    assert not shell_is_closed(joined.vertices, joined.faces)
    two.apply_translation([0.5, 0.0, 0.0])
    apart = trimesh.util.concatenate([one, two])
    assert shell_is_closed(apart.vertices, apart.faces)


CUSTOM_ONTOLOGY = """
@prefix bt: <https://bridgetwin.org/ontology#> .
@prefix owl: <http://www.w3.org/2002/07/owl#> .
@prefix rdfs: <http://www.w3.org/2000/01/rdf-schema#> .
bt:Ort a owl:Class ; rdfs:subClassOf bt:SpatialElement ; bt:ifcClass "IfcSite" ; bt:kubaName "Ort" .
bt:Objekt a owl:Class ; rdfs:subClassOf bt:SpatialElement ; bt:ifcClass "IfcBridge" ;
    bt:predefinedType "FRAMEWORK" ; bt:kubaName "Rahmenbrücke" ; bt:partOf bt:Ort .
bt:Tragwerk a owl:Class ; rdfs:subClassOf bt:SpatialElement ; bt:ifcClass "IfcBridgePart" ;
    bt:predefinedType "USERDEFINED" ; bt:objectType "TRAGWERK" ; bt:usageType "VERTICAL" ;
    bt:kubaName "Tragwerk" ; bt:partOf bt:Objekt .
bt:Stuetze a owl:Class ; rdfs:subClassOf bt:Element ; bt:key "pier" ; bt:ifcClass "IfcColumn" ;
    bt:predefinedType "COLUMN" ; bt:kubaName "Stütze {n}" ; bt:containedIn bt:Tragwerk ;
    bt:material "Beton C30/37" ; bt:colour "0.2 0.4 0.6" ;
    bt:propertySet [ bt:name "Inspection_Data" ; bt:property [ bt:name "Zustandsnote" ; bt:value 2 ] ] .
"""


def test_a_replaced_ontology_changes_the_model_without_code(meshes, tmp_path):
    import ifcopenshell.util.element as element_util
    import ifcopenshell.validate

    path = tmp_path / "rahmen.ttl"
    path.write_text(CUSTOM_ONTOLOGY, encoding="utf-8")
    piers = [m for m in meshes if m.class_name == "pier"]
    model = build_model(piers, load_ontology(path), ModelSettings(project_name="Rahmen"))
    (part,) = model.by_type("IfcBridgePart")
    assert (part.PredefinedType, part.ObjectType, part.Name) == ("USERDEFINED", "TRAGWERK", "Tragwerk")
    columns = sorted(model.by_type("IfcColumn"), key=lambda c: c.Name)
    assert [c.Name for c in columns] == ["Stütze 1", "Stütze 2"]
    assert element_util.get_psets(columns[0])["Inspection_Data"]["Zustandsnote"] == 2
    assert element_util.get_material(columns[0]).Name == "Beton C30/37"
    logger = ifcopenshell.validate.json_logger()
    ifcopenshell.validate.validate(model, logger)
    assert [s for s in logger.statements if s.get("level") == "error"] == []


def test_the_site_reference_point_is_the_local_origin_in_wgs84(built):
    import ifcopenshell.util.geolocation as geolocation
    import pyproj

    model, _ = built
    (site,) = model.by_type("IfcSite")
    (conversion,) = model.by_type("IfcMapConversion")
    to_lv95 = pyproj.Transformer.from_crs(4326, 2056, always_xy=True)
    east, north = to_lv95.transform(geolocation.dms2dd(*site.RefLongitude), geolocation.dms2dd(*site.RefLatitude))
    assert east == pytest.approx(conversion.Eastings, abs=0.05)
    assert north == pytest.approx(conversion.Northings, abs=0.05)
    assert site.RefElevation == pytest.approx(conversion.OrthogonalHeight)
