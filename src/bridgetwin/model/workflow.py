"""The build stage from files: labeled cloud + mesh folder (+ axis) -> bridge.ifc.

Every check that needs no mesh (ontology, EPSG code, language, axis, input paths) runs
first, so bad input fails with one clear line before any work starts.

The axis is the one segmentation used: ``axis.csv`` beside the labeled cloud (the
segment stage writes both into its folder), unless one is given. A cloud without an
EPSG CRS (a scan in a local engineering frame) gives a model in that frame, without
IfcMapConversion; :attr:`BuildResult.notes` says so.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

from bridgetwin.core.errors import InputFileError, ParameterError
from bridgetwin.core.types import Alignment
from bridgetwin.model.config import ModelSettings, parse_epsg
from bridgetwin.model.crs import epsg_of
from bridgetwin.io.lock import output_lock
from bridgetwin.model.objects import build_model, check_inputs, write_ifc
from bridgetwin.model.inputs import cloud_crs, read_mesh_folder
from bridgetwin.model.ontology import Ontology, load_ontology


@dataclass(frozen=True)
class BuildResult:
    """What ``build_ifc_file`` wrote.

    path : the IFC file
    counts : element class -> number of elements written
    origin : (x, y, z) local origin in the project CRS, metres (IfcMapConversion)
    epsg : EPSG code of the project CRS, None for a model in the scan's local frame
    ontology : the ontology file used
    axis : the axis file the IfcAlignment was fitted to, or None (no alignment)
    alignment : (horizontal segments, vertical segments, largest plan deviation m,
        largest height deviation m) of the fitted alignment, or None
    notes : one-line remarks for the user (e.g. that the model has no CRS)
    """

    path: Path
    counts: dict[str, int]
    origin: tuple[float, float, float]
    epsg: int | None
    ontology: str
    axis: Path | None = None
    alignment: tuple[int, int, float, float] | None = None
    notes: tuple[str, ...] = ()

LOCAL_FRAME_NOTE = (
    "no CRS: the cloud carries no EPSG code and none was given (--epsg), so the model is in the "
    "scan's local frame, without IfcMapConversion"
)


def resolve_epsg(explicit: str | int | None, cloud: str | Path | None) -> int | None:
    """The EPSG code to write: ``explicit`` if given, else the labeled cloud's CRS, else
    None (the scan's local frame).

    Raises ParameterError when the cloud's CRS is given but has no EPSG code (a WKT of
    a CRS the EPSG database lacks): then the frame is known but cannot be written.

    >>> resolve_epsg("EPSG:2056", None), resolve_epsg(None, None)
    (2056, None)
    """
    if explicit is not None:
        return parse_epsg(explicit)
    crs = cloud_crs(cloud) if cloud is not None else None
    if crs is None:
        return None
    code = epsg_of(crs)
    if code is None:
        raise ParameterError(
            f"epsg: {cloud} carries a CRS without an EPSG code; give the project CRS with --epsg (e.g. 2056)"
        )
    return code


def find_axis(cloud: str | Path | None, axis: str | Path | None) -> Path | None:
    """The axis file to fit the IfcAlignment to: ``axis`` if given (it must exist), else
    ``axis.csv`` beside the labeled cloud when there is one, else None.

    >>> import tempfile
    >>> from pathlib import Path
    >>> folder = Path(tempfile.mkdtemp())
    >>> find_axis(folder / "labeled.laz", None) is None
    True
    >>> _ = (folder / "axis.csv").write_text("x,y,z\\n0,0,10\\n50,0,10\\n")
    >>> find_axis(folder / "labeled.laz", None).name
    'axis.csv'
    """
    if axis is not None:
        path = Path(axis)
        if not path.is_file():
            raise InputFileError(f"{path}: axis file not found; give the axis.csv of `bridgetwin segment`")
        return path
    if cloud is not None:
        from bridgetwin.segment.folder import SegmentOutput

        beside = SegmentOutput(Path(cloud).parent).axis
        if beside.is_file():
            return beside
    return None


def read_axis(path: Path | None) -> Alignment | None:
    """The axis polyline of ``path`` (.csv or .ifc), or None.

    >>> import tempfile
    >>> from pathlib import Path
    >>> path = Path(tempfile.mkdtemp()) / "axis.csv"
    >>> _ = path.write_text("x,y,z\\n0,0,10\\n50,0,10\\n")
    >>> read_axis(path).points.tolist()
    [[0.0, 0.0, 10.0], [50.0, 0.0, 10.0]]
    >>> read_axis(None) is None
    True
    """
    if path is None:
        return None
    from bridgetwin.axis.read import read_alignment

    return read_alignment(path)


def prepare_build(
    cloud: str | Path | None,
    meshes: str | Path,
    ontology_path: str | Path | None,
    settings: ModelSettings,
    epsg: str | int | None = None,
) -> tuple[Ontology, ModelSettings]:
    """Load and check the ontology and the EPSG code; check the mesh folder exists.
    Returns the ontology and the settings with the resolved EPSG code and source cloud.

    >>> import tempfile
    >>> ontology, settings = prepare_build(None, tempfile.mkdtemp(), None, ModelSettings(), epsg=2056)
    >>> ontology.has_element("pier"), settings.epsg
    (True, 2056)
    """
    ontology = load_ontology(ontology_path)
    if cloud is not None:
        cloud_crs(cloud)  # a missing, empty or broken cloud fails here, even when the CRS is given
    code = settings.epsg if epsg is None and cloud is None else resolve_epsg(epsg, cloud)
    settings = replace(
        settings,
        epsg=code,
        point_cloud=settings.point_cloud or (str(Path(cloud).resolve()) if cloud is not None else None),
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
    axis: str | Path | None = None,
    alignment: bool = True,
) -> BuildResult:
    """Read the meshes of folder ``meshes``, build the model and write it to ``output``.

    cloud : the labeled point cloud (its CRS when ``epsg`` is None; linked as a document,
        by a location relative to the IFC file)
    ontology_path : Turtle ontology, None = the default one
    axis : axis file (.csv or .ifc) for the IfcAlignment; None = ``axis.csv`` beside the
        cloud if there is one
    alignment : False builds without IfcAlignment (local placements only)

    >>> import tempfile
    >>> from pathlib import Path
    >>> import trimesh
    >>> from bridgetwin.core.types import ElementMesh
    >>> from bridgetwin.mesh.folder import write_results
    >>> from bridgetwin.mesh.objects import MeshResult
    >>> folder = Path(tempfile.mkdtemp())
    >>> box = trimesh.creation.box((2.0, 2.0, 6.0))
    >>> pier = MeshResult("pier", 1, "partition", ElementMesh(box.vertices, box.faces, "pier", 1), points=800, seconds=0.1)
    >>> _ = write_results([pier], folder / "meshes")
    >>> result = build_ifc_file(None, folder / "meshes", folder / "bridge.ifc", epsg=2056)
    >>> result.counts, result.path.name, result.axis
    ({'pier': 1}, 'bridge.ifc', None)
    """
    settings = settings or ModelSettings()
    if Path(output).suffix.lower() != ".ifc":
        raise ParameterError(f"output: {output} must end in .ifc, e.g. bridge.ifc")
    ontology, settings = prepare_build(cloud, meshes, ontology_path, settings, epsg)
    settings = replace(settings, document_base=settings.document_base or str(Path(output).resolve().parent))
    axis_path = find_axis(cloud, axis) if alignment else None
    axis_line = read_axis(axis_path)
    element_meshes, records = read_mesh_folder(meshes)
    model = build_model(element_meshes, ontology, settings, records, axis=axis_line)
    with output_lock(output, folder=False):
        path = write_ifc(model, output)
    counts: dict[str, int] = {}
    for mesh in element_meshes:
        counts[mesh.class_name] = counts.get(mesh.class_name, 0) + 1
    conversions = model.by_type("IfcMapConversion")
    if conversions:
        origin = (conversions[0].Eastings, conversions[0].Northings, conversions[0].OrthogonalHeight)
    else:
        origin = (0.0, 0.0, 0.0) if settings.origin is None else tuple(settings.origin)
    return BuildResult(
        path=path, counts=counts, origin=origin, epsg=settings.epsg, ontology=ontology.source, axis=axis_path,
        alignment=_alignment_summary(model), notes=() if settings.epsg is not None else (LOCAL_FRAME_NOTE,),
    )


def _alignment_summary(model) -> tuple[int, int, float, float] | None:
    import ifcopenshell.util.element

    alignments = model.by_type("IfcAlignment")
    if not alignments:
        return None
    psets = ifcopenshell.util.element.get_psets(alignments[0]).get("BridgeTwin_AlignmentFit", {})
    horizontal = sum(1 for s in model.by_type("IfcAlignmentHorizontalSegment") if s.SegmentLength > 0)
    vertical = sum(1 for s in model.by_type("IfcAlignmentVerticalSegment") if s.HorizontalLength > 0)
    return horizontal, vertical, float(psets.get("PlanDeviation", 0.0)), float(psets.get("HeightDeviation", 0.0))
