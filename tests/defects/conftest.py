"""A small bridge model (a pier, a box girder, an abutment at Swiss LV95 coordinates), and
defect projects on SQLite and on a real PostgreSQL server started for the session."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from bridgetwin.core.types import ElementMesh

EAST, NORTH, HEIGHT = 2_600_123.4, 1_200_456.7, 451.2


@dataclass(frozen=True)
class SmallBridge:
    """The written model and what the tests need to know about it."""

    ifc: Path
    guids: dict[str, str]  # "pier", "box_girder", "abutment" -> GlobalId
    pier_centre: np.ndarray  # (3,) metres, project CRS: centre of the pier's axis
    pier_radius: float  # metres

    def on_pier(self, angle: float = 0.0, dz: float = 0.0, out: float = 0.0) -> tuple[float, float, float]:
        """A point on (or ``out`` metres outside) the pier's mantle at ``angle`` radians."""
        r = self.pier_radius + out
        return (float(self.pier_centre[0] + r * np.cos(angle)), float(self.pier_centre[1] + r * np.sin(angle)),
                float(self.pier_centre[2] + dz))


def _meshes() -> list[ElementMesh]:
    import trimesh

    shapes = [
        (trimesh.creation.cylinder(radius=1.0, height=10.0, sections=48), "pier", (0, 0, 5)),
        (trimesh.creation.box([30.0, 6.0, 2.0]), "box_girder", (10, 0, 11)),
        (trimesh.creation.box([3.0, 8.0, 6.0]), "abutment", (-6, 0, 8)),
    ]
    meshes = []
    for tm, name, offset in shapes:
        tm = tm.copy()
        tm.apply_translation([EAST + offset[0], NORTH + offset[1], HEIGHT + offset[2]])
        meshes.append(ElementMesh(np.asarray(tm.vertices), np.asarray(tm.faces), name, 1))
    return meshes


@pytest.fixture(scope="session")
def small_bridge(tmp_path_factory) -> SmallBridge:
    import ifcopenshell

    from bridgetwin.model import ModelSettings, build_model, load_ontology, write_ifc

    settings = ModelSettings(project_name="Defektbrücke", epsg=2056)
    path = write_ifc(build_model(_meshes(), load_ontology(), settings), tmp_path_factory.mktemp("model") / "bridge.ifc")
    model = ifcopenshell.open(str(path))
    # Tell the elements apart by where they are, not by class names.
    from bridgetwin.defects.files import element_meshes

    guids = {}

    centres = {g: v.mean(axis=0) for g, (v, _) in element_meshes(model).items()}
    targets = {"pier": (0, 0, 5), "box_girder": (10, 0, 11), "abutment": (-6, 0, 8)}
    for key, offset in targets.items():
        want = np.array([EAST, NORTH, HEIGHT]) + offset
        guids[key] = min(centres, key=lambda g: np.linalg.norm(centres[g] - want))
    return SmallBridge(path, guids, np.array([EAST, NORTH, HEIGHT + 5.0]), 1.0)


@pytest.fixture(scope="session")
def postgres_server():
    from bridgetwin.defects.pgserver import find_binaries, start_server

    if find_binaries() is None:
        pytest.skip("PostgreSQL binaries (initdb, pg_ctl) not installed; scripts/bootstrap installs postgresql")
    server = start_server()
    yield server
    server.stop()


_counter = iter(range(10**6))


@pytest.fixture(params=["sqlite", "postgresql"])
def database_url(request, tmp_path) -> str | None:
    """None (the project's SQLite file) or the URL of a fresh PostgreSQL database."""
    if request.param == "sqlite":
        return None
    server = request.getfixturevalue("postgres_server")
    return server.create_database(f"defects_{next(_counter)}")


@pytest.fixture
def project(tmp_path, database_url, small_bridge):
    """A defect project in ``tmp_path`` on SQLite or PostgreSQL, with the small bridge's
    elements recorded."""
    from bridgetwin.defects import DefectProject

    with DefectProject(tmp_path / "project", database_url, "anna", create=True) as defects:
        defects.init(small_bridge.ifc)
        yield defects

