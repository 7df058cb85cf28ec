"""PLY point clouds (binary little/big endian and ascii) with numpy structured arrays.

Vertex properties written: ``x y z`` (double), ``intensity`` (ushort), ``red green blue``
(uchar when every value is an 8-bit colour times 257, else ushort), ``nx ny nz`` (float),
``scalar_Classification`` (uchar, the class label) and ``scalar_instance`` (int, the
instance id): CloudCompare loads ``scalar_*`` properties as scalar fields named without the
prefix, so it shows them as "Classification" and "instance" (a property named ``label`` it
drops). The class table rides in a header comment ``comment bridgetwin_classes {json}``
(CloudCompare prints it in its console when it opens the file); origin and CRS in
``comment bridgetwin_meta {json}``.

Reading accepts the usual aliases (``scalar_intensity``, ``class``, ``classification``,
``scalar_label`` ...) and any numeric property type; other elements (faces) after the
vertices are ignored.
"""

from __future__ import annotations

import json
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from bridgetwin.core.errors import InputFileError, describe_error
from bridgetwin.core.types import PointCloud
from bridgetwin.io.atomic import atomic_path
from bridgetwin.io.columns import cloud_from_columns
from bridgetwin.io.registry import CloudFormat, register_format
from bridgetwin.io.config import DEFAULT_IO, CloudIOConfig
from bridgetwin.io.schema import CLOUD_META, class_table, parse_metadata, parse_value

CLASSES_COMMENT = "bridgetwin_classes"
META_COMMENT = "bridgetwin_meta"
LABEL_PROPERTY = "scalar_Classification"
INSTANCE_PROPERTY = "scalar_instance"

_TYPES = {
    "char": "i1", "int8": "i1", "uchar": "u1", "uint8": "u1",
    "short": "i2", "int16": "i2", "ushort": "u2", "uint16": "u2",
    "int": "i4", "int32": "i4", "uint": "u4", "uint32": "u4",
    "float": "f4", "float32": "f4", "double": "f8", "float64": "f8",
}
_NAMES = {"u1": "uchar", "u2": "ushort", "i4": "int", "f4": "float", "f8": "double"}
_ALIASES = {
    "intensity": ("intensity", "scalar_intensity", "Intensity", "scalar_Intensity"),
    "label": ("label", "class", "classification", "scalar_label", "scalar_classification",
              "scalar_Classification"),
    "instance": ("instance", "scalar_instance", "instance_id"),
    "red": ("red", "r", "diffuse_red"),
    "green": ("green", "g", "diffuse_green"),
    "blue": ("blue", "b", "diffuse_blue"),
    "nx": ("nx", "normal_x", "normalx"),
    "ny": ("ny", "normal_y", "normaly"),
    "nz": ("nz", "normal_z", "normalz"),
}


@dataclass(frozen=True)
class PlyHeader:
    """The parsed header of a PLY file.

    encoding : "ascii", "binary_little_endian" or "binary_big_endian"
    count : number of vertices; dtype : numpy dtype of one vertex record
    comments : comment lines without the ``comment`` keyword
    data_offset : byte offset of the first vertex record
    """

    encoding: str
    count: int
    dtype: np.dtype
    comments: tuple[str, ...]
    data_offset: int


def _corrupt(path: Path, what: str) -> InputFileError:
    return InputFileError(f"{path}: not a readable PLY point cloud ({what}); export it again")


def read_ply_header(path: Path, config: CloudIOConfig = DEFAULT_IO) -> PlyHeader:
    """Parse the header of the PLY file ``path`` (only its first bytes are read)."""
    with open(path, "rb") as handle:
        head = handle.read(config.header_probe_bytes)
    if not head.startswith(b"ply"):
        raise _corrupt(path, "it does not start with 'ply'")
    end = head.find(b"\nend_header") + 1  # a line of its own, not inside a comment
    if end <= 0:
        raise _corrupt(path, "no 'end_header' line")
    newline = head.find(b"\n", end)
    if newline < 0:
        raise _corrupt(path, "the header is cut off")
    lines = head[:end].decode("ascii", errors="replace").splitlines()
    return _parse_header(path, lines, newline + 1)


def _parse_header(path: Path, lines: list[str], data_offset: int) -> PlyHeader:
    encoding, comments, fields = None, [], []
    element, count, seen_vertex = None, 0, False
    for line in lines[1:]:
        words = line.split()
        if not words:
            continue
        if words[0] == "format":
            encoding = words[1] if len(words) > 1 else None
        elif words[0] in ("comment", "obj_info"):
            comments.append(line.split(None, 1)[1] if len(words) > 1 else "")
        elif words[0] == "element":
            if seen_vertex and element == "vertex":
                break  # later elements (faces, ...) are not needed
            element = words[1] if len(words) > 1 else ""
            if element == "vertex":
                seen_vertex = True
                count = int(words[2]) if len(words) > 2 and words[2].isdigit() else -1
            elif not seen_vertex:
                raise _corrupt(path, f"element '{element}' comes before the vertices")
        elif words[0] == "property" and element == "vertex":
            if len(words) != 3 or words[1] not in _TYPES:
                raise _corrupt(path, f"unsupported vertex property '{line.strip()}'")
            fields.append((words[2], _TYPES[words[1]]))
    if encoding not in ("ascii", "binary_little_endian", "binary_big_endian"):
        raise _corrupt(path, f"unknown format '{encoding}'")
    if not seen_vertex or count < 0:
        raise _corrupt(path, "no 'element vertex <count>' line")
    order = {"binary_big_endian": ">", "binary_little_endian": "<", "ascii": "<"}[encoding]
    names = [name for name, _ in fields]
    for axis in "xyz":
        if axis not in names:
            raise _corrupt(path, f"the vertices have no '{axis}' property")
    dtype = np.dtype([(name, order + code) for name, code in fields])
    return PlyHeader(encoding, count, dtype, tuple(comments), data_offset)


def _read_records(path: Path, header: PlyHeader) -> np.ndarray:
    if header.encoding == "ascii":
        return _read_ascii(path, header)
    size = header.count * header.dtype.itemsize
    if header.data_offset + size > path.stat().st_size:  # before allocating for a wrong count
        held = max(path.stat().st_size - header.data_offset, 0) // max(header.dtype.itemsize, 1)
        raise _corrupt(
            path, f"{header.count} vertices announced but the data stops after {held}; the file is truncated"
        )
    with open(path, "rb") as handle:
        handle.seek(header.data_offset)
        data = handle.read(size)
    if len(data) < size:
        raise _corrupt(
            path, f"{header.count} vertices announced but the data stops after "
            f"{len(data) // header.dtype.itemsize}; the file is truncated"
        )
    return np.frombuffer(data, dtype=header.dtype)


def _read_ascii(path: Path, header: PlyHeader) -> np.ndarray:
    width = len(header.dtype.names)
    room = path.stat().st_size - header.data_offset
    if header.count * 2 * width > room:  # a value and a separator take 2 bytes at least
        raise _corrupt(
            path, f"{header.count} vertices of {width} values announced but the data holds at most "
            f"{max(room, 0) // (2 * width)}; the file is truncated"
        )
    with open(path, "rb") as handle:
        handle.seek(header.data_offset)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)  # "input contained no data"
            values = np.loadtxt(handle, ndmin=2, max_rows=header.count, dtype=np.float64)
    if header.count == 0:
        values = np.zeros((0, width))
    if values.shape != (header.count, width):
        raise _corrupt(
            path, f"{header.count} vertices of {width} values announced, found {values.shape[0]} "
            f"rows of {values.shape[1]}; the file is truncated"
        )
    records = np.empty(header.count, dtype=header.dtype.newbyteorder("="))
    for column, name in enumerate(header.dtype.names):
        records[name] = values[:, column]
    return records


def _field(records: np.ndarray, key: str):
    for alias in _ALIASES[key]:
        if alias in records.dtype.names:
            return records[alias]
    return None


def _comment_text(comments: tuple[str, ...], key: str) -> str | None:
    for comment in comments:
        if comment.startswith(key + " "):
            return comment[len(key) + 1 :]
    return None


def _metadata(path: Path, comments: tuple[str, ...]) -> tuple[dict[int, str] | None, dict]:
    """The class table (None when the file has none) and the checked metadata object
    (origin, crs) of the ``comment bridgetwin_...`` lines."""
    remedy = "write the file again with bridgetwin, or delete that comment line"
    classes = _comment_text(comments, CLASSES_COMMENT)
    if classes is not None:
        where = f"{path}: the 'comment {CLASSES_COMMENT}' line"
        classes = parse_value(classes, class_table, where=where, remedy=remedy)
    meta = _comment_text(comments, META_COMMENT)
    if meta is not None:
        meta = parse_metadata(meta, CLOUD_META, where=f"{path}: the 'comment {META_COMMENT}' line", remedy=remedy)
    return classes, meta or {}


def read_ply(path: str | Path, config: CloudIOConfig = DEFAULT_IO) -> PointCloud:
    """Read the vertices of a PLY file as a :class:`PointCloud` (see module docstring).

    Colours stored as uchar are scaled to 0-65535 (x 257); NaN/inf coordinates are an
    :class:`InvalidCloudError` naming the file and how many points are affected.
    """
    path = Path(path)
    if not path.is_file():
        raise InputFileError(f"{path}: PLY file not found; check the path")
    try:
        header = read_ply_header(path, config)
        records = _read_records(path, header)
    except (ValueError, UnicodeDecodeError) as error:
        raise _corrupt(path, describe_error(error)) from None
    return _cloud_from_records(records, header, path)


def _cloud_from_records(records: np.ndarray, header: PlyHeader, path: Path) -> PointCloud:
    xyz = np.column_stack([records["x"], records["y"], records["z"]]).astype(np.float64)
    rgb = None
    channels = [_field(records, key) for key in ("red", "green", "blue")]
    if all(channel is not None for channel in channels):
        rgb = np.column_stack(channels).astype(np.float64)
        if all(channel.dtype.itemsize == 1 for channel in channels):
            rgb *= 257.0
    normals = None
    components = [_field(records, key) for key in ("nx", "ny", "nz")]
    if all(component is not None for component in components):
        normals = np.column_stack(components)
    classes, meta = _metadata(path, header.comments)
    return cloud_from_columns(
        path, xyz, intensity=_field(records, "intensity"), rgb=rgb, normals=normals,
        label=_field(records, "label"), instance=_field(records, "instance"),
        classes=classes, origin=meta.get("origin"), crs=meta.get("crs"),
    )


# --- writing ----------------------------------------------------------------------------


def _rgb_dtype(rgb: np.ndarray) -> str:
    return "u1" if len(rgb) == 0 or not np.any(rgb % 257) else "u2"


def _records(cloud: PointCloud, order: str) -> np.ndarray:
    columns: list[tuple[str, str, np.ndarray]] = [
        ("x", "f8", cloud.xyz[:, 0]), ("y", "f8", cloud.xyz[:, 1]), ("z", "f8", cloud.xyz[:, 2]),
    ]
    if cloud.intensity is not None:
        columns.append(("intensity", "u2", cloud.intensity))
    if cloud.rgb is not None:
        code = _rgb_dtype(cloud.rgb)
        rgb = cloud.rgb // 257 if code == "u1" else cloud.rgb
        columns += [(name, code, rgb[:, i]) for i, name in enumerate(("red", "green", "blue"))]
    if cloud.normals is not None:
        columns += [(name, "f4", cloud.normals[:, i]) for i, name in enumerate(("nx", "ny", "nz"))]
    if cloud.label is not None:
        columns.append((LABEL_PROPERTY, "u1", cloud.label))
    if cloud.instance is not None:
        columns.append((INSTANCE_PROPERTY, "i4", cloud.instance))
    records = np.empty(len(cloud), dtype=[(name, order + code) for name, code, _ in columns])
    for name, _, values in columns:
        records[name] = values
    return records


def _header_text(cloud: PointCloud, records: np.ndarray, encoding: str) -> bytes:
    meta = {"origin": [float(v) for v in cloud.origin], "crs": cloud.crs}
    classes = {str(k): v for k, v in sorted(cloud.classes.items())}
    lines = [
        "ply",
        f"format {encoding} 1.0",
        f"comment {CLASSES_COMMENT} {json.dumps(classes)}",
        f"comment {META_COMMENT} {json.dumps(meta)}",
        f"element vertex {len(records)}",
    ]
    for name in records.dtype.names:
        code = records.dtype[name].str[1:]
        lines.append(f"property {_NAMES[code]} {name}")
    lines.append("end_header")
    return ("\n".join(lines) + "\n").encode("ascii")


def write_ply(cloud: PointCloud, path: str | Path, *, binary: bool = True) -> Path:
    """Write ``cloud`` as PLY (binary little endian, or ascii with ``binary=False``)."""
    from bridgetwin.io.text import format_rows

    path = Path(path)
    encoding = "binary_little_endian" if binary else "ascii"
    records = _records(cloud, "<")
    header = _header_text(cloud, records, encoding)
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as handle:
            handle.write(header)
            if binary:
                handle.write(records.tobytes())
            else:
                formats = ["%.17g" if records.dtype[n].kind == "f" else "%d" for n in records.dtype.names]
                for lines in format_rows(_ascii_columns(records), formats):
                    handle.write(lines.encode("ascii"))
    return path


def _ascii_columns(records: np.ndarray) -> np.ndarray:
    """(N, P) float64 table of the records (every PLY integer type fits exactly)."""
    return np.column_stack([records[name].astype(np.float64) for name in records.dtype.names])


register_format(CloudFormat("PLY", (".ply",), read_ply, write_ply))
