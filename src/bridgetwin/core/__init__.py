"""Types passed between stages, the error hierarchy and the default class table."""

from bridgetwin.core.classes import DEFAULT_CLASSES, UNLABELED, class_id, class_name
from bridgetwin.core.errors import BridgetwinError
from bridgetwin.core.types import Alignment, ElementMesh, PointCloud, SectionImage, Template

__all__ = [
    "DEFAULT_CLASSES",
    "UNLABELED",
    "Alignment",
    "BridgetwinError",
    "ElementMesh",
    "PointCloud",
    "SectionImage",
    "Template",
    "class_id",
    "class_name",
]
