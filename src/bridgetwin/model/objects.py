"""The IFC 4.3 (IFC4X3_ADD2) writer, composed from IfcOpenShell's api.

``build_model`` turns element meshes into a georeferenced bridge model whose spatial
structure, names, materials, colours and property sets come from the ontology:

    IfcProject                      IfcMapConversion + IfcProjectedCRS (EPSG code; none
      IfcAlignment                  in a scan's local frame), the element types
      IfcSite                       (IfcBearingType, IfcColumnType ...), KUBA classification
        IfcBridge                   property sets: extent and quantities
          IfcBridgePart ...         (the ontology's tree)
            elements                contained in their part, typed by their class's type;
                                    placed along the IfcAlignment (IfcLinearPlacement) when
                                    there is one, else locally; body = closed
                                    IfcTriangulatedFaceSet relative to their placement

GlobalIds are derived from (project name, what the entity is), so rerunning the same
input gives the same GlobalIds.

Example::

    from bridgetwin.model import build_model, load_ontology, write_ifc, ModelSettings
    model = build_model(meshes, load_ontology(), ModelSettings(epsg=2056))
    write_ifc(model, "bridge.ifc")
"""

from __future__ import annotations

import uuid
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from bridgetwin.core.errors import ModelError
from bridgetwin.core.types import Alignment, ElementMesh
from bridgetwin.io.atomic import atomic_path
from bridgetwin.model.config import ModelSettings
from bridgetwin.model.crs import ProjectedCRS, projected_crs, to_wgs84
from bridgetwin.model.geometry import PreparedMesh, local_origin, prepare_mesh
from bridgetwin.model.ontology import ElementClass, Ontology, SpatialNode, standard_property_types

GUID_NAMESPACE = uuid.UUID("5b3c1a9e-7d2f-4c61-9a0e-2f6d8b1c4e70")
PROVENANCE_PSET = "BridgeTwin_Provenance"
BODY_QTO = "Qto_BodyGeometryValidation"
EXTENT_PSET = "BridgeTwin_Extent"
NAMES_PSET = "BridgeTwin_Names"
KUBA = {"name": "KUBA", "source": "ASTRA / OFROU / USTRA", "edition": "KUBA 5",
        "description": "Swiss federal bridge management system: element catalogue"}


@dataclass(frozen=True)
class MeshRecord:
    """What the mesh stage says about one element mesh (``meshes.json``).

    class_name, instance : the element
    method : reconstruction method, e.g. "partition" or "sweep", or None
    watertight : as reported by the mesh stage, or None
    mean_deviation : mean distance of the element's points to its mesh, metres, or None
    file : mesh file name, or None
    completion : how hidden parts were completed ("design" from template T, "points
        only"), or None; surface_points, surface_design : shares of the mesh surface on
        the points and from the design, or None
    ground_cut : how an element standing in the ground ends ("cut at the ground
        surface", or why it was not), or None
    """

    class_name: str
    instance: int
    method: str | None = None
    watertight: bool | None = None
    mean_deviation: float | None = None
    file: str | None = None
    completion: str | None = None
    surface_points: float | None = None
    surface_design: float | None = None
    ground_cut: str | None = None


def stable_guid(project_name: str, *parts: object) -> str:
    """A 22-character IFC GlobalId derived from ``project_name`` and ``parts``
    (uuid5, compressed with ``ifcopenshell.guid.compress``); the same input gives the same id.

    >>> guid = stable_guid("Viaduc du Lac", "pier", 1)
    >>> len(guid), guid == stable_guid("Viaduc du Lac", "pier", 1), guid == stable_guid("Viaduc du Lac", "pier", 2)
    (22, True, False)
    """
    import ifcopenshell.guid

    key = "/".join([project_name, *(str(part) for part in parts)])
    return ifcopenshell.guid.compress(uuid.uuid5(GUID_NAMESPACE, key).hex)


def check_inputs(settings: ModelSettings) -> ProjectedCRS | None:
    """What can be checked before any mesh is read (the ontology is checked when it is
    loaded): the EPSG code exists and is a projected CRS in metres.

    Returns the CRS, or None for a model in the scan's local frame (``epsg`` None);
    raises ParameterError with one clear line.

    >>> from bridgetwin.model.config import ModelSettings
    >>> check_inputs(ModelSettings(epsg=2056)).description
    'CH1903+ / LV95'
    """
    return None if settings.epsg is None else projected_crs(settings.epsg)


def build_model(
    meshes: list[ElementMesh],
    ontology: Ontology,
    settings: ModelSettings,
    records: Mapping[tuple[str, int], MeshRecord] | None = None,
    axis: Alignment | None = None,
):
    """An ``ifcopenshell.file`` (IFC4X3_ADD2) of the bridge made of ``meshes``.

    meshes : element meshes, vertices (V, 3) float64 in the project CRS (``settings.epsg``)
        or, without one, in the scan's local frame
    ontology : structure and semantics; every mesh's class must be one of its keys
    records : optional mesh-stage records keyed by (class, instance), for provenance
    axis : the bridge axis in the same frame as the meshes: written as an IfcAlignment
        fitted to it, and the elements of the bridge are placed along it; None = no
        alignment, local placements
    Raises ModelError naming the mesh when a class is unknown or a mesh is unusable, and
    AlignmentCoverageError naming the element when it lies beyond the axis.

    >>> import trimesh
    >>> from bridgetwin.core.types import ElementMesh
    >>> from bridgetwin.model.config import ModelSettings
    >>> from bridgetwin.model.ontology import load_ontology
    >>> box = trimesh.creation.box((2.0, 2.0, 6.0))
    >>> pier = ElementMesh(box.vertices, box.faces, "pier", 1)
    >>> model = build_model([pier], load_ontology(), ModelSettings(project_name="demo"))
    >>> model.schema_identifier, [e.is_a() for e in model.by_type("IfcColumn")]
    ('IFC4X3_ADD2', ['IfcColumn'])
    """
    crs = check_inputs(settings)
    if not meshes:
        raise ModelError("build: no element meshes given; run the mesh stage first")
    ordered = sorted(meshes, key=lambda m: (m.class_name, m.instance))
    _check_meshes(ordered, ontology)
    origin = local_origin(ordered, settings, georeferenced=crs is not None)
    layout = None if axis is None else covering_layout(ordered, ontology, settings, axis.points - origin, origin)
    writer = _Writer(ontology, settings, crs, origin, layout)
    writer.spatial_structure()
    prepared = [prepare_mesh(mesh, origin, settings) for mesh in ordered]
    writer.place_along(ordered, prepared)
    for mesh, shape in zip(ordered, prepared):
        record = (records or {}).get((mesh.class_name, mesh.instance))
        writer.element(mesh, shape, record)
    writer.finish()
    return writer.file


def along_alignment(ontology: Ontology, spec: ElementClass) -> bool:
    """Elements in the facility (under the IfcBridge) are placed along its axis; those
    contained directly in the site (terrain) keep a local placement.

    >>> from bridgetwin.model.ontology import load_ontology
    >>> ontology = load_ontology()
    >>> along_alignment(ontology, ontology.element("pier"))
    True
    """
    key = spec.container
    while key is not None:
        node = ontology.node(key)
        if node.ifc_class == "IfcSite":
            return False
        if node.ifc_class in ("IfcBridge", "IfcFacility", "IfcRoad", "IfcRailway", "IfcMarineFacility"):
            return True
        key = node.parent
    return False


def covering_layout(meshes: list[ElementMesh], ontology: Ontology, settings: ModelSettings, points, origin):
    """The layout fitted to the axis ``points`` (M, 3) (local frame), carried on along
    its end tangents as far as the elements placed along it reach (at most
    ``settings.alignment_extension``, whole metres); AlignmentCoverageError names an
    element whose centre lies further beyond an end.

    >>> layout = covering_layout(meshes, load_ontology(), ModelSettings(), axis.points - origin, origin)  # doctest: +SKIP
    """
    from bridgetwin.axis.frame import axis_frame
    from bridgetwin.model.alignment import covering
    from bridgetwin.model.layout import extend_layout, fit_layout

    layout = fit_layout(points, settings.alignment_tolerance)
    frame = axis_frame(Alignment(layout.polyline()))
    rows = []
    for mesh in meshes:
        if along_alignment(ontology, ontology.element(mesh.class_name)):
            stations = frame.to_sth(mesh.vertices - origin)[:, 0]
            low, high = float(stations.min()), float(stations.max())
            rows.append((mesh.name, low, (low + high) / 2.0, high))
    before, after = covering(rows, layout.length, settings.alignment_extension)
    return extend_layout(layout, float(np.ceil(before)), float(np.ceil(after)))


def write_ifc(model, path: str | Path) -> Path:
    """Write ``model`` to ``path`` atomically (a failure leaves no file); returns the path.

    >>> import tempfile
    >>> from pathlib import Path
    >>> import ifcopenshell
    >>> model = ifcopenshell.file(schema="IFC4X3_ADD2")
    >>> write_ifc(model, Path(tempfile.mkdtemp()) / "bridge.ifc").name
    'bridge.ifc'
    """
    path = Path(path)
    if path.suffix.lower() != ".ifc":
        raise ModelError(f"{path}: the output must be an .ifc file; name it e.g. bridge.ifc")
    try:
        with atomic_path(path) as tmp:
            model.header.file_name.name = path.name
            model.write(str(tmp))
    except OSError as error:
        raise ModelError(f"{path}: cannot write the IFC file ({error.strerror}); check the folder") from None
    return path


def _check_meshes(meshes: list[ElementMesh], ontology: Ontology) -> None:
    seen: set[tuple[str, int]] = set()
    for mesh in meshes:
        if not ontology.has_element(mesh.class_name):
            known = ", ".join(e.key for e in ontology.elements)
            raise ModelError(
                f"mesh {mesh.name}: class '{mesh.class_name}' is not in the ontology "
                f"{ontology.source} (known: {known}); add it there or remove the mesh"
            )
        key = (mesh.class_name, mesh.instance)
        if key in seen:
            raise ModelError(f"mesh {mesh.name}: given twice; each instance needs one mesh")
        seen.add(key)


class _Writer:
    """Builds one model; each method is one step of ``build_model``."""

    def __init__(self, ontology: Ontology, settings: ModelSettings, crs: ProjectedCRS | None, origin, layout=None):
        import ifcopenshell.api
        import ifcopenshell.api.aggregate
        import ifcopenshell.api.context
        import ifcopenshell.api.document
        import ifcopenshell.api.geometry
        import ifcopenshell.api.georeference
        import ifcopenshell.api.material
        import ifcopenshell.api.project
        import ifcopenshell.api.pset
        import ifcopenshell.api.root
        import ifcopenshell.api.spatial
        import ifcopenshell.api.style
        import ifcopenshell.api.unit

        self.api = ifcopenshell.api
        self.ontology = ontology
        self.settings = settings
        self.crs = crs
        self.origin = np.asarray(origin, dtype=np.float64)
        self.layout = layout
        self.language = settings.language
        self.file = ifcopenshell.api.project.create_file(version="IFC4X3")
        if self.file.schema_identifier != "IFC4X3_ADD2":
            raise ModelError(f"ifcopenshell writes {self.file.schema_identifier}, expected IFC4X3_ADD2")
        self._header()
        self.nodes: dict[str, object] = {}
        self.types: dict[str, object] = {}
        self.frames: dict[tuple[str, int], tuple[float, float, float]] = {}
        self.curve = None
        self.frame = None
        self.styles: dict[str, object] = {}
        self.materials: dict[str, object] = {}
        self.by_class: dict[str, list] = {}
        self.contained: dict[str, list] = {}
        self.guid_keys: dict[int, str] = {}
        self._project()
        if layout is not None:
            self._alignment()

    def _header(self) -> None:
        """FILE_NAME: the authoring application, the author and organisation (empty
        strings when not given: never the placeholder "Nobody"), the authorization by
        the author."""
        name = self.file.header.file_name
        name.originating_system = self.settings.application
        name.preprocessor_version = self._ifcopenshell_version()
        name.author = (self.settings.author or "",)
        name.organization = (self.settings.organisation or "",)
        name.authorization = self.settings.author or ""

    @staticmethod
    def _ifcopenshell_version() -> str:
        import ifcopenshell

        return f"IfcOpenShell {ifcopenshell.version}"

    # --- project, units, contexts, georeferencing -------------------------------------------

    def _project(self) -> None:
        api, f = self.api, self.file
        project = api.root.create_entity(f, ifc_class="IfcProject", name=self.settings.project_name)
        self.guid_keys[project.id()] = "project"
        self.project = project
        units = [
            api.unit.add_si_unit(f, unit_type="LENGTHUNIT"),
            api.unit.add_si_unit(f, unit_type="AREAUNIT"),
            api.unit.add_si_unit(f, unit_type="VOLUMEUNIT"),
            api.unit.add_si_unit(f, unit_type="PLANEANGLEUNIT"),
            api.unit.add_si_unit(f, unit_type="MASSUNIT", prefix="KILO"),
        ]
        api.unit.assign_unit(f, units=units)
        self.length_unit = units[0]
        model = api.context.add_context(f, context_type="Model")
        self.body = api.context.add_context(
            f, context_type="Model", context_identifier="Body", target_view="MODEL_VIEW", parent=model
        )
        if self.layout is not None:
            # the alignment's curves go here; without it ifcopenshell's alignment api adds a
            # second Model context, which the georeferencing would not cover (GRF001)
            api.context.add_context(f, context_type="Model", context_identifier="Axis", target_view="MODEL_VIEW", parent=model)
        if self.crs is None:
            return  # the scan's local frame: no map conversion, coordinates as they are
        api.georeference.add_georeferencing(f, ifc_class="IfcMapConversion", name=self.crs.name)
        api.georeference.edit_georeferencing(
            f,
            coordinate_operation={
                "Eastings": float(self.origin[0]),
                "Northings": float(self.origin[1]),
                "OrthogonalHeight": float(self.origin[2]),
                "XAxisAbscissa": 1.0,
                "XAxisOrdinate": 0.0,
                "Scale": 1.0,
            },
            projected_crs={
                "Name": self.crs.name,
                "Description": self.crs.description,
                "GeodeticDatum": self.crs.geodetic_datum,
                "MapProjection": self.crs.projection,
                "MapUnit": self.length_unit,
            },
        )

    # --- spatial structure ------------------------------------------------------------------

    def spatial_structure(self) -> None:
        for node in self.ontology.nodes:
            entity = self._create(node.ifc_class, node.predefined_type, node.object_type, node.name_in(self.language))
            if node.usage_type is not None:
                entity.UsageType = node.usage_type
            self.guid_keys[entity.id()] = f"spatial/{node.key}"
            parent = self.project if node.parent is None else self.nodes[node.parent]
            self.api.aggregate.assign_object(self.file, products=[entity], relating_object=parent)
            self.api.geometry.edit_object_placement(self.file, product=entity, matrix=np.eye(4))
            if entity.is_a("IfcSite") and self.crs is not None:
                self._site_reference(entity)
            for pset in node.property_sets:
                self._pset(entity, pset.name, pset.as_dict())
            self.nodes[node.key] = entity

    # --- alignment ----------------------------------------------------------------------------

    def _alignment(self) -> None:
        from bridgetwin.axis.frame import axis_frame
        from bridgetwin.model.alignment import add_alignment

        name = {"de": "Achse", "fr": "Axe", "it": "Asse", "en": "Axis"}[self.language]
        alignment, self.curve = add_alignment(self.file, self.layout, name)
        self.guid_keys[alignment.id()] = "alignment"
        fit = {
            "PlanDeviation": self.file.createIfcLengthMeasure(self.layout.plan_deviation),
            "HeightDeviation": self.file.createIfcLengthMeasure(self.layout.height_deviation),
            "Tolerance": self.file.createIfcLengthMeasure(self.settings.alignment_tolerance),
        }
        self._pset(alignment, "BridgeTwin_AlignmentFit", fit)
        # station/offset/height of the elements, measured on the fitted layout itself
        self.frame = axis_frame(Alignment(self.layout.polyline()))

    def place_along(self, meshes: list[ElementMesh], prepared: list[PreparedMesh]) -> None:
        """The distance along the alignment, offset and height of every element placed
        along it (the centre of its box in the axis frame)."""
        if self.frame is None:
            return
        for mesh, shape in zip(meshes, prepared):
            if not along_alignment(self.ontology, self.ontology.element(mesh.class_name)):
                continue
            sth = self.frame.to_sth(shape.vertices)
            centre = (sth.min(axis=0) + sth.max(axis=0)) / 2.0
            self.frames[(mesh.class_name, mesh.instance)] = tuple(float(v) for v in centre)

    def _site_reference(self, site) -> None:
        """IfcSite RefLatitude / RefLongitude / RefElevation of the local origin."""
        import ifcopenshell.util.geolocation as geolocation

        latitude, longitude = to_wgs84(self.crs.code, self.origin[0], self.origin[1])
        site.RefLatitude = geolocation.dd2dms(latitude, use_us=True)
        site.RefLongitude = geolocation.dd2dms(longitude, use_us=True)
        site.RefElevation = float(self.origin[2])

    def _create(self, ifc_class: str, predefined: str | None, object_type: str | None, name: str):
        entity = self.api.root.create_entity(
            self.file, ifc_class=ifc_class, predefined_type=predefined, name=name
        )
        if object_type is not None:
            entity.ObjectType = object_type
        return entity

    # --- elements ---------------------------------------------------------------------------

    def element(self, mesh: ElementMesh, prepared: PreparedMesh, record: MeshRecord | None) -> None:
        spec = self.ontology.element(mesh.class_name)
        entity = self._create(
            spec.ifc_class, spec.predefined_type, spec.object_type, spec.element_name(mesh.instance, self.language)
        )
        entity.Tag = mesh.name
        self.guid_keys[entity.id()] = f"element/{mesh.class_name}/{mesh.instance}"
        part = self.nodes[spec.container]
        self.api.spatial.assign_container(self.file, products=[entity], relating_structure=part)
        self.contained.setdefault(spec.container, []).append((mesh, prepared))
        prepared = self._place(entity, mesh, prepared)
        representation = self._body(prepared)
        self.api.geometry.assign_representation(self.file, product=entity, representation=representation)
        self.api.style.assign_representation_styles(
            self.file, shape_representation=representation, styles=[self._style(spec)]
        )
        self._pset(entity, PROVENANCE_PSET, self._provenance(mesh, prepared, record))
        self._quantities(entity, spec, prepared)
        self.by_class.setdefault(spec.key, []).append(entity)

    def _place(self, entity, mesh: ElementMesh, prepared: PreparedMesh) -> PreparedMesh:
        """Place ``entity`` along the alignment (IfcLinearPlacement at its centre's
        station, offset and height) or locally at the origin; returns the mesh with its
        vertices in the placement's frame."""
        from dataclasses import replace

        from bridgetwin.model.alignment import linear_placement

        centre = self.frames.get((mesh.class_name, mesh.instance))
        if centre is None:
            self.api.geometry.edit_object_placement(self.file, product=entity, matrix=np.eye(4))
            return prepared
        station, offset, _ = centre
        height = float((prepared.vertices[:, 2].min() + prepared.vertices[:, 2].max()) / 2.0)
        # IFC counts OffsetLateral positive to the left, the axis frame's offset to the right
        placement, matrix = linear_placement(self.file, self.curve, station, -offset, height)
        entity.ObjectPlacement = placement
        inverse = np.linalg.inv(matrix)
        local = prepared.vertices @ inverse[:3, :3].T + inverse[:3, 3]
        return replace(prepared, vertices=local)

    def _body(self, prepared: PreparedMesh):
        """A 'Body' IfcShapeRepresentation holding one IfcTriangulatedFaceSet (1-based
        CoordIndex; Closed when the mesh is watertight)."""
        f = self.file
        points = f.createIfcCartesianPointList3D(prepared.vertices.tolist())
        indices = (prepared.faces + 1).tolist()
        face_set = f.createIfcTriangulatedFaceSet(
            Coordinates=points, Closed=prepared.closed, CoordIndex=indices
        )
        return f.createIfcShapeRepresentation(
            ContextOfItems=self.body,
            RepresentationIdentifier="Body",
            RepresentationType="Tessellation",
            Items=[face_set],
        )

    def _style(self, spec: ElementClass):
        if spec.key not in self.styles:
            style = self.api.style.add_style(self.file, name=spec.key)
            red, green, blue = spec.colour
            self.api.style.add_surface_style(
                self.file,
                style=style,
                ifc_class="IfcSurfaceStyleShading",
                attributes={
                    "SurfaceColour": {"Name": None, "Red": red, "Green": green, "Blue": blue},
                    "Transparency": 0.0,
                },
            )
            self.styles[spec.key] = style
        return self.styles[spec.key]

    def _pset(self, entity, name: str, properties: dict) -> None:
        kinds = standard_property_types(name)
        properties = {
            key: [value] if kinds.get(key) == "P_ENUMERATEDVALUE" else value
            for key, value in properties.items()
        }
        pset = self.api.pset.add_pset(self.file, product=entity, name=name)
        self.api.pset.edit_pset(self.file, pset=pset, properties=properties)

    def _provenance(self, mesh: ElementMesh, prepared: PreparedMesh, record: MeshRecord | None) -> dict:
        f = self.file
        values: dict = {
            "ElementClass": mesh.class_name,
            "Instance": int(mesh.instance),
            "Closed": bool(prepared.closed),
        }
        if self.settings.point_cloud:
            values["Source"] = f.createIfcLabel(Path(self.settings.point_cloud).name)
        if record is not None and record.method:
            values["Method"] = f.createIfcLabel(record.method)
        if record is not None and record.mean_deviation is not None:
            values["MeanDeviation"] = f.createIfcLengthMeasure(float(record.mean_deviation))
        if record is not None and record.completion is not None:
            values["Completion"] = f.createIfcLabel(record.completion)
        if record is not None and record.surface_points is not None:
            values["SurfaceFromPoints"] = f.createIfcNormalisedRatioMeasure(float(record.surface_points))
        if record is not None and record.surface_design is not None:
            values["SurfaceFromDesign"] = f.createIfcNormalisedRatioMeasure(float(record.surface_design))
        if record is not None and record.ground_cut is not None:
            values["GroundCut"] = f.createIfcLabel(record.ground_cut)
        return values

    def _quantities(self, entity, spec: ElementClass, prepared: PreparedMesh) -> None:
        """Qto sets that apply to the IFC class, filled with what the mesh gives."""
        import ifcopenshell.util.pset

        measured: dict[str, float] = {
            "GrossSurfaceArea": prepared.area,
            "NetSurfaceArea": prepared.area,
            "OuterSurfaceArea": prepared.area,
            "Length": prepared.length,
        }
        if prepared.volume is not None:
            measured["GrossVolume"] = prepared.volume
            measured["NetVolume"] = prepared.volume
        templates = ifcopenshell.util.pset.get_template("IFC4X3")
        names = templates.get_applicable_names(
            spec.ifc_class, predefined_type=spec.predefined_type or "", qto_only=True
        )
        for name in sorted(names):
            template = templates.get_by_name(name)
            known = {prop.Name for prop in template.HasPropertyTemplates}
            values = {key: value for key, value in measured.items() if key in known}
            if not values:
                continue
            qto = self.api.pset.add_qto(self.file, product=entity, name=name)
            self.api.pset.edit_qto(self.file, qto=qto, properties=values)
            qto.MethodOfMeasurement = "BaseQuantities"

    # --- materials, documents, GlobalIds ----------------------------------------------------

    def finish(self) -> None:
        for key in sorted(self.by_class):
            spec = self.ontology.element(key)
            self._type(spec)
            if spec.material is None:
                continue
            material = self._material(spec)
            self.api.material.assign_material(
                self.file, products=self.by_class[key], type="IfcMaterial", material=material
            )
        self._classification()
        self._spatial_extents()
        bridge = self._bridge()
        if self.settings.point_cloud:
            self._document(bridge, "point-cloud", "Source point cloud", self._location(self.settings.point_cloud))
        if self.settings.report:
            self._document(bridge, "report", "Reconstruction report", self._location(self.settings.report))
        self._stable_guids()

    # --- types, classification ----------------------------------------------------------------

    def _type(self, spec: ElementClass) -> None:
        """One type object per class (IfcBearingType for IfcBearing ...) carrying the
        PredefinedType (ElementType for USERDEFINED), the class's names and its standard
        property sets; every element of the class is typed by it (IfcRelDefinesByType),
        and so loses its own PredefinedType (IFC's Object Predefined Type concept)."""
        import ifcopenshell.api.type
        import ifcopenshell.util.pset

        from bridgetwin.model.ontology import predefined_values

        type_class = f"{spec.ifc_class}Type"
        predefined = spec.predefined_type if spec.predefined_type in predefined_values(type_class) else None
        entity = self.api.root.create_entity(
            self.file, ifc_class=type_class, predefined_type=predefined or "NOTDEFINED", name=spec.name_in(self.language)
        )
        if predefined == "USERDEFINED" or (predefined is None and spec.object_type):
            entity.PredefinedType = "USERDEFINED"
            entity.ElementType = spec.object_type or spec.predefined_type
        self.guid_keys[entity.id()] = f"type/{spec.key}"
        self.api.project.assign_declaration(self.file, definitions=[entity], relating_context=self.project)
        templates = ifcopenshell.util.pset.get_template("IFC4X3")
        on_type = set(templates.get_applicable_names(type_class, predefined_type=entity.PredefinedType or ""))
        for pset in spec.property_sets:
            target = [entity] if pset.name in on_type or not pset.name.startswith("Pset_") else self.by_class[spec.key]
            for product in target:
                self._pset(product, pset.name, pset.as_dict())
        self._pset(entity, NAMES_PSET, {language: name for language, name in sorted(spec.names().items())})
        ifcopenshell.api.type.assign_type(
            self.file, related_objects=self.by_class[spec.key], relating_type=entity, should_map_representations=False
        )
        self.types[spec.key] = entity

    def _classification(self) -> None:
        """The KUBA classification: one IfcClassificationReference per element class
        (Identification: its KUBA code where the ontology records one; Name: its KUBA
        name in the model's language; Description: its names in every language),
        associated with every element of the class."""
        import ifcopenshell.api.classification
        import ifcopenshell.guid

        if not self.by_class:
            return
        f = self.file
        system = ifcopenshell.api.classification.add_classification(f, classification=KUBA["name"])
        system.Source, system.Edition, system.Description = KUBA["source"], KUBA["edition"], KUBA["description"]
        for key in sorted(self.by_class):
            spec = self.ontology.element(key)
            names = spec.names()
            entry = self.ontology.kuba_entry(spec.kuba_code) if spec.kuba_code else None
            if entry is not None:
                names.update(dict(entry.labels))
            # created here, not with classification.add_reference: that api reuses any
            # reference of the same Identification, and classes without a code share None
            reference = f.createIfcClassificationReference(
                Identification=spec.kuba_code,
                Name=names.get(self.language, spec.kuba_name),
                Description="; ".join(f"{lang}: {text}" for lang, text in sorted(names.items())),
                ReferencedSource=system,
            )
            f.createIfcRelAssociatesClassification(
                GlobalId=ifcopenshell.guid.new(), RelatedObjects=self.by_class[key], RelatingClassification=reference
            )

    # --- the bridge and its parts -------------------------------------------------------------

    def _spatial_extents(self) -> None:
        """On the bridge and every part: BridgeTwin_Extent (element count, length, width,
        height, volume; stations when there is an alignment) of the elements it holds,
        directly or through its parts, and the standard quantities that apply (e.g.
        Qto_FacilityPartBaseQuantities on a bridge part)."""
        import ifcopenshell.util.pset

        templates = ifcopenshell.util.pset.get_template("IFC4X3")
        for node in self.ontology.nodes:
            entity = self.nodes[node.key]
            if entity.is_a("IfcSite"):
                continue
            keys = self._held(node)
            elements = [e for key in keys for e in self.contained_elements(key)]
            if not elements:
                continue
            values = self._extent(elements)
            self._pset(entity, EXTENT_PSET, values)
            names = templates.get_applicable_names(node.ifc_class, predefined_type=node.predefined_type or "", qto_only=True)
            for name in sorted(names):
                template = templates.get_by_name(name)
                known = {prop.Name for prop in template.HasPropertyTemplates}
                quantities = {k: v for k, v in values.items() if k in known and isinstance(v, float) and k != "Area"}
                if name == BODY_QTO or not quantities:
                    continue
                qto = self.api.pset.add_qto(self.file, product=entity, name=name)
                self.api.pset.edit_qto(self.file, qto=qto, properties=quantities)

    def _held(self, node: SpatialNode) -> list[str]:
        keys, frontier = [], [node.key]
        while frontier:
            key = frontier.pop()
            keys.append(key)
            frontier.extend(child.key for child in self.ontology.children(key))
        return keys

    def contained_elements(self, node_key: str) -> list[tuple[ElementMesh, PreparedMesh]]:
        return self.contained.get(node_key, [])

    def _extent(self, elements: list[tuple[ElementMesh, PreparedMesh]]) -> dict:
        """Extent of ``elements`` in the axis frame (station, offset, height) when there
        is an alignment, else in the local frame's axes."""
        world = np.concatenate([shape.vertices for _, shape in elements])
        values: dict = {"ElementCount": len(elements)}
        if self.frame is not None:
            sth = self.frame.to_sth(world)
            low, high = sth.min(axis=0), sth.max(axis=0)
            start = self.layout.start_station
            values["StationStart"] = self.file.createIfcLengthMeasure(float(low[0] + start))
            values["StationEnd"] = self.file.createIfcLengthMeasure(float(high[0] + start))
        else:
            low, high = world.min(axis=0), world.max(axis=0)
        heights = world[:, 2]
        values["Length"] = float(high[0] - low[0])
        values["Width"] = float(high[1] - low[1])
        values["Height"] = float(heights.max() - heights.min())
        volumes = [shape.volume for _, shape in elements]
        if all(v is not None for v in volumes):
            values["Volume"] = float(sum(volumes))
        return values

    def _location(self, location: str) -> str:
        """A document location as written: a URI stays as it is; a path becomes a
        relative URI reference from the IFC file's folder (``document_base``), so the
        link survives moving the project folder."""
        import os
        import urllib.parse

        if "://" in location or location.startswith("urn:"):
            return location
        path = Path(location)
        if path.is_absolute() and self.settings.document_base is not None:
            try:
                path = Path(os.path.relpath(path, Path(self.settings.document_base).resolve()))
            except ValueError:  # another drive (Windows): keep the path
                return urllib.parse.quote(path.as_posix(), safe="/:")
        if path.is_absolute():
            return path.as_uri()
        return urllib.parse.quote(path.as_posix(), safe="/")

    def _material(self, spec: ElementClass):
        if spec.material not in self.materials:
            self.materials[spec.material] = self.api.material.add_material(
                self.file, name=spec.material, category=spec.material_category
            )
        return self.materials[spec.material]

    def _bridge(self):
        bridges = [e for e in self.nodes.values() if e.is_a("IfcBridge")]
        return bridges[0] if bridges else self.nodes[self.ontology.root.key]

    def _document(self, product, identification: str, name: str, location: str) -> None:
        api, f = self.api, self.file
        information = api.document.add_information(f)
        api.document.edit_information(
            f, information=information,
            attributes={"Identification": identification, "Name": name, "Location": location},
        )
        reference = api.document.add_reference(f, information=information)
        # IfcDocumentReference.WR1: the name lives on the information, not on the reference
        api.document.edit_reference(
            f, reference=reference, attributes={"Identification": identification, "Location": location}
        )
        api.document.assign_document(f, products=[product], document=reference)

    def _stable_guids(self) -> None:
        """Replace every random GlobalId: named entities by what they are, the rest by
        their type and their order of creation (deterministic for the same input)."""
        counters: dict[str, int] = {}
        project = self.settings.project_name
        for entity in sorted(self.file.by_type("IfcRoot"), key=lambda e: e.id()):
            key = self.guid_keys.get(entity.id())
            if key is None:
                kind = entity.is_a()
                counters[kind] = counters.get(kind, 0) + 1
                key = f"{kind}/{counters[kind]}"
            entity.GlobalId = stable_guid(project, key)
