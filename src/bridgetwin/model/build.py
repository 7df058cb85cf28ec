"""The build stage from files: labeled cloud + mesh folder -> bridge.ifc.

Every check that needs no mesh (ontology, EPSG code, input paths) runs first, so bad
input fails with one clear line before any work starts.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

from bridgetwin.core.errors import InputFileError, ParameterError
from bridgetwin.model.config import ModelSettings, parse_epsg
from bridgetwin.model.crs import epsg_of
from bridgetwin.io.lock import output_lock
from bridgetwin.model.ifc import build_model, check_inputs, write_ifc
from bridgetwin.model.inputs import cloud_crs, read_mesh_folder
from bridgetwin.model.ontology import Ontology, load_ontology


@dataclass(frozen=True)
class BuildResult:
    """What ``build_ifc_file`` wrote.

    path : the IFC file
    counts : element class -> number of elements written
    origin : (x, y, z) local origin in the project CRS, metres (IfcMapConversion)
    epsg : EPSG code of the project CRS
    ontology : the ontology file used
    """

    path: Path
    counts: dict[str, int]
    origin: tuple[float, float, float]
    epsg: int
    ontology: str


def resolve_epsg(explicit: str | int | None, cloud: str | Path | None) -> int:
    """The EPSG code to write: ``explicit`` if given, else the labeled cloud's CRS.

    Raises ParameterError when neither gives one.
    """
    if explicit is not None:
        return parse_epsg(explicit)
    crs = cloud_crs(cloud) if cloud is not None else None
    code = epsg_of(crs)
    if code is None:
        where = f"{cloud} carries no EPSG CRS" if cloud is not None else "no point cloud given"
        raise ParameterError(f"epsg: {where}; give the project CRS with --epsg (e.g. 2056)")
    return code


def prepare_build(
    cloud: str | Path | None,
    meshes: str | Path,
    ontology_path: str | Path | None,
    settings: ModelSettings,
    epsg: str | int | None = None,
) -> tuple[Ontology, ModelSettings]:
    """Load and check the ontology and the EPSG code; check the mesh folder exists.
    Returns the ontology and the settings with the resolved EPSG code and source cloud."""
    ontology = load_ontology(ontology_path)
    if cloud is not None:
        cloud_crs(cloud)  # a missing, empty or broken cloud fails here, even when the CRS is given
    code = settings.epsg if epsg is None and cloud is None else resolve_epsg(epsg, cloud)
    settings = replace(
        settings,
        epsg=code,
        point_cloud=settings.point_cloud or (str(cloud) if cloud is not None else None),
    )
    check_inputs(settings)
    if not Path(meshes).is_dir():
        raise InputFileError(f"{meshes}: mesh folder not found; give the mesh stage's output folder")
    return ontology, settings


def build_ifc_file(
    cloud: str | Path | None,
    meshes: str | Path,
    output: str | Path,
    ontology_path: str | Path | None = None,
    settings: ModelSettings | None = None,
    epsg: str | int | None = None,
) -> BuildResult:
    """Read the meshes of folder ``meshes``, build the model and write it to ``output``.

    cloud : the labeled point cloud (its CRS when ``epsg`` is None; linked as a document)
    ontology_path : Turtle ontology, None = the default one
    """
    settings = settings or ModelSettings()
    if Path(output).suffix.lower() != ".ifc":
        raise ParameterError(f"output: {output} must end in .ifc, e.g. bridge.ifc")
    ontology, settings = prepare_build(cloud, meshes, ontology_path, settings, epsg)
    element_meshes, records = read_mesh_folder(meshes)
    model = build_model(element_meshes, ontology, settings, records)
    with output_lock(output, folder=False):
        path = write_ifc(model, output)
    counts: dict[str, int] = {}
    for mesh in element_meshes:
        counts[mesh.class_name] = counts.get(mesh.class_name, 0) + 1
    conversion = model.by_type("IfcMapConversion")[0]
    origin = (conversion.Eastings, conversion.Northings, conversion.OrthogonalHeight)
    return BuildResult(path=path, counts=counts, origin=origin, epsg=settings.epsg, ontology=ontology.source)
