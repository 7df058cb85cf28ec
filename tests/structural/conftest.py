"""Fixtures: the small bridge of structural_bridge.py, its analytical model and its IFC
model (session scope: deriving the model cuts and meshes every section)."""

from __future__ import annotations

import pytest
from structural_bridge import small_bridge

from bridgetwin.core.types import ElementMesh


@pytest.fixture(scope="session")
def bridge_meshes() -> list[ElementMesh]:
    return small_bridge()


@pytest.fixture(scope="session")
def ontology():
    from bridgetwin.model.ontology import load_ontology

    return load_ontology()


@pytest.fixture(scope="session")
def analytical(bridge_meshes, ontology):
    from bridgetwin.structural.objects import derive_model, elements_from_meshes

    return derive_model(elements_from_meshes(bridge_meshes, ontology), ontology, source="small bridge")


@pytest.fixture(scope="session")
def bridge_ifc(bridge_meshes, ontology, tmp_path_factory):
    """Path of the IFC 4.3 model of the small bridge, in a project output folder layout."""
    from bridgetwin.model import ModelSettings, build_model, write_ifc

    folder = tmp_path_factory.mktemp("out")
    model = build_model(bridge_meshes, ontology, ModelSettings(project_name="Kleine Brücke", epsg=2056))
    return write_ifc(model, folder / "bridge.ifc")
