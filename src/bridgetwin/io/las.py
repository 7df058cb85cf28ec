"""LAS 1.2/1.4 and LAZ point clouds with laspy (LAZ through lazrs).

What a bridgetwin LAS file holds:

- coordinates at ``CloudIOConfig.las_scale`` (1 mm) with offsets at the cloud's origin
  (or the floored minimum when the origin is zero or too far from the points);
- ``classification`` = class label; ``instance`` (int32 extra dimension) = instance id;
  ``NormalX``/``NormalY``/``NormalZ`` (float32 extra dimensions) = normals;
- a JSON VLR (user_id ``bridgetwin``, record_id 1) with the class table, the origin, the
  CRS and which attributes the cloud carries, so a reader knows a zero classification
  from "not labeled";
- the CRS also as a standard WKT (1.4) or GeoTIFF keys (1.2) VLR, written by laspy with
  pyproj, so other tools show it (a CRS pyproj does not know travels in the JSON VLR only).

Files from other tools (no bridgetwin VLR) are read with the ASPRS class table; which
attributes they carry is decided from the point format alone (intensity and classification
always, colour when the format has it), so every chunk of a file has the same attributes.
"""

from __future__ import annotations

import json
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from bridgetwin.core.errors import InputFileError, ParameterError, describe_error
from bridgetwin.core.types import PointCloud
from bridgetwin.io.atomic import atomic_path
from bridgetwin.io.columns import cloud_from_columns
from bridgetwin.io.registry import CloudFormat, register_format
from bridgetwin.io.config import DEFAULT_IO, CloudIOConfig
from bridgetwin.io.schema import CLOUD_META, parse_metadata

VLR_USER_ID = "bridgetwin"
VLR_RECORD_ID = 1
NORMAL_DIMS = ("NormalX", "NormalY", "NormalZ")
INSTANCE_DIM = "instance"
ATTRIBUTES = ("intensity", "rgb", "normals", "label", "instance")
_POINT_FORMATS = {("1.4", False): 6, ("1.4", True): 7, ("1.2", False): 1, ("1.2", True): 3}
_MAX_CLASS = {"1.4": 255, "1.2": 31}

ASPRS_CLASSES: dict[int, str] = {
    0: "never_classified",
    1: "unclassified",
    2: "ground",
    3: "low_vegetation",
    4: "medium_vegetation",
    5: "high_vegetation",
    6: "building",
    7: "low_point",
    8: "reserved",
    9: "water",
    10: "rail",
    11: "road_surface",
    12: "reserved",
    13: "wire_guard",
    14: "wire_conductor",
    15: "transmission_tower",
    16: "wire_connector",
    17: "bridge_deck",
    18: "high_noise",
}


@dataclass(frozen=True)
class LasInfo:
    """What a LAS/LAZ header and its VLRs say, without reading the points.

    count : number of points
    bounds : (2, 3) float64, metres, file CRS; row 0 minimum, row 1 maximum
    point_format : LAS point format id; version : "1.2", "1.4", ...
    compressed : True for LAZ
    classes : class id -> name (bridgetwin VLR; else the ASPRS table)
    origin : (3,) float64 local origin (bridgetwin VLR; else the header offsets)
    crs : CRS identifier ("EPSG:2056" or WKT) or None
    attributes : attributes a reader returns (from the VLR; else from the point format)
    dimensions : every dimension name of the point format, extra bytes included
    """

    path: Path
    count: int
    bounds: np.ndarray
    point_format: int
    version: str
    compressed: bool
    classes: dict[int, str]
    origin: np.ndarray
    crs: str | None
    attributes: tuple[str, ...]
    dimensions: tuple[str, ...]
    bridgetwin: bool


def _laspy():
    import laspy

    return laspy


def _open_error(path: Path, error: Exception) -> InputFileError:
    return InputFileError(
        f"{path}: not a readable LAS/LAZ file ({describe_error(error)}); "
        "the file may be truncated or corrupt, export it again"
    )


# --- metadata --------------------------------------------------------------------------


def _crs_id(crs) -> str | None:
    """'EPSG:<code>' of a pyproj CRS when it has one, else its WKT."""
    if crs is None:
        return None
    epsg = crs.to_epsg()
    return f"EPSG:{epsg}" if epsg is not None else crs.to_wkt()


def _read_meta(path: Path, header) -> dict | None:
    """The checked bridgetwin VLR of a LAS header (see :data:`schema.CLOUD_META`), or None
    when the file has none; a VLR of another shape is an InputFileError."""
    for vlr in header.vlrs:
        if vlr.user_id == VLR_USER_ID and vlr.record_id == VLR_RECORD_ID:
            return parse_metadata(
                bytes(vlr.record_data),
                CLOUD_META,
                where=f"{path}: the bridgetwin VLR (user id '{VLR_USER_ID}', record {VLR_RECORD_ID})",
                remedy="write the file again with bridgetwin, or remove that VLR to read it as a plain LAS file",
            )
    return None


def _header_crs(header) -> str | None:
    try:
        return _crs_id(header.parse_crs())
    except Exception:  # pyproj/laspy raise several types for unparsable CRS records
        return None


def _meta_vlr(classes: dict[int, str], origin: np.ndarray, crs: str | None, attributes):
    laspy = _laspy()
    payload = {
        "classes": {str(k): v for k, v in sorted(classes.items())},
        "origin": [float(v) for v in origin],
        "crs": crs,
        "attributes": list(attributes),
    }
    return laspy.VLR(
        user_id=VLR_USER_ID,
        record_id=VLR_RECORD_ID,
        description="bridgetwin class table",
        record_data=json.dumps(payload).encode("utf-8"),
    )


# --- header ---------------------------------------------------------------------------


def _check_version(version: str) -> str:
    if version not in _MAX_CLASS:
        raise ParameterError(f"LAS version: got {version!r}; use '1.4' or '1.2'")
    return version


def _offsets(origin: np.ndarray, xyz: np.ndarray, scale: float) -> np.ndarray:
    """Header offsets: the origin when set and every point fits int32 counts around it,
    else the floored minimum of the points."""
    limit = 0.9 * np.iinfo(np.int32).max * scale
    if len(xyz) == 0:
        return np.asarray(origin, dtype=np.float64)
    if np.any(origin != 0):
        span = np.abs(np.concatenate([xyz.min(axis=0) - origin, xyz.max(axis=0) - origin]))
        if span.max() < limit:
            return np.asarray(origin, dtype=np.float64)
    low = np.floor(xyz.min(axis=0))
    if np.any(xyz.max(axis=0) - low >= limit):
        raise ParameterError(
            "LAS scale: the cloud spans more than the int32 range at "
            f"{scale} m; split it or use a coarser las_scale"
        )
    return low


def _make_header(
    attributes: Sequence[str],
    classes: dict[int, str],
    origin: np.ndarray,
    crs: str | None,
    offsets: np.ndarray,
    version: str,
    config: CloudIOConfig,
):
    laspy = _laspy()
    point_format = _POINT_FORMATS[(version, "rgb" in attributes)]
    header = laspy.LasHeader(point_format=point_format, version=version)
    header.scales = np.full(3, config.las_scale)
    header.offsets = offsets
    extra = []
    if "instance" in attributes:
        extra.append(laspy.ExtraBytesParams(name=INSTANCE_DIM, type=np.int32))
    if "normals" in attributes:
        extra.extend(laspy.ExtraBytesParams(name=name, type=np.float32) for name in NORMAL_DIMS)
    if extra:
        header.add_extra_dims(extra)
    header.vlrs.append(_meta_vlr(classes, origin, crs, attributes))
    if crs is not None:
        _add_crs(header, crs)
    return header


def _add_crs(header, crs: str) -> None:
    import pyproj

    try:
        parsed = pyproj.CRS.from_user_input(crs)
    except pyproj.exceptions.CRSError:
        return  # the identifier still travels in the bridgetwin VLR
    header.add_crs(parsed)


def _check_labels(cloud: PointCloud, version: str) -> None:
    if cloud.label is None or len(cloud) == 0:
        return
    top = int(cloud.label.max())
    if top > _MAX_CLASS[version]:
        raise ParameterError(
            f"LAS version {version}: class label {top} does not fit (0-{_MAX_CLASS[version]}); "
            "write LAS 1.4 (version='1.4') or renumber the classes"
        )


def _fill_record(record, cloud: PointCloud, attributes: Sequence[str]) -> None:
    """Copy ``cloud``'s arrays into a laspy point record of the same length."""
    record.x = cloud.xyz[:, 0]
    record.y = cloud.xyz[:, 1]
    record.z = cloud.xyz[:, 2]
    record.return_number = np.ones(len(cloud), dtype=np.uint8)
    record.number_of_returns = np.ones(len(cloud), dtype=np.uint8)
    if "intensity" in attributes:
        record.intensity = cloud.intensity
    if "rgb" in attributes:
        record.red, record.green, record.blue = cloud.rgb.T
    if "label" in attributes:
        record.classification = cloud.label
    if "instance" in attributes:
        record[INSTANCE_DIM] = cloud.instance
    if "normals" in attributes:
        for axis, name in enumerate(NORMAL_DIMS):
            record[name] = cloud.normals[:, axis]


def _check_scaled(xyz: np.ndarray, offsets: np.ndarray, scale: float, path: Path) -> None:
    if len(xyz) == 0:
        return
    counts = np.abs(np.concatenate([xyz.min(axis=0), xyz.max(axis=0)]) - np.tile(offsets, 2))
    if counts.max() / scale >= np.iinfo(np.int32).max:
        raise ParameterError(
            f"{path}: points lie more than {np.iinfo(np.int32).max * scale:.0f} m from the "
            "file offsets (the origin, or the first chunk's minimum); pass origin= near the points"
        )


# --- writing ----------------------------------------------------------------------------


def write_las(
    cloud: PointCloud,
    path: str | Path,
    *,
    version: str | None = None,
    config: CloudIOConfig = DEFAULT_IO,
) -> Path:
    """Write ``cloud`` as LAS or LAZ (by extension); returns the path.

    version : "1.4" (point format 6, or 7 with rgb; default) or "1.2" (format 1 or 3,
        class labels 0-31 only)
    Coordinates are stored at ``config.las_scale`` metres. Written atomically.
    """
    path = Path(path)
    version = _check_version(version or config.las_version)
    _check_labels(cloud, version)
    attributes = cloud.attributes()
    offsets = _offsets(cloud.origin, cloud.xyz, config.las_scale)
    header = _make_header(attributes, cloud.classes, cloud.origin, cloud.crs, offsets, version, config)
    laspy = _laspy()
    record = laspy.ScaleAwarePointRecord.zeros(len(cloud), header=header)
    _fill_record(record, cloud, attributes)
    with atomic_path(path) as tmp:
        with laspy.open(tmp, mode="w", header=header, do_compress=_is_laz(path)) as writer:
            writer.write_points(record)
    return path


def _is_laz(path: Path) -> bool:
    return path.suffix.lower() == ".laz"


class LasChunkWriter:
    """Append point clouds chunk by chunk to one LAS/LAZ file, atomically.

    >>> with LasChunkWriter("out.laz", classes, origin, crs) as writer:  # doctest: +SKIP
    ...     for chunk in iter_las_chunks("in.laz"):
    ...         writer.write(chunk)

    classes : class id -> name, stored in the bridgetwin VLR
    origin : (3,) float64 local origin, metres, CRS; also the header offsets unless it is
        zero (then the floored minimum of the first chunk)
    crs : CRS identifier or None
    extra : attributes every chunk carries besides xyz (names from
        :meth:`PointCloud.attributes`); None = those of the first chunk. Attributes a chunk
        has beyond ``extra`` are not written; a chunk missing one is a ParameterError.
    version : "1.4" (default) or "1.2"

    The file appears under ``path`` only when the ``with`` block ends without an error.
    """

    def __init__(
        self,
        path: str | Path,
        classes: dict[int, str],
        origin: np.ndarray | Sequence[float] = (0.0, 0.0, 0.0),
        crs: str | None = None,
        extra: Sequence[str] | None = None,
        *,
        version: str | None = None,
        config: CloudIOConfig = DEFAULT_IO,
    ) -> None:
        self.path = Path(path)
        self.classes = {int(k): str(v) for k, v in classes.items()}
        self.origin = np.asarray(origin, dtype=np.float64).reshape(3)
        self.crs = crs
        self.version = _check_version(version or config.las_version)
        self.config = config
        if extra is not None:
            unknown = sorted(set(extra) - set(ATTRIBUTES))
            if unknown:
                raise ParameterError(
                    f"LasChunkWriter extra: unknown attribute(s) {unknown}; use some of {list(ATTRIBUTES)}"
                )
            extra = tuple(name for name in ATTRIBUTES if name in extra)
        self.extra = extra
        self.count = 0
        self._atomic = None
        self._tmp: Path | None = None
        self._writer = None
        self._header = None

    def __enter__(self) -> LasChunkWriter:
        self._atomic = atomic_path(self.path)
        self._tmp = self._atomic.__enter__()
        return self

    def __exit__(self, exc_type, exc, tb) -> bool:
        try:
            if self._writer is None and exc_type is None:
                self._start(PointCloud(np.zeros((0, 3)), classes=self.classes))
            if self._writer is not None:
                self._writer.close()
        except BaseException as error:
            self._atomic.__exit__(type(error), error, error.__traceback__)
            raise
        self._atomic.__exit__(exc_type, exc, tb)
        return False

    def _start(self, first: PointCloud) -> None:
        laspy = _laspy()
        attributes = self.extra if self.extra is not None else tuple(first.attributes())
        self.extra = attributes
        offsets = _offsets(self.origin, first.xyz, self.config.las_scale)
        self._header = _make_header(
            attributes, self.classes, self.origin, self.crs, offsets, self.version, self.config
        )
        self._writer = laspy.open(
            self._tmp, mode="w", header=self._header, do_compress=_is_laz(self.path)
        )

    def write(self, cloud: PointCloud) -> None:
        """Append the points of ``cloud`` (its classes/origin/crs are not consulted)."""
        if self._tmp is None:
            raise ParameterError("LasChunkWriter: use it in a 'with' block before write()")
        if self._writer is None:
            self._start(cloud)
        missing = [name for name in self.extra if getattr(cloud, name) is None]
        if missing:
            raise ParameterError(
                f"{self.path}: a chunk lacks {missing}, which the file declares; give every "
                "chunk the same attributes or set extra="
            )
        _check_labels(cloud, self.version)
        if len(cloud) == 0:
            return
        _check_scaled(cloud.xyz, self._header.offsets, self.config.las_scale, self.path)
        laspy = _laspy()
        record = laspy.ScaleAwarePointRecord.zeros(len(cloud), header=self._header)
        _fill_record(record, cloud, self.extra)
        self._writer.write_points(record)
        self.count += len(cloud)


# --- reading ----------------------------------------------------------------------------


# Fields of the LAS public header block (ASPRS LAS 1.0-1.4): name -> (offset, struct code)
_HEADER_FIELDS = {
    "version_minor": (25, "B"),
    "header_size": (94, "H"),
    "point_offset": (96, "I"),
    "vlr_count": (100, "I"),
    "point_format": (104, "B"),
    "record_length": (105, "H"),
    "legacy_count": (107, "I"),
    "evlr_start": (235, "Q"),
    "evlr_count": (243, "I"),
    "count": (247, "Q"),
    "scale_x": (131, "d"),
    "scale_y": (139, "d"),
    "scale_z": (147, "d"),
}
_VLR_HEADER_BYTES = 54
_EVLR_HEADER_BYTES = 60
# A LAZ point takes well above 1/32 of a byte even in a run of identical points; more
# points than this per compressed byte is a corrupt count, not a compressed file.
_LAZ_POINTS_PER_BYTE = 256


def _check_header_sizes(path: Path) -> None:
    """Refuse a LAS/LAZ file whose header announces more VLRs, EVLRs or points than the
    file can hold, before laspy loops over or allocates for them (a flipped count), or a
    scale factor of 0 (every point would be read at the offset)."""
    import struct

    size = path.stat().st_size
    with open(path, "rb") as handle:
        head = handle.read(375)
    if len(head) < 227 or head[:4] != b"LASF":
        return  # laspy names what is wrong with these
    field = {
        name: struct.unpack_from("<" + code, head, offset)[0] if offset + struct.calcsize(code) <= len(head) else 0
        for name, (offset, code) in _HEADER_FIELDS.items()
    }
    fourteen = field["version_minor"] >= 4 and field["header_size"] >= 375
    count = field["count"] if fourteen else field["legacy_count"]
    problem = None
    scales = (field["scale_x"], field["scale_y"], field["scale_z"])
    if 0.0 in scales:
        problem = f"the header's scale factors are {scales}; a scale of 0 puts every point at the offset"
    elif not field["header_size"] <= field["point_offset"] <= size:
        problem = f"the point data starts at byte {field['point_offset']} of a {size}-byte file"
    elif field["vlr_count"] * _VLR_HEADER_BYTES > field["point_offset"] - field["header_size"]:
        problem = f"{field['vlr_count']} VLRs do not fit before the point data"
    elif fourteen and field["evlr_count"] and (
        field["evlr_start"] > size or field["evlr_count"] * _EVLR_HEADER_BYTES > size - field["evlr_start"]
    ):
        problem = f"{field['evlr_count']} extended VLRs at byte {field['evlr_start']} do not fit in the file"
    else:
        room = size - field["point_offset"]
        compressed = bool(field["point_format"] & 0xC0)
        if compressed:
            fits = count <= room * _LAZ_POINTS_PER_BYTE
        else:
            fits = count * field["record_length"] <= room
        if not fits:
            problem = (
                f"the header announces {count} points of {field['record_length']} bytes, "
                f"more than its {room} bytes of point data hold"
            )
    if problem is not None:
        raise InputFileError(
            f"{path}: not a readable LAS/LAZ file ({problem}); the file is truncated or "
            "its header is corrupt, export it again"
        )


def _open_reader(path: Path):
    """An open laspy reader of ``path``; a missing or unreadable file is an InputFileError."""
    if not path.is_file():
        raise InputFileError(f"{path}: LAS/LAZ file not found; check the path")
    _check_header_sizes(path)
    try:
        return _laspy().open(path)
    except Exception as error:  # laspy/lazrs raise many types for broken files
        raise _open_error(path, error) from None


def las_info(path: str | Path) -> LasInfo:
    """Header and VLR facts of a LAS/LAZ file, without reading its points."""
    path = Path(path)
    with _open_reader(path) as reader:
        return _info_from_header(path, reader.header)


def _info_from_header(path: Path, header) -> LasInfo:
    meta = _read_meta(path, header)
    dimensions = tuple(header.point_format.dimension_names)
    if meta is not None:
        classes = dict(meta.get("classes", {}))
        origin = np.asarray(meta.get("origin", header.offsets), dtype=np.float64)
        crs = meta.get("crs") or _header_crs(header)
        attributes = tuple(a for a in meta.get("attributes", ()) if a in ATTRIBUTES)
    else:
        classes = dict(ASPRS_CLASSES)
        origin = np.asarray(header.offsets, dtype=np.float64)
        crs = _header_crs(header)
        attributes = _foreign_attributes(dimensions)
    return LasInfo(
        path=path,
        count=int(header.point_count),
        bounds=np.array([header.mins, header.maxs], dtype=np.float64),
        point_format=int(header.point_format.id),
        version=str(header.version),
        compressed=bool(header.are_points_compressed),
        classes=classes,
        origin=origin,
        crs=crs,
        attributes=attributes,
        dimensions=dimensions,
        bridgetwin=meta is not None,
    )


def _foreign_attributes(dimensions: tuple[str, ...]) -> tuple[str, ...]:
    """Attributes of a file without the bridgetwin VLR, from its point format."""
    names = ["intensity", "label"]
    if "red" in dimensions:
        names.append("rgb")
    if all(name in dimensions for name in NORMAL_DIMS):
        names.append("normals")
    if INSTANCE_DIM in dimensions:
        names.append("instance")
    return tuple(name for name in ATTRIBUTES if name in names)


def _cloud_from_points(points, info: LasInfo, path: Path) -> PointCloud:
    """A PointCloud from a laspy point record and the file's metadata."""
    xyz = np.column_stack([np.asarray(points.x), np.asarray(points.y), np.asarray(points.z)])
    wanted = set(info.attributes)
    intensity = np.asarray(points.intensity) if "intensity" in wanted else None
    rgb = None
    if "rgb" in wanted and "red" in info.dimensions:
        rgb = np.column_stack([points.red, points.green, points.blue])
    label = np.asarray(points.classification) if "label" in wanted else None
    instance = None
    if "instance" in wanted and INSTANCE_DIM in info.dimensions:
        instance = np.asarray(points[INSTANCE_DIM])
    normals = None
    if "normals" in wanted and all(n in info.dimensions for n in NORMAL_DIMS):
        normals = np.column_stack([np.asarray(points[n]) for n in NORMAL_DIMS])
    return cloud_from_columns(
        path, xyz, intensity=intensity, rgb=rgb, normals=normals, label=label, instance=instance,
        classes=info.classes, origin=info.origin, crs=info.crs,
    )


def read_las(path: str | Path) -> PointCloud:
    """Read a whole LAS/LAZ file into a :class:`PointCloud` (see the module docstring)."""
    path = Path(path)
    with _open_reader(path) as reader:
        info = _info_from_header(path, reader.header)
        try:
            points = reader.read_points(info.count)
        except Exception as error:  # laspy/lazrs raise many types for broken files
            raise _open_error(path, error) from None
    if len(points) != info.count:
        raise InputFileError(
            f"{path}: header announces {info.count} points but only {len(points)} could be "
            "read; the file is truncated, export it again"
        )
    return _cloud_from_points(points, info, path)


def iter_las_chunks(
    path: str | Path, chunk_size: int | None = None, *, config: CloudIOConfig = DEFAULT_IO
) -> Iterator[PointCloud]:
    """Yield the points of a LAS/LAZ file as clouds of at most ``chunk_size`` points.

    Each chunk carries the file's class table, origin and CRS, so chunks can be processed
    and written independently. A file with 0 points yields nothing.
    """
    path = Path(path)
    chunk_size = config.chunk_size if chunk_size is None else int(chunk_size)
    if chunk_size <= 0:
        raise ParameterError(f"chunk_size: must be > 0 points, got {chunk_size}")
    reader = _open_reader(path)
    with reader:
        info = _info_from_header(path, reader.header)
        done = 0
        iterator = reader.chunk_iterator(chunk_size)
        while done < info.count:
            try:
                points = next(iterator)
            except StopIteration:
                points = None
            except Exception as error:  # laspy/lazrs raise many types for broken files
                raise _open_error(path, error) from None
            if points is None or len(points) == 0:
                raise InputFileError(
                    f"{path}: header announces {info.count} points but only {done} could be "
                    "read; the file is truncated, export it again"
                )
            done += len(points)
            yield _cloud_from_points(points, info, path)


register_format(CloudFormat("LAS", (".las", ".laz"), read_las, write_las))
