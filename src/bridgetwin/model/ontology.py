"""The bridge ontology: OWL 2 (Turtle) read with rdflib into frozen dataclasses.

The ontology says how a bridge model is organised (site -> bridge -> bridge parts), which
IFC class, predefined type, KUBA name (and code, from its KUBA catalogue), names in other
languages (rdfs:label@de/@fr/@it/@en), material, colour and property sets every element
class gets, and which spatial element contains it. The default is
``bridgetwin/data/ontology/bridge.ttl``; see that file for the vocabulary.

Loading checks the ontology against the IFC4X3_ADD2 schema and the IFC property set
templates; every :class:`OntologyError` names the file and the offending triple
(subject predicate object) and says what to change.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache
from importlib import resources
from pathlib import Path
from typing import Any

from bridgetwin.core.errors import OntologyError

NAMESPACE = "https://bridgetwin.org/ontology#"
#: values of ``bt:shape``: what segment and mesh need to know of a class's form
SHAPES = ("along", "across", "vertical", "small", "free")
SCHEMA = "IFC4X3_ADD2"
USERDEFINED = "USERDEFINED"
NOTDEFINED = "NOTDEFINED"


# Which spatial element may aggregate which (after the IFC 4.3 spatial composition table
# that buildingSMART's rule SPS002 checks); entities not listed are not checked.
SPATIAL_PARENTS: dict[str, frozenset[str]] = {
    "IfcSite": frozenset({"IfcSite"}),
    "IfcBridge": frozenset({"IfcSite", "IfcBridge"}),
    "IfcBridgePart": frozenset({"IfcBridge", "IfcBridgePart"}),
    "IfcRoad": frozenset({"IfcSite", "IfcRoad"}),
    "IfcRoadPart": frozenset({"IfcRoad", "IfcRoadPart"}),
    "IfcRailway": frozenset({"IfcSite", "IfcRailway"}),
    "IfcRailwayPart": frozenset({"IfcRailway", "IfcRailwayPart"}),
    "IfcFacility": frozenset({"IfcSite", "IfcFacility"}),
    "IfcFacilityPart": frozenset({"IfcFacility", "IfcFacilityPart"}),
    "IfcBuilding": frozenset({"IfcSite", "IfcBuilding"}),
    "IfcBuildingStorey": frozenset({"IfcBuilding", "IfcBuildingStorey"}),
}


def default_ontology_path() -> Path:
    """Path of the ontology shipped with bridgetwin (``data/ontology/bridge.ttl``)."""
    return Path(str(resources.files("bridgetwin") / "data" / "ontology" / "bridge.ttl"))


@dataclass(frozen=True)
class PropertySetSpec:
    """A property set written on every element of a class.

    name : property set name, e.g. "Pset_ColumnCommon"
    properties : (property name, value) pairs; values are bool, int, float or str
    """

    name: str
    properties: tuple[tuple[str, Any], ...]

    def as_dict(self) -> dict[str, Any]:
        """The properties as a name -> value dict."""
        return dict(self.properties)


@dataclass(frozen=True)
class SpatialNode:
    """One node of the spatial structure.

    key : local name in the ontology, e.g. "Substructure"
    ifc_class : e.g. "IfcBridgePart"
    predefined_type : enumeration value, or None when the entity has none / it is unset
    object_type : type name the enumeration lacks (predefined_type is then USERDEFINED)
    name : KUBA name, e.g. "Unterbau"
    parent : key of the node it is part of; None for the root (the site)
    usage_type : IfcFacilityPart UsageType (e.g. "VERTICAL"), None for other entities
    labels : (language, name) pairs from rdfs:label, e.g. (("de", "Unterbau"), ("en", "Substructure"))
    property_sets : property sets written on the spatial element
    """

    key: str
    ifc_class: str
    predefined_type: str | None
    object_type: str | None
    name: str
    parent: str | None
    usage_type: str | None = None
    labels: tuple[tuple[str, str], ...] = ()
    property_sets: tuple["PropertySetSpec", ...] = ()

    def name_in(self, language: str) -> str:
        """The node's name in ``language`` (its rdfs:label), else its KUBA name."""
        return dict(self.labels).get(language, self.name)


@dataclass(frozen=True)
class ElementClass:
    """How every element of one class is written.

    key : class name used in labels and mesh files, e.g. "pier"
    concept : local name in the ontology, e.g. "Pier"
    ifc_class : e.g. "IfcColumn"
    predefined_type : enumeration value, e.g. "PIERSTEM" (USERDEFINED with object_type)
    object_type : type name the enumeration lacks, e.g. "ROADDIVIDER", else None
    name_pattern : KUBA name, "{n}" replaced by the instance number, e.g. "Pfeiler {n}"
    container : key of the containing :class:`SpatialNode`
    material : material name, or None
    material_category : IfcMaterial category, e.g. "concrete", or None
    colour : (3,) float RGB in [0, 1]
    property_sets : property sets written on each element
    structural_role : role in the analytical model (one of STRUCTURAL_ROLES), or None
    vertical_stiffness, restraint_stiffness, sliding_stiffness : bearings only, N/m
        (compression; a fixed or guided horizontal direction; a free one), or None
    carries_traffic : its width across the axis is the carriageway (traffic loads)
    structural : False for what is segmented but is no part of the bridge (ground,
        vegetation): no template is derived for it and no structural model uses it
    shape : how segment and mesh treat it (:data:`SHAPES`): "along" the axis, "across"
        the bridge, "vertical", "small" or "free"
    round : its section is a circle; stepped : an "across" section that never rises
        towards the span; on_ground : it stands on the ground, its labels stop there
    posted : an "along" element that may be rails or a beam on posts standing apart
    at_ends : it stands only at the ends of the bridge (an abutment, an approach slab)
    labels : (language, name) pairs from rdfs:label, e.g. (("de", "Pfeiler"), ("fr", "Pile"))
    kuba_code : the class's code in the KUBA element catalogue (``bt:kubaCode``), or None
    """

    key: str
    concept: str
    ifc_class: str
    predefined_type: str | None
    object_type: str | None
    name_pattern: str
    container: str
    material: str | None
    material_category: str | None
    colour: tuple[float, float, float]
    property_sets: tuple[PropertySetSpec, ...]
    structural_role: str | None = None
    vertical_stiffness: float | None = None
    restraint_stiffness: float | None = None
    sliding_stiffness: float | None = None
    carries_traffic: bool = False
    structural: bool = True
    shape: str = "free"
    round: bool = False
    stepped: bool = False
    on_ground: bool = False
    labels: tuple[tuple[str, str], ...] = ()
    posted: bool = False
    kuba_code: str | None = None
    at_ends: bool = False

    @property
    def kuba_name(self) -> str:
        """The KUBA name without the instance number, e.g. "Pfeiler"."""
        return " ".join(self.name_pattern.replace("{n}", "").split())

    def name_in(self, language: str) -> str:
        """The class's name in ``language`` (its rdfs:label), else its KUBA name."""
        return dict(self.labels).get(language, self.kuba_name)

    def names(self) -> dict[str, str]:
        """Language -> name of the class, every language the ontology has ("de" at least:
        the KUBA name)."""
        return {"de": self.kuba_name, **dict(self.labels)}

    def element_name(self, instance: int, language: str | None = None) -> str:
        """The name of instance ``instance``: the KUBA name ("Pfeiler 3") when
        ``language`` is None, else the class's name in that language ("Pier 3")."""
        if language is not None and language in dict(self.labels):
            return f"{self.name_in(language)} {int(instance)}"
        if "{n}" in self.name_pattern:
            return self.name_pattern.replace("{n}", str(int(instance)))
        return f"{self.name_pattern} {int(instance)}"


#: What an element class can be in the analytical model (``bt:structuralRole``).
STRUCTURAL_ROLES = ("deck", "column", "cap", "bearing", "support", "load")


@dataclass(frozen=True)
class StructuralMaterial:
    """Mechanical values of a material (a ``bt:StructuralMaterial``), SI units.

    name : the material name elements refer to with ``bt:material``
    youngs_modulus, shear_modulus : Pa, or None when the ontology gives none
    poisson_ratio : dimensionless, or None
    mass_density : kg/m3, or None
    """

    name: str
    youngs_modulus: float | None
    shear_modulus: float | None
    poisson_ratio: float | None
    mass_density: float | None


@dataclass(frozen=True)
class KubaEntry:
    """One element of the KUBA catalogue (a ``bt:KubaCatalogueEntry``).

    code : the catalogue code, e.g. "123"
    labels : (language, name) pairs from rdfs:label
    """

    code: str
    labels: tuple[tuple[str, str], ...] = ()


@dataclass(frozen=True)
class Ontology:
    """A checked bridge ontology.

    nodes : spatial nodes, parents before children
    elements : element classes, sorted by key
    source : the file it was read from, for messages
    materials : structural materials, sorted by name
    """

    nodes: tuple[SpatialNode, ...]
    elements: tuple[ElementClass, ...]
    source: str
    materials: tuple[StructuralMaterial, ...] = ()
    kuba_catalogue: tuple[KubaEntry, ...] = ()

    def kuba_entry(self, code: str) -> "KubaEntry | None":
        """The catalogue entry of KUBA code ``code``, or None."""
        for entry in self.kuba_catalogue:
            if entry.code == code:
                return entry
        return None

    def material(self, name: str) -> StructuralMaterial | None:
        """The structural material called ``name`` (``bt:name``), or None."""
        for material in self.materials:
            if material.name == name:
                return material
        return None

    @property
    def root(self) -> SpatialNode:
        """The root node (the site)."""
        return self.nodes[0]

    def node(self, key: str) -> SpatialNode:
        """The spatial node ``key``."""
        for node in self.nodes:
            if node.key == key:
                return node
        raise OntologyError(f"{self.source}: no spatial element '{key}'")

    def children(self, key: str) -> tuple[SpatialNode, ...]:
        """The nodes directly part of node ``key``, in ontology order."""
        return tuple(node for node in self.nodes if node.parent == key)

    def element(self, key: str) -> ElementClass:
        """The element class ``key`` (e.g. "pier"); OntologyError if unknown."""
        for element in self.elements:
            if element.key == key:
                return element
        known = ", ".join(e.key for e in self.elements)
        raise OntologyError(
            f"{self.source}: element class '{key}' is not in the ontology (known: {known}); "
            "add it as a bt:Element subclass with a bt:key"
        )

    def has_element(self, key: str) -> bool:
        """Whether element class ``key`` is described."""
        return any(element.key == key for element in self.elements)


def load_ontology(path: str | Path | None = None) -> Ontology:
    """Read and check an ontology; ``None`` loads the default one.

    Raises :class:`OntologyError` (naming the file and the offending triple) when the
    file is missing, is not Turtle, or describes an impossible structure.
    """
    path = default_ontology_path() if path is None else Path(path)
    if not path.is_file():
        raise OntologyError(f"{path}: ontology file not found; give an existing Turtle file")
    graph = _parse(path)
    reader = _Reader(graph, str(path))
    nodes = _read_nodes(reader)
    elements = _read_elements(reader, {node.key for node in nodes})
    catalogue = _read_catalogue(reader)
    _check_kuba_codes(reader, elements, catalogue)
    return Ontology(
        nodes=nodes, elements=elements, source=str(path), materials=_read_materials(reader), kuba_catalogue=catalogue
    )


def _labels(reader: "_Reader", subject) -> tuple[tuple[str, str], ...]:
    """(language, text) of every language-tagged rdfs:label of ``subject``, sorted; one per language."""
    found: dict[str, str] = {}
    for label in sorted(reader.graph.objects(subject, reader.rdfs.label), key=str):
        language = getattr(label, "language", None)
        if language is None:
            continue
        if language in found and found[language] != str(label):
            raise OntologyError(
                f"{reader.source}: {reader.short(subject)} has two rdfs:label@{language} "
                f"(\"{found[language]}\", \"{label}\"); keep one per language"
            )
        found[language] = str(label)
    return tuple(sorted(found.items()))


def _read_catalogue(reader: "_Reader") -> tuple[KubaEntry, ...]:
    entries = []
    seen: set[str] = set()
    for subject in sorted(reader.graph.subjects(reader.rdf.type, reader.ns["KubaCatalogueEntry"]), key=str):
        code = reader.text(subject, "code", required=True)
        if code in seen:
            raise reader.fail(subject, "code", f'"{code}"', "another catalogue entry has this code; codes are unique")
        seen.add(code)
        entries.append(KubaEntry(code=code, labels=_labels(reader, subject)))
    return tuple(sorted(entries, key=lambda e: e.code))


def _check_kuba_codes(reader: "_Reader", elements, catalogue: tuple[KubaEntry, ...]) -> None:
    codes = {entry.code for entry in catalogue}
    for element in elements:
        if element.kuba_code is not None and element.kuba_code not in codes:
            known = ", ".join(sorted(codes)) or "none"
            raise OntologyError(
                f"{reader.source}: triple 'bt:{element.concept} bt:kubaCode \"{element.kuba_code}\"': "
                f"the KUBA catalogue of the ontology has no code {element.kuba_code} (known: {known}); "
                "correct the code or add a bt:KubaCatalogueEntry with this bt:code"
            )


# --- parsing ------------------------------------------------------------------------------


def _parse(path: Path):
    import rdflib

    graph = rdflib.Graph()
    try:
        graph.parse(path, format="turtle")
    except Exception as error:  # rdflib raises several parser error types
        message = str(error).splitlines()[0] if str(error) else type(error).__name__
        raise OntologyError(f"{path}: not valid Turtle ({message}); fix the syntax") from None
    return graph


class _Reader:
    """Typed access to the ontology graph, with messages that name the triple."""

    def __init__(self, graph, source: str) -> None:
        import rdflib

        self.graph = graph
        self.source = source
        self.ns = rdflib.Namespace(NAMESPACE)
        self.rdf = rdflib.RDF
        self.rdfs = rdflib.RDFS

    def short(self, term) -> str:
        text = str(term)
        if text.startswith(NAMESPACE):
            return "bt:" + text[len(NAMESPACE):]
        if hasattr(term, "n3") and not text.startswith("http"):
            return term.n3()
        return f"<{text}>"

    def triple(self, subject, predicate: str, obj) -> str:
        obj_text = obj if type(obj) is str else self.short(obj)  # rdflib terms subclass str
        return f"'{self.short(subject)} bt:{predicate} {obj_text}'"

    def fail(self, subject, predicate: str, obj, what: str) -> OntologyError:
        return OntologyError(f"{self.source}: triple {self.triple(subject, predicate, obj)}: {what}")

    def values(self, subject, predicate: str) -> list:
        return sorted(self.graph.objects(subject, self.ns[predicate]), key=str)

    def one(self, subject, predicate: str, required: bool):
        values = self.values(subject, predicate)
        if len(values) > 1:
            raise self.fail(
                subject, predicate, values[1],
                f"{self.short(subject)} has {len(values)} values for bt:{predicate}; keep one",
            )
        if not values:
            if required:
                raise OntologyError(
                    f"{self.source}: {self.short(subject)} has no bt:{predicate}; add a triple "
                    f"'{self.short(subject)} bt:{predicate} ...'"
                )
            return None
        return values[0]

    def text(self, subject, predicate: str, required: bool = False) -> str | None:
        import rdflib

        value = self.one(subject, predicate, required)
        if value is None:
            return None
        if not isinstance(value, rdflib.Literal):
            raise self.fail(subject, predicate, value, "expected a string literal")
        return str(value)

    def subclasses(self, base: str) -> list:
        found = set(self.graph.subjects(self.rdfs.subClassOf, self.ns[base]))
        return sorted(found, key=str)

    def local(self, term) -> str:
        text = str(term)
        for separator in ("#", "/"):
            if separator in text:
                text = text.rsplit(separator, 1)[1]
        return text


def _read_nodes(reader: _Reader) -> tuple[SpatialNode, ...]:
    subjects = reader.subclasses("SpatialElement")
    if not subjects:
        raise OntologyError(
            f"{reader.source}: no spatial element; declare e.g. "
            "'bt:Site rdfs:subClassOf bt:SpatialElement'"
        )
    keys = {subject: reader.local(subject) for subject in subjects}
    raw = []
    for subject in subjects:
        ifc_class = reader.text(subject, "ifcClass", required=True)
        _check_entity(reader, subject, ifc_class, "IfcSpatialElement")
        predefined, object_type = _check_type(reader, subject, ifc_class)
        parent_term = reader.one(subject, "partOf", required=False)
        if parent_term is not None and parent_term not in keys:
            raise reader.fail(
                subject, "partOf", parent_term,
                "the object is not a spatial element; declare it 'rdfs:subClassOf bt:SpatialElement'",
            )
        raw.append(
            SpatialNode(
                key=keys[subject],
                ifc_class=ifc_class,
                predefined_type=predefined,
                object_type=object_type,
                name=reader.text(subject, "kubaName") or keys[subject],
                parent=None if parent_term is None else keys[parent_term],
                usage_type=_check_usage(reader, subject, ifc_class),
                labels=_labels(reader, subject),
                property_sets=_property_sets(reader, subject, ifc_class, predefined),
            )
        )
    return _order_tree(reader, raw, {keys[s]: s for s in subjects})


def _order_tree(reader: _Reader, raw: list[SpatialNode], terms: dict) -> tuple[SpatialNode, ...]:
    """Nodes parents-first; rejects cycles and more or less than one root."""
    by_key = {node.key: node for node in raw}
    for node in raw:
        seen = [node.key]
        current = node
        while current.parent is not None:
            if current.parent in seen:
                raise reader.fail(
                    terms[current.key], "partOf", terms[current.parent],
                    "closes a cycle in the spatial structure ("
                    + " -> ".join(seen + [current.parent]) + "); remove one bt:partOf",
                )
            seen.append(current.parent)
            current = by_key[current.parent]
    roots = [node for node in raw if node.parent is None]
    if len(roots) != 1:
        names = ", ".join(f"bt:{node.key}" for node in roots)
        raise OntologyError(
            f"{reader.source}: the spatial structure needs exactly one root (a spatial element "
            f"without bt:partOf), found {len(roots)}: {names}; add the missing bt:partOf triples"
        )
    if roots[0].ifc_class != "IfcSite":
        raise reader.fail(
            terms[roots[0].key], "ifcClass", f'"{roots[0].ifc_class}"',
            "the root of the spatial structure (the node without bt:partOf) must be an IfcSite",
        )
    for node in raw:
        allowed = SPATIAL_PARENTS.get(node.ifc_class)
        parent = by_key[node.parent].ifc_class if node.parent is not None else None
        if parent is not None and allowed is not None and parent not in allowed:
            raise reader.fail(
                terms[node.key], "partOf", terms[node.parent],
                f"an {node.ifc_class} cannot be part of an {parent} (IFC spatial composition "
                f"table); make it part of an {' or '.join(sorted(allowed))}",
            )
    ordered: list[SpatialNode] = []
    frontier = [roots[0]]
    while frontier:
        node = frontier.pop(0)
        ordered.append(node)
        frontier.extend(child for child in raw if child.parent == node.key)
    return tuple(ordered)


def _read_elements(reader: _Reader, node_keys: set[str]) -> tuple[ElementClass, ...]:
    elements = []
    keys_seen: dict[str, str] = {}
    for subject in reader.subclasses("Element"):
        concept = reader.local(subject)
        key = reader.text(subject, "key", required=True)
        if key in keys_seen:
            raise reader.fail(
                subject, "key", f'"{key}"',
                f"bt:{keys_seen[key]} already uses this key; element class keys must be unique",
            )
        keys_seen[key] = concept
        ifc_class = reader.text(subject, "ifcClass", required=True)
        _check_entity(reader, subject, ifc_class, "IfcElement")
        predefined, object_type = _check_type(reader, subject, ifc_class)
        container_term = reader.one(subject, "containedIn", required=False)
        if container_term is None:
            raise OntologyError(
                f"{reader.source}: element class {reader.short(subject)} has no place in the "
                f"spatial structure; add a triple '{reader.short(subject)} bt:containedIn "
                "bt:<spatial element>'"
            )
        container = reader.local(container_term)
        if container not in node_keys or not str(container_term).startswith(NAMESPACE):
            raise reader.fail(
                subject, "containedIn", container_term,
                "the object is not a spatial element of this ontology; "
                "name one declared 'rdfs:subClassOf bt:SpatialElement'",
            )
        elements.append(
            ElementClass(
                key=key,
                concept=concept,
                ifc_class=ifc_class,
                predefined_type=predefined,
                object_type=object_type,
                name_pattern=reader.text(subject, "kubaName") or concept,
                container=container,
                material=reader.text(subject, "material"),
                material_category=reader.text(subject, "materialCategory"),
                colour=_colour(reader, subject),
                property_sets=_property_sets(reader, subject, ifc_class, predefined),
                structural_role=_structural_role(reader, subject),
                vertical_stiffness=_number(reader, subject, "verticalStiffness"),
                restraint_stiffness=_number(reader, subject, "restraintStiffness"),
                sliding_stiffness=_number(reader, subject, "slidingStiffness"),
                carries_traffic=_flag(reader, subject, "carriesTraffic", default=False),
                structural=_flag(reader, subject, "structural", default=True),
                shape=_shape(reader, subject),
                round=_flag(reader, subject, "round", default=False),
                stepped=_flag(reader, subject, "stepped", default=False),
                on_ground=_flag(reader, subject, "onGround", default=False),
                posted=_flag(reader, subject, "posted", default=False),
                at_ends=_flag(reader, subject, "atEnds", default=False),
                labels=_labels(reader, subject),
                kuba_code=reader.text(subject, "kubaCode"),
            )
        )
    if not elements:
        raise OntologyError(
            f"{reader.source}: no element class; declare e.g. "
            "'bt:Pier rdfs:subClassOf bt:Element'"
        )
    return tuple(sorted(elements, key=lambda e: e.key))


def _structural_role(reader: _Reader, subject) -> str | None:
    role = reader.text(subject, "structuralRole")
    if role is not None and role not in STRUCTURAL_ROLES:
        raise reader.fail(
            subject, "structuralRole", f'"{role}"', f"not a structural role; use one of {', '.join(STRUCTURAL_ROLES)}"
        )
    return role


def _number(reader: _Reader, subject, predicate: str) -> float | None:
    """A non-negative finite number literal, or None when the triple is absent."""
    import math
    from decimal import Decimal

    import rdflib

    value = reader.one(subject, predicate, required=False)
    if value is None:
        return None
    number = value.toPython() if isinstance(value, rdflib.Literal) else None
    if isinstance(number, Decimal):
        number = float(number)
    if isinstance(number, bool) or not isinstance(number, (int, float)) or not math.isfinite(number) or number < 0:
        raise reader.fail(subject, predicate, value, "expected a non-negative number, e.g. 3.2e10")
    return float(number)


def _read_materials(reader: _Reader) -> tuple[StructuralMaterial, ...]:
    materials = []
    subjects = sorted(reader.graph.subjects(reader.rdf.type, reader.ns["StructuralMaterial"]), key=str)
    for subject in subjects:
        materials.append(
            StructuralMaterial(
                name=reader.text(subject, "name", required=True),
                youngs_modulus=_number(reader, subject, "youngsModulus"),
                shear_modulus=_number(reader, subject, "shearModulus"),
                poisson_ratio=_number(reader, subject, "poissonRatio"),
                mass_density=_number(reader, subject, "massDensity"),
            )
        )
    return tuple(sorted(materials, key=lambda m: m.name))


def _shape(reader: _Reader, subject) -> str:
    value = reader.text(subject, "shape") or "free"
    if value not in SHAPES:
        raise reader.fail(subject, "shape", f'"{value}"', f"the shape must be one of {', '.join(SHAPES)}")
    return value


def _flag(reader: _Reader, subject, predicate: str, default: bool) -> bool:
    value = reader.one(subject, predicate, required=False)
    if value is None:
        return default
    if str(value).lower() not in ("true", "false"):
        raise reader.fail(subject, predicate, value, "the object must be true or false")
    return str(value).lower() == "true"


def _colour(reader: _Reader, subject) -> tuple[float, float, float]:
    text = reader.text(subject, "colour")
    if text is None:
        return (0.7, 0.7, 0.7)
    try:
        values = tuple(float(part) for part in text.split())
    except ValueError:
        values = ()
    if len(values) != 3 or not all(0.0 <= v <= 1.0 for v in values):
        raise reader.fail(
            subject, "colour", f'"{text}"', "expected three numbers in [0, 1], e.g. \"0.7 0.7 0.7\""
        )
    return values  # type: ignore[return-value]


def _property_sets(reader: _Reader, subject, ifc_class: str, predefined: str | None):
    import rdflib

    specs = []
    for pset in reader.values(subject, "propertySet"):
        name = reader.text(pset, "name", required=True)
        properties = []
        for prop in reader.values(pset, "property"):
            prop_name = reader.text(prop, "name", required=True)
            value = reader.one(prop, "value", required=True)
            if not isinstance(value, rdflib.Literal):
                raise reader.fail(prop, "value", value, "expected a literal value")
            properties.append((prop_name, value.toPython()))
        if name.startswith("Pset_"):
            _check_standard_pset(reader, subject, name, properties, ifc_class, predefined)
            properties = _list_values(reader, subject, name, properties)
        specs.append(PropertySetSpec(name=name, properties=tuple(sorted(properties))))
    return tuple(sorted(specs, key=lambda s: s.name))


# --- schema checks ------------------------------------------------------------------------


@cache
def _schema():
    import ifcopenshell.ifcopenshell_wrapper as wrapper

    return wrapper.schema_by_name(SCHEMA)


@cache
def _pset_templates():
    import ifcopenshell.util.pset

    return ifcopenshell.util.pset.get_template("IFC4X3")


def _is_subtype(declaration, base: str) -> bool:
    while declaration is not None:
        if declaration.name() == base:
            return True
        declaration = declaration.supertype()
    return False


def _declaration(name: str):
    try:
        declaration = _schema().declaration_by_name(name)
    except (RuntimeError, KeyError, IndexError):
        return None
    if not hasattr(declaration, "all_attributes"):
        return None
    return declaration


def _check_entity(reader: _Reader, subject, ifc_class: str, base: str) -> None:
    declaration = _declaration(ifc_class)
    if declaration is None:
        raise reader.fail(
            subject, "ifcClass", f'"{ifc_class}"',
            f"{ifc_class} is not an entity of {SCHEMA}; use an IFC class name such as "
            f"{'IfcColumn' if base == 'IfcElement' else 'IfcBridgePart'}",
        )
    if not _is_subtype(declaration, base):
        raise reader.fail(
            subject, "ifcClass", f'"{ifc_class}"',
            f"{ifc_class} is not a subtype of {base}; choose an {base} subtype",
        )
    if declaration.is_abstract():
        raise reader.fail(
            subject, "ifcClass", f'"{ifc_class}"', f"{ifc_class} is abstract; choose a concrete subtype"
        )


def predefined_values(ifc_class: str, attribute_name: str = "PredefinedType") -> tuple[str, ...]:
    """The enumeration of attribute ``attribute_name`` (PredefinedType by default) of
    ``ifc_class`` in IFC4X3_ADD2; () if the entity has no such attribute."""
    declaration = _declaration(ifc_class)
    if declaration is None:
        return ()
    for attribute in declaration.all_attributes():
        if attribute.name() == attribute_name:
            kind = attribute.type_of_attribute()
            while hasattr(kind, "declared_type"):
                kind = kind.declared_type()
            return tuple(kind.enumeration_items())
    return ()


def _check_type(reader: _Reader, subject, ifc_class: str) -> tuple[str | None, str | None]:
    """(predefined type, object type) of ``subject``, checked against the schema."""
    predefined = reader.text(subject, "predefinedType")
    object_type = reader.text(subject, "objectType")
    allowed = predefined_values(ifc_class)
    if predefined is not None:
        if not allowed:
            raise reader.fail(
                subject, "predefinedType", f'"{predefined}"',
                f"{ifc_class} has no PredefinedType; remove the triple",
            )
        if predefined not in allowed:
            raise reader.fail(
                subject, "predefinedType", f'"{predefined}"',
                f"not a value of {ifc_class}.PredefinedType ({', '.join(allowed)}); use one "
                f"of them, or '{USERDEFINED}' with 'bt:objectType \"{predefined}\"'",
            )
    if object_type is not None:
        if predefined is None and allowed:
            predefined = USERDEFINED
        if allowed and predefined != USERDEFINED:
            raise reader.fail(
                subject, "objectType", f'"{object_type}"',
                f"bt:objectType needs bt:predefinedType \"{USERDEFINED}\", not \"{predefined}\"",
            )
    elif predefined == USERDEFINED:
        raise OntologyError(
            f"{reader.source}: {reader.short(subject)} has bt:predefinedType \"{USERDEFINED}\" "
            f"but no bt:objectType; add '{reader.short(subject)} bt:objectType \"<TYPE NAME>\"'"
        )
    return predefined, object_type


def _check_usage(reader: _Reader, subject, ifc_class: str) -> str | None:
    """The UsageType of a facility part (a required attribute of IfcFacilityPart)."""
    usage = reader.text(subject, "usageType")
    allowed = predefined_values(ifc_class, "UsageType")
    if not allowed:
        if usage is not None:
            raise reader.fail(subject, "usageType", f'"{usage}"', f"{ifc_class} has no UsageType; remove the triple")
        return None
    if usage is None:
        raise OntologyError(
            f"{reader.source}: {reader.short(subject)} ({ifc_class}) has no bt:usageType; add "
            f"'{reader.short(subject)} bt:usageType \"VERTICAL\"' (one of {', '.join(allowed)})"
        )
    if usage not in allowed:
        raise reader.fail(
            subject, "usageType", f'"{usage}"',
            f"not a value of {ifc_class}.UsageType ({', '.join(allowed)}); use one of them",
        )
    return usage


def _check_standard_pset(
    reader: _Reader, subject, name: str, properties: list[str], ifc_class: str, predefined
) -> None:
    templates = _pset_templates()
    applicable = templates.get_applicable_names(ifc_class, predefined_type=predefined or "")
    if name not in applicable:
        raise reader.fail(
            subject, "propertySet", f'[ bt:name "{name}" ]',
            f"{name} is not a standard property set of {ifc_class}; rename it (names starting "
            "'Pset_' are reserved for the IFC standard ones)",
        )
    template = templates.get_by_name(name)
    known = {prop.Name: prop for prop in template.HasPropertyTemplates}
    for prop, value in properties:
        where = f'[ bt:name "{name}" ; bt:property [ bt:name "{prop}" ] ]'
        if prop not in known:
            raise reader.fail(
                subject, "propertySet", where,
                f"{name} has no property {prop} (it has {', '.join(sorted(known))})",
            )
        allowed = enumerators(known[prop])
        if allowed and str(value) not in allowed:
            raise reader.fail(
                subject, "propertySet", where,
                f"{name}.{prop} must be one of {', '.join(allowed)}, not {value!r}",
            )


def _list_values(reader: _Reader, subject, name: str, properties: list) -> list:
    """Values of P_LISTVALUE properties as tuples: the ontology gives them as one string
    of space-separated items ("true true false" for a list of IfcBoolean)."""
    template = _pset_templates().get_by_name(name)
    kinds = {prop.Name: prop for prop in template.HasPropertyTemplates}
    out = []
    for prop, value in properties:
        spec = kinds[prop]
        if spec.TemplateType != "P_LISTVALUE":
            out.append((prop, value))
            continue
        items = str(value).split() if not isinstance(value, bool) else [str(value).lower()]
        try:
            if spec.PrimaryMeasureType == "IfcBoolean":
                if any(item.lower() not in ("true", "false") for item in items):
                    raise ValueError
                parsed = tuple(item.lower() == "true" for item in items)
            elif spec.PrimaryMeasureType in ("IfcLabel", "IfcText", "IfcIdentifier"):
                parsed = tuple(items)
            else:
                parsed = tuple(float(item) for item in items)
        except ValueError:
            raise reader.fail(
                subject, "propertySet", f'[ bt:name "{name}" ; bt:property [ bt:name "{prop}" ] ]',
                f"{name}.{prop} is a list of {spec.PrimaryMeasureType}; give its items separated by "
                f"spaces, e.g. \"true true false\", not {value!r}",
            ) from None
        out.append((prop, parsed))
    return out


def enumerators(property_template) -> tuple[str, ...]:
    """The allowed values of an enumerated property template; () for other properties."""
    if property_template.TemplateType != "P_ENUMERATEDVALUE" or property_template.Enumerators is None:
        return ()
    return tuple(str(v.wrappedValue) for v in property_template.Enumerators.EnumerationValues)


def standard_property_types(pset_name: str) -> dict[str, str]:
    """Property name -> TemplateType (e.g. "P_ENUMERATEDVALUE") of a standard property
    set; {} when ``pset_name`` is not a standard one."""
    template = _pset_templates().get_by_name(pset_name) if pset_name.startswith("Pset_") else None
    if template is None:
        return {}
    return {prop.Name: prop.TemplateType for prop in template.HasPropertyTemplates}


@dataclass(frozen=True)
class ClassKinds:
    """Element classes grouped by what segment and mesh need to know (from the ontology,
    so a class added there alone is handled): names of classes per property. ``deck``:
    structural role "deck"; ``carried``: role "load", what a deck carries (railings,
    pavements, pipes); ``terrain``: the ground itself (an IfcGeographicElement TERRAIN);
    ``substructure``: contained in a bridge part of type SUBSTRUCTURE (abutments, piers,
    pier caps, bearings)."""

    along: frozenset[str]
    across: frozenset[str]
    vertical: frozenset[str]
    small: frozenset[str]
    round: frozenset[str]
    stepped: frozenset[str]
    on_ground: frozenset[str]
    not_structural: frozenset[str]
    deck: frozenset[str] = frozenset()
    carried: frozenset[str] = frozenset()
    posted: frozenset[str] = frozenset()
    terrain: frozenset[str] = frozenset()
    at_ends: frozenset[str] = frozenset()
    substructure: frozenset[str] = frozenset()

    @classmethod
    def of(cls, ontology: "Ontology") -> "ClassKinds":
        def where(test) -> frozenset[str]:
            return frozenset(e.key for e in ontology.elements if test(e))

        substructure_nodes = {n.key for n in ontology.nodes if n.predefined_type == "SUBSTRUCTURE"}

        return cls(
            along=where(lambda e: e.shape == "along"),
            across=where(lambda e: e.shape == "across"),
            vertical=where(lambda e: e.shape == "vertical"),
            small=where(lambda e: e.shape == "small"),
            round=where(lambda e: e.round),
            stepped=where(lambda e: e.stepped),
            on_ground=where(lambda e: e.on_ground),
            not_structural=where(lambda e: not e.structural),
            deck=where(lambda e: e.structural_role == "deck"),
            carried=where(lambda e: e.structural_role == "load"),
            posted=where(lambda e: e.posted),
            terrain=where(lambda e: e.ifc_class == "IfcGeographicElement" and e.predefined_type == "TERRAIN"),
            at_ends=where(lambda e: e.at_ends),
            substructure=where(lambda e: e.container in substructure_nodes),
        )


@cache
def class_kinds(path: str | None = None) -> ClassKinds:
    """The :class:`ClassKinds` of the ontology at ``path`` (None = the default one)."""
    return ClassKinds.of(load_ontology(path))
