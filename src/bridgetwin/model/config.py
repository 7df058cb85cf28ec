"""Settings and tolerances of the model stage, kept in one documented place."""

from __future__ import annotations

from dataclasses import dataclass

from bridgetwin.core.errors import ParameterError


@dataclass(frozen=True)
class ModelSettings:
    """How the IFC model is written.

    project_name : IfcProject Name; also seeds the stable GlobalIds (same name and same
        meshes -> same GlobalIds on every run)
    epsg : EPSG code of the project CRS (a projected CRS), e.g. 2056 for Swiss LV95;
        None = the scan's local engineering frame: no IfcMapConversion, the coordinates
        are written as they are
    origin : (x, y, z) local origin in the project CRS, metres; None = the centre of all
        meshes' plan bounding box rounded to ``origin_step`` and the lowest vertex rounded
        down to ``height_step``, so the model starts at z = 0. Vertices are written
        relative to it and IfcMapConversion Eastings/Northings/OrthogonalHeight carry it
        (the local frame without a CRS keeps origin (0, 0, 0) unless one is given).
    origin_step : rounding of the automatic origin in plan, metres
    height_step : rounding (down) of the automatic origin's height, metres
    point_cloud : the source point cloud, linked as a document (path or URI), or None
    report : the report, linked as a document (path or URI), or None
    document_base : folder that relative document locations start from (the IFC file's
        folder); a point cloud or report given as a path is written relative to it
    language : language of element and spatial names: "en" (default), "de", "fr", "it"
    author, organisation : written in the file header (FILE_NAME author, organization,
        authorization) and as the IfcProject's owning person and organisation; None = empty
    alignment_tolerance : largest wanted distance of an axis point from the fitted
        alignment (lines, arcs, gradients), metres; an estimated axis is noisy at about
        0.1 m, so a smaller value makes the alignment follow the noise
    alignment_extension : the alignment is carried on along its end tangents to cover
        the elements beyond the axis's ends (an estimated axis stops with the deck, the
        abutments and approach slabs lie past it), at most this far, metres; an element
        whose centre lies further is an error
    merge_tolerance : vertices closer than this are merged before writing, metres
    min_face_area : triangles smaller than this are dropped as degenerate, square metres
    application : name written as the authoring application in the file header
    """

    project_name: str = "bridgetwin"
    epsg: int | None = 2056
    origin: tuple[float, float, float] | None = None
    origin_step: float = 100.0
    height_step: float = 0.1
    point_cloud: str | None = None
    report: str | None = None
    document_base: str | None = None
    language: str = "en"
    author: str | None = None
    organisation: str | None = None
    alignment_tolerance: float = 0.2
    alignment_extension: float = 30.0
    merge_tolerance: float = 1e-6
    min_face_area: float = 1e-12
    application: str = "bridgetwin"

    def __post_init__(self) -> None:
        if not self.project_name.strip():
            raise ParameterError("project_name: must not be empty; give the bridge project a name")
        if self.origin_step <= 0 or self.height_step <= 0:
            raise ParameterError(
                f"origin_step / height_step: must be > 0 metres, got {self.origin_step} / {self.height_step}"
            )
        check_language(self.language)
        if self.alignment_tolerance <= 0 or self.alignment_extension < 0:
            raise ParameterError("alignment_tolerance must be > 0 and alignment_extension >= 0 metres")
        if self.merge_tolerance < 0 or self.min_face_area < 0:
            raise ParameterError("merge_tolerance / min_face_area: must be >= 0")
        if self.origin is not None and len(self.origin) != 3:
            raise ParameterError(f"origin: needs (x, y, z), got {self.origin!r}")


#: languages element and spatial names can be written in
LANGUAGES = ("en", "de", "fr", "it")


def check_language(language: str) -> str:
    """``language`` if it is one of :data:`LANGUAGES`; ParameterError naming it otherwise."""
    if language not in LANGUAGES:
        raise ParameterError(
            f"language: '{language}' is not a language bridgetwin names elements in; "
            f"use one of {', '.join(LANGUAGES)} ([model] language in project.toml, --language)"
        )
    return language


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
