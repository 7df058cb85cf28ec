"""A small sample bridge model to try the defect tools on, and for tests and benchmarks:
a round pier (radius 1 m, 10 m high) under a box girder (30 x 6 x 2 m) resting on an
abutment, at Swiss LV95 coordinates. Elements are told apart by where they are.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from bridgetwin.core.types import ElementMesh

#: The sample's reference point, LV95 metres (the pier's foot).
EAST, NORTH, HEIGHT = 2_600_123.4, 1_200_456.7, 451.2
_SHAPES = {"pier": (0.0, 0.0, 5.0), "box_girder": (10.0, 0.0, 11.0), "abutment": (-6.0, 0.0, 8.0)}


@dataclass(frozen=True)
class SampleBridge:
    """The written model and where its elements are."""

    ifc: Path
    guids: dict[str, str]  # "pier", "box_girder", "abutment" -> IFC GlobalId
    pier_centre: np.ndarray  # (3,) metres, project CRS: middle of the pier's axis
    pier_radius: float  # metres

    def on_pier(self, angle: float = 0.0, dz: float = 0.0, out: float = 0.0) -> tuple[float, float, float]:
        """A point on (or ``out`` metres outside) the pier's mantle at ``angle`` radians,
        ``dz`` metres above its middle; project CRS."""
        r = self.pier_radius + out
        return (float(self.pier_centre[0] + r * np.cos(angle)), float(self.pier_centre[1] + r * np.sin(angle)),
                float(self.pier_centre[2] + dz))

    def on_girder_soffit(self, dx: float = 0.0, dy: float = 0.0) -> tuple[float, float, float]:
        """A point on the underside of the box girder, ``dx`` along and ``dy`` across from
        its middle; project CRS."""
        x, y, z = _SHAPES["box_girder"]
        return (EAST + x + dx, NORTH + y + dy, HEIGHT + z - 1.0)


def sample_meshes() -> list[ElementMesh]:
    """Closed meshes of the sample's three elements, project CRS."""
    import trimesh

    shapes = {
        "pier": trimesh.creation.cylinder(radius=1.0, height=10.0, sections=48),
        "box_girder": trimesh.creation.box([30.0, 6.0, 2.0]),
        "abutment": trimesh.creation.box([3.0, 8.0, 6.0]),
    }
    meshes = []
    for name, tm in shapes.items():
        tm = tm.copy()
        offset = _SHAPES[name]
        tm.apply_translation([EAST + offset[0], NORTH + offset[1], HEIGHT + offset[2]])
        meshes.append(ElementMesh(np.asarray(tm.vertices), np.asarray(tm.faces), name, 1))
    return meshes


def write_sample_bridge(path: Path) -> SampleBridge:
    """Build the sample model with the default ontology and write it to ``path``."""
    from bridgetwin.defects.files import element_meshes, open_ifc
    from bridgetwin.model import ModelSettings, build_model, load_ontology, write_ifc

    settings = ModelSettings(project_name="Defektbrücke", epsg=2056)
    path = write_ifc(build_model(sample_meshes(), load_ontology(), settings), path)
    centres = {g: v.mean(axis=0) for g, (v, _) in element_meshes(open_ifc(path)).items()}
    guids = {}
    for key, offset in _SHAPES.items():
        want = np.array([EAST, NORTH, HEIGHT]) + offset
        guids[key] = min(centres, key=lambda g: float(np.linalg.norm(centres[g] - want)))
    return SampleBridge(path, guids, np.array([EAST, NORTH, HEIGHT + 5.0]), 1.0)
