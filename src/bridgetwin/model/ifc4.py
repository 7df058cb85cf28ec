"""IFC 4.3 -> IFC4 for analysis software that reads only IFC4 (the paper's SCIA Engineer).

The conversion follows the table ``bridgetwin/data/ifc4/mapping.toml`` (explained in
docs/ifc4-mapping.md) and is done in two steps:

1. in a copy of the IFC4X3 model, every entity IFC4 lacks is reassigned to its IFC4
   equivalent (IfcBridge -> IfcBuilding, IfcBridgePart -> IfcBuildingStorey, IfcBearing ->
   IfcBuildingElementProxy ...), enumeration values IFC4 lacks become USERDEFINED with the
   old value in ObjectType, standard property sets IFC4 does not know are renamed, geometry
   IFC4 cannot express is tessellated and semantics without an IFC4 carrier are dropped;
2. IfcOpenShell's schema migrator (``ifcopenshell.util.schema.Migrator``) copies every
   entity into a new IFC4 file, attribute by attribute.

What a class change loses is kept in the property set ``BridgeTwin_IFC4X3`` (original
entity and PredefinedType) of the object.

Example::

    import ifcopenshell
    from bridgetwin.model.ifc4 import to_ifc4
    ifc4, summary = to_ifc4(ifcopenshell.open("bridge.ifc"))
    ifc4.write("bridge-ifc4.ifc")
"""

from __future__ import annotations

import contextlib
import io
import tomllib
from dataclasses import dataclass, field
from functools import cache
from importlib import resources
from pathlib import Path

import numpy as np

from bridgetwin.core.errors import InputFileError, ModelError, describe_error

ORIGIN_PSET = "BridgeTwin_IFC4X3"
TARGET = "IFC4"


@dataclass(frozen=True)
class EntityMapping:
    """Where one IFC4X3-only entity goes in IFC4.

    source : IFC4X3 entity name
    target : IFC4 entity name
    predefined : PredefinedType to set on the target, or None to carry the old one over
    """

    source: str
    target: str
    predefined: str | None = None


@dataclass(frozen=True)
class Ifc4Mapping:
    """The conversion table (``data/ifc4/mapping.toml``).

    entities : IFC4X3 entity -> mapping
    tessellate : geometry entities evaluated to triangles or polylines
    drop : entities left out
    pset_prefix : replaces "Pset_" / "Qto_" of standard sets IFC4 does not define
    """

    entities: dict[str, EntityMapping]
    tessellate: frozenset[str]
    drop: frozenset[str]
    pset_prefix: str
    source: str = ""


@dataclass
class Ifc4Summary:
    """What :func:`to_ifc4` changed, for the CLI and the report.

    reassigned : "IfcBridge -> IfcBuilding" -> count
    enumerations : "IfcColumn.PIERSTEM" -> count (became USERDEFINED)
    renamed_sets : "Pset_PavementCommon -> BridgeTwin_PavementCommon" -> count
    tessellated : products whose geometry was evaluated
    dropped : entity name -> count
    """

    reassigned: dict[str, int] = field(default_factory=dict)
    enumerations: dict[str, int] = field(default_factory=dict)
    renamed_sets: dict[str, int] = field(default_factory=dict)
    tessellated: list[str] = field(default_factory=list)
    dropped: dict[str, int] = field(default_factory=dict)


def mapping_path() -> Path:
    """Path of the shipped table ``bridgetwin/data/ifc4/mapping.toml``."""
    return Path(str(resources.files("bridgetwin") / "data" / "ifc4" / "mapping.toml"))


@cache
def load_mapping(path: str | None = None) -> Ifc4Mapping:
    """Read the conversion table; ``None`` reads the shipped one."""
    path = mapping_path() if path is None else Path(path)
    try:
        table = tomllib.loads(path.read_text(encoding="utf-8"))
    except (OSError, tomllib.TOMLDecodeError) as error:
        raise ModelError(f"{path}: cannot read the IFC4 mapping table ({error})") from None
    entities = {}
    for source, value in table.get("entities", {}).items():
        if isinstance(value, str):
            entities[source] = EntityMapping(source, value)
        else:
            entities[source] = EntityMapping(source, value["class"], value.get("predefined"))
    return Ifc4Mapping(
        entities=entities,
        tessellate=frozenset(table.get("tessellate", {}).get("entities", ())),
        drop=frozenset(table.get("drop", {}).get("entities", ())),
        pset_prefix=table.get("property_sets", {}).get("prefix", "BridgeTwin_"),
        source=str(path),
    )


@cache
def _schema(name: str):
    import ifcopenshell.ifcopenshell_wrapper as wrapper

    return wrapper.schema_by_name(name)


def _has_entity(schema_name: str, name: str) -> bool:
    try:
        _schema(schema_name).declaration_by_name(name)
    except RuntimeError:
        return False
    return True


def enumeration_items(schema_name: str, entity: str, attribute: str = "PredefinedType") -> tuple[str, ...]:
    """The values of enumeration attribute ``attribute`` of ``entity`` in ``schema_name``;
    () when the entity has no such attribute."""
    try:
        declaration = _schema(schema_name).declaration_by_name(entity)
    except RuntimeError:
        return ()
    if not hasattr(declaration, "all_attributes"):
        return ()
    for item in declaration.all_attributes():
        if item.name() == attribute:
            kind = item.type_of_attribute()
            while hasattr(kind, "declared_type"):
                kind = kind.declared_type()
            return tuple(kind.enumeration_items()) if hasattr(kind, "enumeration_items") else ()
    return ()


def to_ifc4(model, mapping: Ifc4Mapping | None = None):
    """An IFC4 copy of the IFC4X3 ``model`` (which is left unchanged) and a summary.

    Raises ModelError when the model is not IFC4X3 or holds an entity that neither IFC4
    nor the mapping table knows (the message names it and the table).
    """
    import ifcopenshell
    import ifcopenshell.util.schema

    mapping = mapping or load_mapping()
    if not model.schema_identifier.startswith("IFC4X3"):
        raise ModelError(f"export ifc4: the model is {model.schema_identifier}, expected an IFC4X3 model")
    source = ifcopenshell.file.from_string(model.to_string())
    summary = Ifc4Summary()
    origins = _prepare(source, mapping, summary)
    target = ifcopenshell.file(schema=TARGET)
    migrator = ifcopenshell.util.schema.Migrator()
    with contextlib.redirect_stdout(io.StringIO()):  # the migrator prints every attribute it skips
        migrator.preprocess(source, target)
        for entity in source:
            migrator.migrate(entity, target)
    _record_origins(target, migrator, origins)
    target.header.file_name.name = model.header.file_name.name
    return target, summary


def export_ifc4_file(source: str | Path, output: str | Path, analytical: bool = True):
    """Read the IFC4X3 model ``source``, add its analytical model (unless it has one or
    ``analytical`` is False), convert it to IFC4 and write ``output`` atomically.

    Returns (output path, :class:`Ifc4Summary`, analytical model or None).
    """
    import ifcopenshell

    from bridgetwin.model.objects import write_ifc

    source = Path(source)
    if not source.is_file():
        raise InputFileError(f"{source}: IFC model not found; give the bridge.ifc of `bridgetwin build`")
    try:
        model = ifcopenshell.open(str(source))
    except (ifcopenshell.Error, RuntimeError, OSError) as error:
        raise InputFileError(
            f"{source}: not a readable IFC file ({describe_error(error)}); give the bridge.ifc of `bridgetwin build`"
        ) from None
    built = None
    if analytical and not model.by_type("IfcStructuralAnalysisModel"):
        from bridgetwin.structural.objects import derive_from_ifc
        from bridgetwin.structural.ifc import write_analytical_model

        built = derive_from_ifc(model, source=str(source))
        write_analytical_model(model, built)
    ifc4, summary = to_ifc4(model)
    return write_ifc(ifc4, output), summary, built


# --- step 1: prepare the IFC4X3 copy ------------------------------------------------------


def _prepare(f, mapping: Ifc4Mapping, summary: Ifc4Summary) -> dict[int, tuple[str, str | None]]:
    """Change ``f`` (IFC4X3) so that every entity in it exists in IFC4. Returns
    entity id -> (original class, original PredefinedType) of the objects reassigned."""
    import ifcopenshell.util.schema

    _tessellate(f, mapping, summary)
    _drop(f, mapping, summary)
    origins: dict[int, tuple[str, str | None]] = {}
    for entity in list(f):
        name = entity.is_a()
        if _has_entity(TARGET, name):
            continue
        rule = mapping.entities.get(name)
        if rule is None:
            raise ModelError(
                f"export ifc4: #{entity.id()} {name} has no IFC4 equivalent in {mapping.source}; "
                "add it to [entities], [tessellate] or [drop]"
            )
        predefined = getattr(entity, "PredefinedType", None) if hasattr(entity, "PredefinedType") else None
        object_type = _type_name(entity)
        new = ifcopenshell.util.schema.reassign_class(f, entity, rule.target)
        key = f"{name} -> {rule.target}"
        summary.reassigned[key] = summary.reassigned.get(key, 0) + 1
        if new.is_a("IfcObjectDefinition"):
            origins[new.id()] = (name, predefined)
            object_type = _class_type_name(name, predefined, object_type)
            if rule.predefined is None:
                predefined = "USERDEFINED"
        _set_predefined(new, rule.predefined or predefined, object_type, summary, name)
    for entity in f.by_type("IfcObjectDefinition"):
        predefined = getattr(entity, "PredefinedType", None) if hasattr(entity, "PredefinedType") else None
        if predefined is not None and entity.id() not in origins:
            _set_predefined(entity, predefined, _type_name(entity), summary, entity.is_a())
    _rename_sets(f, mapping, summary)
    return origins


def _class_type_name(name: str, predefined: str | None, object_type: str | None) -> str:
    """The type name an object keeps when its class changes: "BEARING" for an IfcBearing,
    "PAVEMENT (FLEXIBLE)" for a flexible IfcPavement, "KERB (my type)" for a user type."""
    kind = name.removeprefix("Ifc").removesuffix("Type").upper()
    detail = object_type if predefined in (None, "NOTDEFINED", "USERDEFINED") else predefined
    return f"{kind} ({detail})" if detail else kind


def _type_name(entity) -> str | None:
    for attribute in ("ObjectType", "ElementType"):
        if hasattr(entity, attribute):
            return getattr(entity, attribute)
    return None


def _set_predefined(entity, value: str | None, object_type: str | None, summary: Ifc4Summary, source: str) -> None:
    """Set PredefinedType to ``value`` if IFC4 has it, else USERDEFINED with the value as
    the object's type name (ObjectType, or ElementType on types). An entity without
    PredefinedType in IFC4 (IfcBuilding ...) keeps the value, or ``object_type``, as ObjectType."""
    attribute = "ElementType" if entity.is_a("IfcTypeObject") else "ObjectType"
    has_name = hasattr(entity, attribute)
    if not hasattr(entity, "PredefinedType"):
        name = object_type if value in (None, "NOTDEFINED", "USERDEFINED") else value
        if name and has_name:
            setattr(entity, attribute, name)
        return
    allowed = enumeration_items(TARGET, entity.is_a())
    if value is None or (value in allowed and value != "USERDEFINED"):
        if value is not None and entity.PredefinedType != value:
            entity.PredefinedType = value
        return
    entity.PredefinedType = "USERDEFINED"
    if has_name:
        setattr(entity, attribute, object_type if value == "USERDEFINED" and object_type else value)
    if value != "USERDEFINED":
        key = f"{source}.{value}"
        summary.enumerations[key] = summary.enumerations.get(key, 0) + 1


def _rename_sets(f, mapping: Ifc4Mapping, summary: Ifc4Summary) -> None:
    """Standard set names IFC4 does not define for the (new) class get the table's prefix."""
    import ifcopenshell.util.pset

    templates = ifcopenshell.util.pset.get_template("IFC4")
    for definition in f.by_type("IfcPropertySetDefinition"):
        name = getattr(definition, "Name", None) or ""
        if not name.startswith(("Pset_", "Qto_")):
            continue
        products = [
            related
            for rel in getattr(definition, "DefinesOccurrence", ()) or ()
            for related in rel.RelatedObjects
        ]
        products += list(getattr(definition, "DefinesType", ()) or ())
        known = templates.get_by_name(name) is not None
        applies = known and all(
            name in templates.get_applicable_names(p.is_a(), predefined_type=_predefined(p)) for p in products
        )
        if applies:
            continue
        new = mapping.pset_prefix + name.split("_", 1)[1]
        definition.Name = new
        key = f"{name} -> {new}"
        summary.renamed_sets[key] = summary.renamed_sets.get(key, 0) + 1


def _predefined(entity) -> str:
    value = getattr(entity, "PredefinedType", None) if hasattr(entity, "PredefinedType") else None
    return value or ""


def _drop(f, mapping: Ifc4Mapping, summary: Ifc4Summary) -> None:
    """Remove the entities the table drops, with the relations that only exist for them."""
    for name in sorted(mapping.drop):
        try:
            entities = f.by_type(name, include_subtypes=False)
        except RuntimeError:
            continue
        for entity in entities:
            for inverse in f.get_inverse(entity):
                if inverse.is_a("IfcRelNests") or inverse.is_a("IfcRelAggregates"):
                    related = [e for e in inverse.RelatedObjects if e != entity]
                    if related:
                        inverse.RelatedObjects = related
                    else:
                        f.remove(inverse)
            f.remove(entity)
            summary.dropped[name] = summary.dropped.get(name, 0) + 1


def _tessellate(f, mapping: Ifc4Mapping, summary: Ifc4Summary) -> None:
    """Representation items whose geometry uses an entity IFC4 lacks are evaluated by
    IfcOpenShell: a surface or solid becomes a closed IfcTriangulatedFaceSet, a curve (an
    alignment's axis or footprint) an IfcPolyline; a linear placement becomes a local
    placement with the same matrix."""
    import ifcopenshell.util.element
    import ifcopenshell.util.placement

    needs = set()
    for name in mapping.tessellate:
        try:
            needs.update(f.by_type(name, include_subtypes=False))
        except RuntimeError:
            continue
    if not needs:
        return
    for product in f.by_type("IfcProduct"):
        changed = False
        for representation in (product.Representation.Representations if product.Representation else ()):
            items = []
            for item in representation.Items:
                if needs & set(f.traverse(item)):
                    items.append(_evaluated(f, product, item, representation))
                    changed = True
                else:
                    items.append(item)
            if changed:
                old = [i for i in representation.Items if i not in items]
                representation.Items = items
                if representation.RepresentationType not in ("Curve2D", "Curve3D"):
                    representation.RepresentationType = "Tessellation"
                for item in old:
                    ifcopenshell.util.element.remove_deep2(f, item)
        placement = product.ObjectPlacement
        if placement is not None and needs & set(f.traverse(placement)):
            from bridgetwin.model.alignment import quiet_kernel

            with quiet_kernel():
                matrix = ifcopenshell.util.placement.get_local_placement(placement)
            product.ObjectPlacement = f.createIfcLocalPlacement(None, _axis_placement(f, matrix))
            changed = True
        if changed:
            summary.tessellated.append(f"#{product.id()} {product.is_a()}")
    for entity in needs:
        with contextlib.suppress(RuntimeError):
            if f.get_total_inverses(entity) == 0:
                ifcopenshell.util.element.remove_deep2(f, entity)


def _axis_placement(f, matrix: np.ndarray):
    return f.createIfcAxis2Placement3D(
        f.createIfcCartesianPoint(tuple(float(v) for v in matrix[:3, 3])),
        f.createIfcDirection(tuple(float(v) for v in matrix[:3, 2])),
        f.createIfcDirection(tuple(float(v) for v in matrix[:3, 0])),
    )


def _evaluated(f, product, item, representation):
    """``item`` evaluated by IfcOpenShell (in the product's own coordinates)."""
    import ifcopenshell.geom

    settings = ifcopenshell.geom.settings()
    try:
        shape = ifcopenshell.geom.create_shape(settings, item)
    except RuntimeError as error:
        raise ModelError(
            f"export ifc4: #{product.id()} {product.is_a()} '{product.Name}': its IFC4X3 geometry "
            f"#{item.id()} {item.is_a()} cannot be evaluated ({error}); remove it or give it a tessellated body"
        ) from None
    verts = np.asarray(shape.verts, dtype=float).reshape(-1, 3)
    faces = np.asarray(shape.faces, dtype=int).reshape(-1, 3)
    edges = np.asarray(shape.edges, dtype=int).reshape(-1, 2)
    if len(faces):
        points = f.createIfcCartesianPointList3D(verts.tolist())
        return f.createIfcTriangulatedFaceSet(Coordinates=points, Closed=True, CoordIndex=(faces + 1).tolist())
    order = [int(edges[0, 0])] + [int(e) for e in edges[:, 1]] if len(edges) else list(range(len(verts)))
    flat = representation.RepresentationType == "Curve2D"
    points = [f.createIfcCartesianPoint(tuple(float(v) for v in (verts[i, :2] if flat else verts[i]))) for i in order]
    return f.createIfcPolyline(points)


# --- step 2: after the migration ----------------------------------------------------------


def _record_origins(target, migrator, origins: dict[int, tuple[str, str | None]]) -> None:
    """The property set BridgeTwin_IFC4X3 (OriginalEntity, OriginalPredefinedType) on every
    object whose class changed."""
    import ifcopenshell.api.pset

    for old_id, (entity, predefined) in sorted(origins.items()):
        new_id = migrator.migrated_ids.get(old_id)
        if new_id is None:
            continue
        product = target.by_id(new_id)
        if not product.is_a("IfcObject") and not product.is_a("IfcTypeObject"):
            continue
        values = {"OriginalEntity": entity}
        if predefined is not None:
            values["OriginalPredefinedType"] = predefined
        pset = ifcopenshell.api.pset.add_pset(target, product=product, name=ORIGIN_PSET)
        ifcopenshell.api.pset.edit_pset(target, pset=pset, properties=values)
