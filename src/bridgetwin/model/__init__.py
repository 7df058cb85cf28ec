"""Model stage: the bridge ontology (OWL 2) and the IFC 4.3 writer."""

from bridgetwin.model.alignment import AlignmentCoverageError
from bridgetwin.model.workflow import BuildResult, build_ifc_file
from bridgetwin.model.config import LANGUAGES, ModelSettings
from bridgetwin.model.folder import ModelOutput
from bridgetwin.model.objects import MeshRecord, build_model, stable_guid, write_ifc
from bridgetwin.model.layout import Layout, fit_layout
from bridgetwin.model.ontology import ElementClass, Ontology, SpatialNode, load_ontology

__all__ = [
    "AlignmentCoverageError",
    "BuildResult",
    "ElementClass",
    "LANGUAGES",
    "Layout",
    "MeshRecord",
    "ModelOutput",
    "ModelSettings",
    "Ontology",
    "SpatialNode",
    "build_ifc_file",
    "build_model",
    "fit_layout",
    "load_ontology",
    "stable_guid",
    "write_ifc",
]
