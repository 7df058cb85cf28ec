"""mesh stage: partition-based reconstruction, profile sweep, simplification, baselines."""

from bridgetwin.mesh.config import AXIS_CLASSES, METHODS, SWEEP_CLASSES, MeshConfig
from bridgetwin.mesh.stage import MeshResult, SweepHint, instances, mesh_cloud, mesh_instance

__all__ = [
    "AXIS_CLASSES",
    "METHODS",
    "SWEEP_CLASSES",
    "MeshConfig",
    "MeshResult",
    "SweepHint",
    "instances",
    "mesh_cloud",
    "mesh_instance",
]
