"""Defects in the IFC model: each defect of the database becomes an IfcSurfaceFeature
(PredefinedType DEFECT) adhering to its element, or an IfcVoidingFeature voiding it where
the catalogue says material is lost (spalling). Its body is a disc of the radius of
influence on the element's surface, coloured by severity; its database GUID and record
are a property set; its documents are IfcDocumentReference with relative locations.

A feature's GlobalId is derived from the defect's GUID, so applying again finds it and
updates it in place: the model never holds a defect twice. Built with ``ifcopenshell.api``.
"""

from __future__ import annotations

import os
import uuid
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from bridgetwin.core.errors import DefectError
from bridgetwin.defects.catalogue import defect_type, severity_table
from bridgetwin.defects.files import local_to_project

#: Property set of every defect feature (a custom name: "Pset_" is buildingSMART's).
DEFECT_PSET = "BridgeTwin_Defect"
#: Thickness of a surface defect's disc, metres (drawn just outside the surface).
SURFACE_DISC_THICKNESS = 0.005
#: Depth of the material lost under a voiding defect (spalling), as a share of its radius.
VOID_DEPTH_SHARE = 0.25
#: Identification prefix of document information written for defect documents.
DOCUMENT_PREFIX = "defect-document:"


@dataclass(frozen=True)
class ApplyResult:
    """What ``apply_defects`` did: counts of features created, updated and removed."""

    created: int
    updated: int
    removed: int
    documents: int


def feature_guid(defect_guid: str) -> str:
    """The IFC GlobalId (22 characters) of the feature of the defect ``defect_guid``."""
    import ifcopenshell.guid

    return ifcopenshell.guid.compress(uuid.UUID(defect_guid).hex)


def disc_matrix(position: np.ndarray, normal: np.ndarray) -> np.ndarray:
    """(4, 4) float64: a frame at ``position`` whose Z axis is the unit ``normal``."""
    z = np.asarray(normal, dtype=np.float64)
    z = z / np.linalg.norm(z)
    helper = np.array([1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = np.cross(helper, z)
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    matrix = np.eye(4)
    matrix[:3, 0], matrix[:3, 1], matrix[:3, 2], matrix[:3, 3] = x, y, z, position
    return matrix


class _Writer:
    def __init__(self, model):
        import ifcopenshell.api
        import ifcopenshell.api.document
        import ifcopenshell.api.feature
        import ifcopenshell.api.geometry
        import ifcopenshell.api.profile
        import ifcopenshell.api.pset
        import ifcopenshell.api.root
        import ifcopenshell.api.style

        self.api = ifcopenshell.api
        self.file = model
        self.to_local = np.linalg.inv(local_to_project(model))
        contexts = [c for c in model.by_type("IfcGeometricRepresentationSubContext") if c.ContextIdentifier == "Body"]
        if not contexts:
            raise DefectError("model: has no 'Body' representation context to draw defects in")
        self.body = contexts[0]
        self.styles = {}
        for style in model.by_type("IfcSurfaceStyle"):
            if style.Name and style.Name.startswith("defect "):
                self.styles[style.Name[7:]] = style
        self.information = {
            i.Identification: i for i in model.by_type("IfcDocumentInformation")
            if (i.Identification or "").startswith(DOCUMENT_PREFIX)
        }

    def style(self, severity: str):
        if severity not in self.styles:
            style = self.api.style.add_style(self.file, name=f"defect {severity}")
            red, green, blue = severity_table()[severity]["colour"]
            self.api.style.add_surface_style(
                self.file, style=style, ifc_class="IfcSurfaceStyleShading",
                attributes={"SurfaceColour": {"Name": None, "Red": red, "Green": green, "Blue": blue}, "Transparency": 0.0},
            )
            self.styles[severity] = style
        return self.styles[severity]

    def feature(self, defect: dict):
        """Create or update the feature of one defect (a dict of ``store.defect_dict``)."""
        kind = defect_type(defect["type"])
        ifc_class = "IfcVoidingFeature" if kind.loses_material else "IfcSurfaceFeature"
        element = self.file.by_guid(defect["element"]) if self._has(defect["element"]) else None
        if element is None:
            raise DefectError(f"defect {defect['guid']}: element {defect['element']} is not in this model; apply to the model of `defects init`")
        guid = feature_guid(defect["guid"])
        feature = self.file.by_guid(guid) if self._has(guid) else None
        created = feature is None
        if feature is not None and not feature.is_a(ifc_class):
            self.remove(feature)
            feature, created = None, True
        if feature is None:
            predefined = "DEFECT" if ifc_class == "IfcSurfaceFeature" else "USERDEFINED"
            feature = self.api.root.create_entity(self.file, ifc_class=ifc_class, predefined_type=predefined)
            feature.GlobalId = guid
            if ifc_class == "IfcVoidingFeature":
                feature.ObjectType = defect["type"].upper()
        feature.Name = f"{kind.label} {defect['guid'][:8]}"
        feature.Description = defect["notes"] or None
        self._place(feature, defect, kind.loses_material)
        self.api.feature.add_feature(self.file, feature=feature, element=element)
        self._properties(feature, defect)
        return feature, created

    def remove(self, feature) -> None:
        """Remove a feature and its relationship to its element."""
        import ifcopenshell.util.element

        if not feature.is_a("IfcSurfaceFeature"):
            self.api.feature.remove_feature(self.file, feature=feature)
            return
        # feature.remove_feature looks for an IFC4X3 surface feature's relationship under
        # ProjectsElements (and fails); it is AdheresToElement, removed here.
        for rel in list(getattr(feature, "AdheresToElement", None) or []):
            others = [f for f in rel.RelatedSurfaceFeatures if f != feature]
            if others:
                rel.RelatedSurfaceFeatures = others
                continue
            history = rel.OwnerHistory
            self.file.remove(rel)
            if history:
                ifcopenshell.util.element.remove_deep2(self.file, history)
        self.api.root.remove_product(self.file, product=feature)

    def _has(self, guid: str) -> bool:
        try:
            self.file.by_guid(guid)
            return True
        except RuntimeError:
            return False

    def _place(self, feature, defect: dict, voids: bool) -> None:
        position = np.asarray(defect["position"], dtype=np.float64)
        normal = np.asarray(defect["normal"], dtype=np.float64)
        radius = float(defect["radius"])
        if voids:
            depth = VOID_DEPTH_SHARE * radius
            start = position - normal * depth  # the solid reaches from inside up to the surface
        else:
            depth = SURFACE_DISC_THICKNESS
            start = position
        local = self.to_local @ disc_matrix(start, normal)
        self.api.geometry.edit_object_placement(self.file, product=feature, matrix=local, is_si=True)
        for representation in list(feature.Representation.Representations if feature.Representation else []):
            self.api.geometry.unassign_representation(self.file, product=feature, representation=representation)
            self.api.geometry.remove_representation(self.file, representation=representation)
        profile = self.api.profile.add_parameterized_profile(self.file, ifc_class="IfcCircleProfileDef")
        profile.Radius = radius
        representation = self.api.geometry.add_profile_representation(
            self.file, context=self.body, profile=profile, depth=depth, cardinal_point=None
        )
        self.api.geometry.assign_representation(self.file, product=feature, representation=representation)
        self.api.style.assign_representation_styles(self.file, shape_representation=representation,
                                                     styles=[self.style(defect["severity"])])

    def _properties(self, feature, defect: dict) -> None:
        import ifcopenshell.util.element

        values = {
            "DefectGUID": defect["guid"], "DefectType": defect["type"], "Severity": defect["severity"],
            "ConditionGrade": int(defect["grade"]), "Status": defect["status"], "RadiusOfInfluence": float(defect["radius"]),
            "RecordVersion": int(defect["version"]), "Created": defect["created"], "Modified": defect["modified"],
        }
        if defect.get("crack_width") is not None:
            values["CrackWidth"] = float(defect["crack_width"]) / 1000.0  # mm -> m, a length measure
        if defect.get("crack_length") is not None:
            values["CrackLength"] = float(defect["crack_length"])
        psets = ifcopenshell.util.element.get_psets(feature)
        if DEFECT_PSET in psets:
            pset = self.file.by_id(psets[DEFECT_PSET]["id"])
        else:
            pset = self.api.pset.add_pset(self.file, product=feature, name=DEFECT_PSET)
        self.api.pset.edit_pset(self.file, pset=pset, properties=values)

    def documents(self, feature, documents: list[dict], locate) -> int:
        """Link ``documents`` (dicts of ``store.document_dict``) to ``feature``; the
        reference's Location is ``locate(sha256)``, a path relative to the IFC file."""
        for document in documents:
            key = DOCUMENT_PREFIX + document["guid"]
            newest = document["versions"][-1]
            location = locate(newest["sha256"])
            attributes = {"Identification": key, "Name": document["title"], "Location": location,
                          "Description": f"{document['type']}, version {document['version']}",
                          "Revision": str(document["version"]), "Purpose": document["type"]}
            information = self.information.get(key)
            if information is None:
                information = self.api.document.add_information(self.file)
                self.information[key] = information
                reference = self.api.document.add_reference(self.file, information=information)
            else:
                reference = information.HasDocumentReferences[0]
            self.api.document.edit_information(self.file, information=information, attributes=attributes)
            self.api.document.edit_reference(self.file, reference=reference,
                                             attributes={"Identification": key, "Location": location})
            self.api.document.assign_document(self.file, products=[feature], document=reference)
        return len(documents)

    def remove_stale(self, keep: set[str]) -> int:
        """Remove features of defects no longer in the database."""
        import ifcopenshell.util.element

        removed = 0
        for feature in list(self.file.by_type("IfcFeatureElement")):
            pset = ifcopenshell.util.element.get_psets(feature).get(DEFECT_PSET)
            if pset and feature.GlobalId not in keep:
                self.remove(feature)
                removed += 1
        return removed


def apply_defects(model, defects: list[dict], documents: dict[str, list[dict]], locate) -> ApplyResult:
    """Write ``defects`` (dicts of ``store.defect_dict``) into the open IFC ``model``, with
    ``documents`` by defect GUID; ``locate(sha256)`` gives a document's relative location.
    Features of defects not in ``defects`` are removed, so the model mirrors the database."""
    writer = _Writer(model)
    created = updated = linked = 0
    keep = set()
    for defect in defects:
        feature, new = writer.feature(defect)
        keep.add(feature.GlobalId)
        created += new
        updated += not new
        linked += writer.documents(feature, documents.get(defect["guid"], []), locate)
    removed = writer.remove_stale(keep)
    return ApplyResult(created, updated, removed, linked)


def relative_locator(documents_root: Path, ifc_output: Path):
    """``locate(sha256)`` giving the path of a stored document relative to the folder of
    ``ifc_output``, with forward slashes (an IfcURIReference)."""
    start = Path(ifc_output).resolve().parent
    root = Path(documents_root).resolve()

    def locate(sha256: str) -> str:
        return Path(os.path.relpath(root / sha256[:2] / sha256, start)).as_posix()

    return locate
