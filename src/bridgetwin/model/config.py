"""Settings and tolerances of the model stage, kept in one documented place."""

from __future__ import annotations

from dataclasses import dataclass

from bridgetwin.core.errors import ParameterError


@dataclass(frozen=True)
class ModelSettings:
    """How the IFC model is written.

    project_name : IfcProject Name; also seeds the stable GlobalIds (same name and same
        meshes -> same GlobalIds on every run)
    epsg : EPSG code of the project CRS (a projected CRS), e.g. 2056 for Swiss LV95
    origin : (x, y, z) local origin in the project CRS, metres; None = the centre of all
        meshes' bounding box rounded to ``origin_step``. Vertices are written relative to
        it and IfcMapConversion Eastings/Northings/OrthogonalHeight carry it.
    origin_step : rounding of the automatic origin, metres
    point_cloud : the source point cloud, linked as a document (path or URI), or None
    report : the report, linked as a document (path or URI), or None
    merge_tolerance : vertices closer than this are merged before writing, metres
    min_face_area : triangles smaller than this are dropped as degenerate, square metres
    application : name written as the authoring application in the file header
    """

    project_name: str = "bridgetwin"
    epsg: int = 2056
    origin: tuple[float, float, float] | None = None
    origin_step: float = 100.0
    point_cloud: str | None = None
    report: str | None = None
    merge_tolerance: float = 1e-6
    min_face_area: float = 1e-12
    application: str = "bridgetwin"

    def __post_init__(self) -> None:
        if not self.project_name.strip():
            raise ParameterError("project_name: must not be empty; give the bridge project a name")
        if self.origin_step <= 0:
            raise ParameterError(f"origin_step: must be > 0 metres, got {self.origin_step}")
        if self.merge_tolerance < 0 or self.min_face_area < 0:
            raise ParameterError("merge_tolerance / min_face_area: must be >= 0")
        if self.origin is not None and len(self.origin) != 3:
            raise ParameterError(f"origin: needs (x, y, z), got {self.origin!r}")


def parse_epsg(value: str | int) -> int:
    """The integer EPSG code of ``value`` ("EPSG:2056", "2056" or 2056).

    Raises :class:`ParameterError` naming the value when it is not of that form.
    """
    text = str(value).strip()
    if text.upper().startswith("EPSG:"):
        text = text[5:]
    if not text.isdigit():
        raise ParameterError(
            f"epsg: '{value}' is not an EPSG code; give it as 2056 or 'EPSG:2056'"
        )
    return int(text)
