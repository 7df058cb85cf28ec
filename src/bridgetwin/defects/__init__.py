"""Defect tracking: the inspection database (defects and versioned documents), the
defects in the IFC model (IfcSurfaceFeature / IfcVoidingFeature) and BCF topics."""

from bridgetwin.defects.project import DefectProject
from bridgetwin.defects.store import DefectFilter, DefectInput, DocumentFilter

__all__ = ["DefectProject", "DefectFilter", "DefectInput", "DocumentFilter"]
