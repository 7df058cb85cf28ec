"""mesh stage: partition-based reconstruction, profile sweep (along the axis, and across it
for abutments), simplification, baselines."""

from bridgetwin.mesh.config import (
    ACROSS_CLASSES,
    AXIS_CLASSES,
    METHODS,
    SWEEP_CLASSES,
    MeshConfig,
)
from bridgetwin.mesh.folder import MeshOutput
from bridgetwin.mesh.objects import (
    MeshResult,
    SweepHint,
    instances,
    mesh_cloud,
    mesh_instance,
)

__all__ = [
    "ACROSS_CLASSES",
    "AXIS_CLASSES",
    "METHODS",
    "SWEEP_CLASSES",
    "MeshConfig",
    "MeshOutput",
    "MeshResult",
    "SweepHint",
    "instances",
    "mesh_cloud",
    "mesh_instance",
]
