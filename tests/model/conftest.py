"""Small closed element meshes of a bridge at Swiss LV95 coordinates, and one model
built from them (module scope: building and validating are the slow parts)."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

from bridgetwin.core.types import ElementMesh

sys.path.insert(0, str(Path(__file__).parent))
from model_samples import EAST, HEIGHT, NORTH, bridge_axis, bridge_meshes  # noqa: E402,F401


@pytest.fixture(scope="module")
def meshes() -> list[ElementMesh]:
    return bridge_meshes(jitter=0.37)


@pytest.fixture(scope="module")
def built(meshes, tmp_path_factory):
    """(ifcopenshell.file as written and re-opened, path) of the small bridge, with an
    IfcAlignment fitted to a curved, rising axis and its elements placed along it."""
    import ifcopenshell

    from bridgetwin.model import ModelSettings, build_model, load_ontology, write_ifc

    settings = ModelSettings(
        project_name="Testbrücke", epsg=2056, point_cloud="scan.laz", report="report.html",
        author="Anna Muster", organisation="Ingenieurbüro Muster",
    )
    model = build_model(meshes, load_ontology(), settings, axis=bridge_axis())
    path = write_ifc(model, tmp_path_factory.mktemp("ifc") / "bridge.ifc")
    return ifcopenshell.open(str(path)), path
