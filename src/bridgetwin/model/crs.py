"""Coordinate reference systems: check an EPSG code before any work starts."""

from __future__ import annotations

from dataclasses import dataclass

from bridgetwin.core.errors import ParameterError


@dataclass(frozen=True)
class ProjectedCRS:
    """What IfcProjectedCRS needs to know about an EPSG projected CRS.

    code : EPSG code, e.g. 2056
    name : "EPSG:<code>", the IfcProjectedCRS Name
    description : the CRS name from the EPSG database, e.g. "CH1903+ / LV95"
    geodetic_datum : datum name, e.g. "CH1903+"
    projection : map projection name, or None
    axis_unit : unit name of the CRS axes, e.g. "metre"
    """

    code: int
    name: str
    description: str
    geodetic_datum: str | None
    projection: str | None
    axis_unit: str


def projected_crs(code: int) -> ProjectedCRS:
    """Look up EPSG ``code`` (pyproj's EPSG database); it must be a projected CRS in metres.

    Raises :class:`ParameterError` naming the code when it does not exist, is not
    projected, or does not use metres.
    """
    import pyproj
    from pyproj.exceptions import CRSError

    try:
        crs = pyproj.CRS.from_epsg(int(code))
    except CRSError:
        raise ParameterError(
            f"epsg: EPSG:{code} does not exist in the EPSG database; give the code of the "
            "project's projected CRS, e.g. 2056 (Swiss LV95)"
        ) from None
    if not crs.is_projected:
        raise ParameterError(
            f"epsg: EPSG:{code} ({crs.name}) is not a projected CRS; IfcMapConversion needs "
            "one in metres, e.g. 2056 (Swiss LV95) or a UTM zone"
        )
    units = {axis.unit_name for axis in crs.axis_info}
    if units != {"metre"}:
        raise ParameterError(
            f"epsg: EPSG:{code} ({crs.name}) uses {', '.join(sorted(units))}; bridgetwin "
            "works in metres, give a projected CRS in metres"
        )
    datum = crs.datum.name if crs.datum is not None else None
    projection = None
    if crs.coordinate_operation is not None:
        projection = crs.coordinate_operation.method_name
    return ProjectedCRS(
        code=int(code),
        name=f"EPSG:{int(code)}",
        description=crs.name,
        geodetic_datum=datum,
        projection=projection,
        axis_unit="metre",
    )


def epsg_of(crs: str | None) -> int | None:
    """The EPSG code of a CRS identifier ("EPSG:2056" or WKT), or None when it has none."""
    if crs is None:
        return None
    text = crs.strip()
    if text.upper().startswith("EPSG:") and text[5:].isdigit():
        return int(text[5:])
    import pyproj
    from pyproj.exceptions import CRSError

    try:
        return pyproj.CRS.from_user_input(text).to_epsg()
    except CRSError:
        return None


def to_wgs84(code: int, easting: float, northing: float) -> tuple[float, float]:
    """(latitude, longitude) in decimal degrees (WGS 84, EPSG:4326) of a point of
    EPSG ``code``; used for IfcSite RefLatitude / RefLongitude."""
    import pyproj

    transformer = pyproj.Transformer.from_crs(int(code), 4326, always_xy=True)
    longitude, latitude = transformer.transform(float(easting), float(northing))
    return float(latitude), float(longitude)
