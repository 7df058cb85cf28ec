"""E57 point clouds through pye57's bindings of libE57Format.

Reading merges every scan of the file into one cloud in the file's world frame: each
scan's points are rotated by its pose quaternion and shifted by its pose translation.
Intensity is rescaled from the scan's ``intensityLimits`` to 0-65535 and colour from its
``colorLimits`` to 0-65535; an attribute survives the merge when every scan has it.

Writing stores coordinates as 64-bit floats (no precision loss in any CRS), intensity
and colour as integers, and — in the ``bridgetwin`` E57 extension — the class label
(``bridgetwin:label``, 0-255), the instance id (``bridgetwin:instance``) and, at the file
root, the class table, origin and CRS as JSON strings (``bridgetwin:classes``,
``bridgetwin:meta``). Other E57 readers ignore the extension fields.
"""

from __future__ import annotations

import json
import uuid
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from bridgetwin.core.errors import InputFileError, ParameterError, describe_error
from bridgetwin.core.types import PointCloud
from bridgetwin.io.atomic import atomic_path
from bridgetwin.io.columns import cloud_from_columns
from bridgetwin.io.registry import CloudFormat, register_format
from bridgetwin.io.schema import CLOUD_META, class_table, parse_metadata, parse_value

EXTENSION_PREFIX = "bridgetwin"
EXTENSION_URI = "urn:bridgetwin:e57:1.0"
LABEL_FIELD = f"{EXTENSION_PREFIX}:label"
INSTANCE_FIELD = f"{EXTENSION_PREFIX}:instance"
CLASSES_NODE = f"{EXTENSION_PREFIX}:classes"
META_NODE = f"{EXTENSION_PREFIX}:meta"
IDENTITY_QUATERNION = (1.0, 0.0, 0.0, 0.0)
_U16 = 65535
# numpy type of the read/write buffer of each point field (libE57 converts to it)
_BUFFER_TYPES = {
    "cartesianX": np.float64,
    "cartesianY": np.float64,
    "cartesianZ": np.float64,
    "sphericalRange": np.float64,
    "sphericalAzimuth": np.float64,
    "sphericalElevation": np.float64,
    "intensity": np.float64,
    "colorRed": np.uint16,
    "colorGreen": np.uint16,
    "colorBlue": np.uint16,
    "cartesianInvalidState": np.int8,
    "sphericalInvalidState": np.int8,
    LABEL_FIELD: np.uint8,
    INSTANCE_FIELD: np.longlong,  # libE57's buffers take 'q', not numpy's int64 'l'
}
_COLOURS = ("colorRed", "colorGreen", "colorBlue")


@dataclass(frozen=True, eq=False)
class E57Scan:
    """One scan of an E57 file: points in the scanner frame and the scanner's pose.

    cloud : the points in the scan's own frame, metres, with optional intensity, rgb,
        label and instance
    rotation : (4,) float64 unit quaternion (w, x, y, z), scan frame -> world frame
    translation : (3,) float64, metres, position of the scan origin in the world frame
    name : scan name stored in the file
    """

    cloud: PointCloud
    rotation: np.ndarray = field(default_factory=lambda: np.array(IDENTITY_QUATERNION))
    translation: np.ndarray = field(default_factory=lambda: np.zeros(3))
    name: str = "scan"

    def __post_init__(self) -> None:
        rotation = np.asarray(self.rotation, dtype=np.float64).reshape(4)
        norm = float(np.sqrt(np.sum(rotation**2)))
        if not np.isfinite(norm) or abs(norm - 1.0) > 1e-6:
            raise ParameterError(
                f"E57 scan {self.name}: rotation must be a unit quaternion (w, x, y, z), "
                f"its norm is {norm:.6g}"
            )
        translation = np.asarray(self.translation, dtype=np.float64).reshape(3)
        object.__setattr__(self, "rotation", rotation)
        object.__setattr__(self, "translation", translation)


def _pye57():
    import pye57

    return pye57


def rotation_matrix(quaternion: np.ndarray) -> np.ndarray:
    """(3, 3) rotation matrix of a unit quaternion (w, x, y, z)."""
    w, x, y, z = np.asarray(quaternion, dtype=np.float64) / np.sqrt(np.sum(np.square(quaternion)))
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def apply_pose(points: np.ndarray, quaternion: np.ndarray, translation: np.ndarray) -> np.ndarray:
    """World coordinates R @ p + t of (N, 3) float64 scan-frame points, metres."""
    matrix = rotation_matrix(quaternion)
    world = np.empty(points.shape, dtype=np.float64)
    for row in range(3):
        world[:, row] = (
            matrix[row, 0] * points[:, 0]
            + matrix[row, 1] * points[:, 1]
            + matrix[row, 2] * points[:, 2]
            + translation[row]
        )
    return world


# --- reading ----------------------------------------------------------------------------


def _corrupt(path: Path, error: Exception | str) -> InputFileError:
    reason = error if isinstance(error, str) else describe_error(error)
    return InputFileError(
        f"{path}: not a readable E57 file ({reason}); the file may be truncated or "
        "corrupt, export it again"
    )


def _has_extension(image_file) -> bool:
    return any(
        image_file.extensionsPrefix(i) == EXTENSION_PREFIX
        for i in range(image_file.extensionsCount())
    )


def _root_text(e57, name: str) -> str | None:
    """The string of the bridgetwin root node ``name``, or None when the file has none."""
    if not _has_extension(e57.image_file) or not e57.root.isDefined(name):
        return None
    value = e57.root[name].value()
    return value if isinstance(value, str) else ""


def _metadata(e57, path: Path) -> dict:
    """Class table, origin and CRS from the bridgetwin root nodes, checked (see
    :mod:`bridgetwin.io.schema`); defaults where the file has none."""
    remedy = "write the file again with bridgetwin, or remove that node"
    classes = _root_text(e57, CLASSES_NODE)
    if classes is not None:
        classes = parse_value(classes, class_table, where=f"{path}: the E57 node '{CLASSES_NODE}'", remedy=remedy)
    extra = _root_text(e57, META_NODE)
    if extra is not None:
        extra = parse_metadata(extra, CLOUD_META, where=f"{path}: the E57 node '{META_NODE}'", remedy=remedy)
    extra = extra or {}
    return {
        "classes": {0: "unlabeled"} if classes is None else classes,
        "origin": extra.get("origin", (0.0, 0.0, 0.0)),
        "crs": extra.get("crs"),
    }


def _limits(header, node: str, low: str, high: str) -> tuple[float, float] | None:
    if node not in header.scan_fields:
        return None
    return float(header[node][low].value()), float(header[node][high].value())


def _read_fields(e57, header, names: list[str], path: Path) -> dict[str, np.ndarray]:
    """Every point of the scan for the point fields ``names``, as numpy arrays."""
    libe57 = _pye57().libe57
    count = header.point_count
    data = {name: np.empty(count, dtype=_BUFFER_TYPES[name]) for name in names}
    buffers = libe57.VectorSourceDestBuffer()
    for name, array in data.items():
        buffers.append(libe57.SourceDestBuffer(e57.image_file, name, array, count, True, True))
    reader = header.points.reader(buffers)
    read = reader.read() if count else 0
    reader.close()
    if read != count:
        raise _corrupt(path, f"scan announces {count} points, {read} could be read")
    return data


def _scan_xyz(data: dict) -> np.ndarray:
    if "cartesianX" in data:
        return np.column_stack([data["cartesianX"], data["cartesianY"], data["cartesianZ"]])
    r = data["sphericalRange"]
    az = data["sphericalAzimuth"]
    el = data["sphericalElevation"]
    return np.column_stack([r * np.cos(el) * np.cos(az), r * np.cos(el) * np.sin(az), r * np.sin(el)])


def _scan_intensity(data: dict, header) -> np.ndarray | None:
    if "intensity" not in data:
        return None
    values = data["intensity"]
    limits = _limits(header, "intensityLimits", "intensityMinimum", "intensityMaximum")
    if limits is None:
        limits = (0.0, 1.0) if len(values) and values.max() <= 1.0 else (0.0, float(_U16))
    low, high = limits
    scaled = (values - low) / (high - low) * _U16 if high > low else np.zeros_like(values)
    return np.clip(np.rint(scaled), 0, _U16).astype(np.uint16)


def _scan_rgb(data: dict, header) -> np.ndarray | None:
    if not all(name in data for name in _COLOURS):
        return None
    limits = _limits(header, "colorLimits", "colorRedMinimum", "colorRedMaximum") or (0, 255)
    rgb = np.column_stack([data[name] for name in _COLOURS]).astype(np.float64)
    scale = _U16 / limits[1] if limits[1] > 0 else 1.0
    return np.clip(np.rint(rgb * scale), 0, _U16).astype(np.uint16)


def _read_scan(e57, index: int, path: Path, meta: dict) -> PointCloud:
    header = e57.get_header(index)
    fields = [name for name in header.point_fields if name in _BUFFER_TYPES]
    if not {"cartesianX", "cartesianY", "cartesianZ"} <= set(fields) and not {
        "sphericalRange", "sphericalAzimuth", "sphericalElevation"
    } <= set(fields):
        raise _corrupt(path, f"scan {index} has neither cartesian nor spherical coordinates")
    data = _read_fields(e57, header, fields, path)
    for state in ("cartesianInvalidState", "sphericalInvalidState"):
        if state in data:
            valid = data.pop(state) == 0
            data = {name: values[valid] for name, values in data.items()}
    xyz = _scan_xyz(data)
    if header.has_pose():
        xyz = apply_pose(xyz, header.rotation, header.translation)
    return cloud_from_columns(
        path, xyz, intensity=_scan_intensity(data, header), rgb=_scan_rgb(data, header),
        label=data.get(LABEL_FIELD), instance=data.get(INSTANCE_FIELD),
        classes=meta["classes"], origin=meta["origin"], crs=meta["crs"],
    )


def read_e57(path: str | Path) -> PointCloud:
    """Read every scan of an E57 file, each moved to the world frame by its pose, merged.

    Returns xyz (N, 3) float64 metres (world frame of the file); intensity and rgb
    (0-65535), label and instance when every scan has them; class table, origin and CRS
    from the bridgetwin extension when present.
    """
    path = Path(path)
    if not path.is_file():
        raise InputFileError(f"{path}: E57 file not found; check the path")
    pye57 = _pye57()
    try:
        with pye57.E57(str(path), mode="r") as e57:
            meta = _metadata(e57, path)
            parts = [_read_scan(e57, index, path, meta) for index in range(e57.scan_count)]
    except InputFileError:
        raise
    except Exception as error:  # libE57 raises E57Exception/RuntimeError for broken files
        raise _corrupt(path, error) from None
    if not parts:
        return cloud_from_columns(path, np.zeros((0, 3)), **meta)
    return PointCloud.concatenate(parts)


# --- writing ----------------------------------------------------------------------------


def write_e57(cloud: PointCloud, path: str | Path) -> Path:
    """Write ``cloud`` as a one-scan E57 file with an identity pose; returns the path."""
    cloud.require_points("writing an E57 file")
    return write_e57_scans([E57Scan(cloud, name=Path(path).stem)], path, meta=cloud)


def write_e57_scans(
    scans: Sequence[E57Scan], path: str | Path, meta: PointCloud | None = None
) -> Path:
    """Write several scans, each with its pose, to one E57 file; returns the path.

    scans : the scans, points in their own frame (see :class:`E57Scan`)
    meta : the cloud whose class table, origin and CRS go to the file (default: the
        first scan's cloud)
    """
    path = Path(path)
    if not scans:
        raise ParameterError(f"{path}: no scans given; an E57 file needs at least one scan")
    for scan in scans:
        scan.cloud.require_points(f"E57 scan '{scan.name}'")
    meta = scans[0].cloud if meta is None else meta
    pye57 = _pye57()
    with atomic_path(path) as tmp:
        tmp.unlink()  # libE57 creates the file itself
        with pye57.E57(str(tmp), mode="w") as e57:
            _write_root(e57, meta)
            for scan in scans:
                _write_scan(e57, scan)
    return path


def _write_root(e57, meta: PointCloud) -> None:
    libe57 = _pye57().libe57
    image_file = e57.image_file
    image_file.extensionsAdd(EXTENSION_PREFIX, EXTENSION_URI)
    classes = {str(k): v for k, v in sorted(meta.classes.items())}
    extra = {"origin": [float(v) for v in meta.origin], "crs": meta.crs}
    e57.root.set(CLASSES_NODE, libe57.StringNode(image_file, json.dumps(classes)))
    e57.root.set(META_NODE, libe57.StringNode(image_file, json.dumps(extra)))


def _columns(cloud: PointCloud) -> dict[str, np.ndarray]:
    """Point field name -> contiguous buffer array of ``cloud``."""
    columns = {
        name: np.ascontiguousarray(cloud.xyz[:, axis], dtype=np.float64)
        for axis, name in enumerate(("cartesianX", "cartesianY", "cartesianZ"))
    }
    if cloud.intensity is not None:
        columns["intensity"] = cloud.intensity.copy()
    if cloud.rgb is not None:
        rgb = cloud.rgb // 257 if not np.any(cloud.rgb % 257) else cloud.rgb
        for axis, name in enumerate(_COLOURS):
            columns[name] = np.ascontiguousarray(rgb[:, axis], dtype=np.uint16)
    if cloud.label is not None:
        columns[LABEL_FIELD] = cloud.label.copy()
    if cloud.instance is not None:
        columns[INSTANCE_FIELD] = cloud.instance.astype(np.longlong)
    return columns


def _write_scan(e57, scan: E57Scan) -> None:
    """Append ``scan`` to the file's data3D: header nodes, point prototype, then points."""
    libe57 = _pye57().libe57
    imf = e57.image_file
    columns = _columns(scan.cloud)
    node = _scan_node(libe57, imf, scan, columns)
    points = libe57.CompressedVectorNode(
        imf, _prototype(libe57, imf, scan.cloud, columns), libe57.VectorNode(imf, True)
    )
    node.set("points", points)
    e57.data3d.append(node)
    buffers = libe57.VectorSourceDestBuffer()
    for name, array in columns.items():
        buffers.append(libe57.SourceDestBuffer(imf, name, array, len(array), True, True))
    writer = points.writer(buffers)
    writer.write(len(scan.cloud))
    writer.close()


def _colour_max(cloud: PointCloud) -> int:
    """255 when the colours are 8-bit values times 257 (stored as 8 bit), else 65535."""
    return 255 if cloud.rgb is not None and not np.any(cloud.rgb % 257) else _U16


def _scan_node(libe57, imf, scan: E57Scan, columns: dict[str, np.ndarray]):
    """The scan's structure: name, bounds (scan frame), pose and attribute limits."""
    low, high = scan.cloud.xyz.min(axis=0), scan.cloud.xyz.max(axis=0)
    node = libe57.StructureNode(imf)
    node.set("guid", libe57.StringNode(imf, "{%s}" % uuid.uuid4()))
    node.set("name", libe57.StringNode(imf, scan.name))
    node.set("description", libe57.StringNode(imf, "bridgetwin point cloud"))
    bounds = libe57.StructureNode(imf)
    for axis, name in enumerate("xyz"):
        bounds.set(f"{name}Minimum", libe57.FloatNode(imf, float(low[axis])))
        bounds.set(f"{name}Maximum", libe57.FloatNode(imf, float(high[axis])))
    node.set("cartesianBounds", bounds)
    node.set("pose", _pose_node(libe57, imf, scan))
    if "intensity" in columns:
        node.set("intensityLimits", _limits_node(libe57, imf, ["intensity"], _U16))
    if "colorRed" in columns:
        node.set("colorLimits", _limits_node(libe57, imf, list(_COLOURS), _colour_max(scan.cloud)))
    return node


def _prototype(libe57, imf, cloud: PointCloud, columns: dict[str, np.ndarray]):
    """The point record: float64 coordinates, integer attributes with their ranges."""
    low, high = cloud.xyz.min(axis=0), cloud.xyz.max(axis=0)
    prototype = libe57.StructureNode(imf)
    for axis, name in enumerate(("cartesianX", "cartesianY", "cartesianZ")):
        lo, hi = float(low[axis]), float(high[axis])
        prototype.set(name, libe57.FloatNode(imf, lo, libe57.E57_DOUBLE, lo, hi))
    if "intensity" in columns:
        prototype.set("intensity", libe57.IntegerNode(imf, 0, 0, _U16))
    if "colorRed" in columns:
        for name in _COLOURS:
            prototype.set(name, libe57.IntegerNode(imf, 0, 0, _colour_max(cloud)))
    if LABEL_FIELD in columns:
        prototype.set(LABEL_FIELD, libe57.IntegerNode(imf, 0, 0, 255))
    if INSTANCE_FIELD in columns:
        values = columns[INSTANCE_FIELD]
        lo, hi = min(0, int(values.min())), max(0, int(values.max()))
        prototype.set(INSTANCE_FIELD, libe57.IntegerNode(imf, 0, lo, hi))
    return prototype


def _pose_node(libe57, imf, scan: E57Scan):
    pose = libe57.StructureNode(imf)
    rotation = libe57.StructureNode(imf)
    for name, value in zip("wxyz", scan.rotation):
        rotation.set(name, libe57.FloatNode(imf, float(value)))
    translation = libe57.StructureNode(imf)
    for name, value in zip("xyz", scan.translation):
        translation.set(name, libe57.FloatNode(imf, float(value)))
    pose.set("rotation", rotation)
    pose.set("translation", translation)
    return pose


def _limits_node(libe57, imf, fields: list[str], high: int):
    """``<field>Minimum`` = 0 and ``<field>Maximum`` = ``high`` for each field."""
    limits = libe57.StructureNode(imf)
    for name in fields:
        limits.set(f"{name}Minimum", libe57.IntegerNode(imf, 0))
        limits.set(f"{name}Maximum", libe57.IntegerNode(imf, high))
    return limits


register_format(CloudFormat("E57", (".e57",), read_e57, write_e57))
