"""XYZ / PTS / TXT point clouds: one point per line, space, tab, comma or semicolon
separated.

Header lines are detected, not configured:

- lines starting with ``#`` or ``//`` are comments; ``# bridgetwin_classes {json}`` and
  ``# bridgetwin_meta {json}`` carry the class table, origin, CRS and colour depth;
- a first line holding a single integer is a PTS point count;
- a line of names (``x y z intensity r g b``, ``//X,Y,Z,R,G,B``, ``# X Y Z`` ...) names
  the columns.

Without names the columns are taken by their number: 3 = x y z, 4 = x y z intensity,
6 = x y z r g b, 7 = x y z intensity r g b (the PTS layout); other counts keep x y z only.
Colours up to 255 are 8-bit and scaled to 0-65535; PTS intensities in -2048..2047 are
shifted and scaled to 0-65535, fractional intensities in 0..1 are scaled by 65535.
"""

from __future__ import annotations

import json
import re
import warnings
from collections.abc import Iterator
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

_COLUMN_NAMES = {
    "x": "x", "y": "y", "z": "z",
    "intensity": "intensity", "i": "intensity", "scalar_intensity": "intensity",
    "r": "red", "red": "red", "g": "green", "green": "green", "b": "blue", "blue": "blue",
    "nx": "nx", "ny": "ny", "nz": "nz",
    "label": "label", "class": "label", "classification": "label", "scalar_label": "label",
    "instance": "instance", "instance_id": "instance",
}
_BY_COUNT = {
    3: ("x", "y", "z"),
    4: ("x", "y", "z", "intensity"),
    6: ("x", "y", "z", "red", "green", "blue"),
    7: ("x", "y", "z", "intensity", "red", "green", "blue"),
}
_NUMBER = re.compile(r"^[+-]?(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?$|^[+-]?(nan|inf|infinity)$", re.I)
_SPLIT = re.compile(r"[\s,;]+")


def _words(line: str) -> list[str]:
    return [word for word in _SPLIT.split(line.strip()) if word]


def _is_number(word: str) -> bool:
    return bool(_NUMBER.match(word))


def _delimiter(line: str) -> str | None:
    for candidate in (",", ";"):
        if candidate in line:
            return candidate
    return None  # any whitespace


class _Layout:
    """What the header lines of a text file say."""

    def __init__(self) -> None:
        self.skip = 0
        self.names: tuple[str, ...] | None = None
        self.count: int | None = None
        self.delimiter: str | None = None
        self.width = 0
        self.comments: dict[str, dict] = {}


def _comment(path: Path, line: str, layout: _Layout) -> None:
    """Keep the checked class table or metadata object of a ``# bridgetwin_...`` line."""
    body = line.lstrip("#/").strip()
    remedy = "write the file again with bridgetwin, or delete that comment line"
    if body.startswith(CLASSES_COMMENT + " "):
        layout.comments[CLASSES_COMMENT] = parse_value(
            body[len(CLASSES_COMMENT) + 1 :],
            class_table,
            where=f"{path}: the '# {CLASSES_COMMENT}' line",
            remedy=remedy,
        )
    elif body.startswith(META_COMMENT + " "):
        layout.comments[META_COMMENT] = parse_metadata(
            body[len(META_COMMENT) + 1 :], CLOUD_META, where=f"{path}: the '# {META_COMMENT}' line", remedy=remedy
        )


def _layout(path: Path, config: CloudIOConfig) -> _Layout:
    """Find the header lines and the column layout from the file's first bytes."""
    with open(path, "rb") as handle:
        head = handle.read(config.header_probe_bytes)
    text = head.decode("utf-8", errors="replace")
    lines = text.split("\n")
    if len(head) == config.header_probe_bytes:
        lines = lines[:-1]  # the last line may be cut by the probe
    layout = _Layout()
    for number, raw in enumerate(lines):
        line = raw.strip()
        if not line:
            layout.skip = number + 1
            continue
        if line.startswith("#") or (line.startswith("//") and not _named(line[2:])):
            _comment(path, line, layout)
            body = line.lstrip("#/")
            if layout.names is None and _named(body):  # "# x y z intensity" header
                layout.names = tuple(_COLUMN_NAMES.get(w.lower(), w.lower()) for w in _words(body))
            layout.skip = number + 1
            continue
        words = _words(line.lstrip("/"))
        if all(_is_number(word) for word in words):
            if len(words) == 1 and layout.count is None and layout.width == 0:
                layout.count = _point_count(path, words[0], number)
                layout.skip = number + 1
                continue
            layout.delimiter = _delimiter(line)
            layout.width = len(words)
            return layout
        if layout.names is None and _named(line.lstrip("/")):
            layout.names = tuple(_COLUMN_NAMES.get(word.lower(), word.lower()) for word in words)
            layout.skip = number + 1
            continue
        raise InputFileError(
            f"{path}: line {number + 1} is neither a header of column names nor numbers "
            f"({line[:40]!r}); expected columns x y z [intensity] [r g b]"
        )
    return layout  # no data line: an empty cloud


def _point_count(path: Path, word: str, number: int) -> int:
    """The PTS point count of line ``number`` (0-based): a whole number >= 0."""
    value = float(word)
    if not np.isfinite(value) or value < 0 or value != int(value):
        raise InputFileError(
            f"{path}: line {number + 1} holds one value, {word[:40]!r}, where a PTS file has its "
            "point count (a whole number); fix or remove that line"
        )
    return int(value)


def _named(line: str) -> bool:
    words = [word.lower() for word in _words(line)]
    return len(words) >= 3 and words[:3] == ["x", "y", "z"]


def _columns(path: Path, layout: _Layout) -> tuple[str, ...]:
    if layout.names is not None:
        if len(layout.names) != layout.width:
            raise InputFileError(
                f"{path}: the header names {len(layout.names)} columns but the data has "
                f"{layout.width}; fix the header line"
            )
        return layout.names
    if layout.width < 3:
        raise InputFileError(f"{path}: a point line needs at least x y z, found {layout.width} value(s)")
    return _BY_COUNT.get(layout.width, ("x", "y", "z") + ("",) * (layout.width - 3))


def _load(path: Path, layout: _Layout) -> np.ndarray:
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)  # "input contained no data"
            values = np.loadtxt(
                path,
                delimiter=layout.delimiter,
                skiprows=layout.skip,
                comments=("#", "//"),
                ndmin=2,
                dtype=np.float64,
            )
    except ValueError as error:
        raise InputFileError(
            f"{path}: not a readable point list ({describe_error(error)}); every line needs the same "
            "number of values"
        ) from None
    if values.size == 0:
        return np.zeros((0, max(layout.width, 3)))
    return values


def _intensity(values: np.ndarray, pts: bool) -> np.ndarray:
    if len(values) and pts and values.min() < 0:
        values = (values + 2048.0) * 16.0
    elif len(values) and values.max() <= 1.0 and np.any(values != np.round(values)):
        values = values * 65535.0
    return np.clip(np.rint(values), 0, 65535).astype(np.uint16)


def read_text(path: str | Path, config: CloudIOConfig = DEFAULT_IO) -> PointCloud:
    """Read an XYZ/PTS/TXT point list (see the module docstring for the layout rules).

    Returns xyz (N, 3) float64 metres and the attributes named or implied by the
    columns. NaN/inf coordinates are an InvalidCloudError naming the file and count.
    """
    path = Path(path)
    if not path.is_file():
        raise InputFileError(f"{path}: point list file not found; check the path")
    layout = _layout(path, config)
    values = _load(path, layout) if layout.width else np.zeros((0, 3))
    if layout.width and values.shape[1] != layout.width:
        raise InputFileError(f"{path}: lines have {values.shape[1]} values, the first has {layout.width}")
    names = _columns(path, layout) if layout.width else ("x", "y", "z")
    if layout.count is not None and layout.count != len(values):
        raise InputFileError(
            f"{path}: the first line announces {layout.count} points but {len(values)} follow; "
            "the file is truncated or the count is wrong"
        )
    return _cloud(values, names, layout, path)


def _cloud(values: np.ndarray, names: tuple[str, ...], layout: _Layout, path: Path) -> PointCloud:
    column = {name: values[:, i] for i, name in enumerate(names) if name}
    for axis in "xyz":
        if axis not in column:
            raise InputFileError(f"{path}: no '{axis}' column in the header; name the columns x y z ...")
    meta = layout.comments.get(META_COMMENT, {})
    rgb = None
    if all(name in column for name in ("red", "green", "blue")):
        rgb = np.column_stack([column["red"], column["green"], column["blue"]])
        bits = meta.get("rgb_bits") or (16 if len(rgb) and rgb.max() > 255 else 8)
        rgb = rgb * (257.0 if bits == 8 else 1.0)
    normals = None
    if all(name in column for name in ("nx", "ny", "nz")):
        normals = np.column_stack([column["nx"], column["ny"], column["nz"]])
    intensity = None
    if "intensity" in column:
        intensity = _intensity(column["intensity"], path.suffix.lower() == ".pts")
    return cloud_from_columns(
        path, np.column_stack([column["x"], column["y"], column["z"]]), intensity=intensity, rgb=rgb,
        normals=normals, label=column.get("label"), instance=column.get("instance"),
        classes=layout.comments.get(CLASSES_COMMENT), origin=meta.get("origin"), crs=meta.get("crs"),
    )


# --- writing ----------------------------------------------------------------------------


def write_text(cloud: PointCloud, path: str | Path, config: CloudIOConfig = DEFAULT_IO) -> Path:
    """Write ``cloud`` as a space separated point list; returns the path.

    Columns: x y z (``config.text_precision`` decimals) [intensity] [r g b] [nx ny nz]
    [label] [instance], under a line of column names; the class table, origin and CRS go
    in ``# bridgetwin_...`` comment lines. ``.pts`` files start with the point count; a
    cloud without normals, labels and instances, and with 8-bit colours if any, is written as
    a plain Leica PTS (count, then x y z [intensity] [r g b], no header) that other tools read.
    """
    path = Path(path)
    names, table, formats, rgb_bits = _table(cloud, config)
    lines = []
    if path.suffix.lower() == ".pts":
        lines.append(str(len(cloud)))
    if not lines or not _plain_pts(names) or rgb_bits == 16:  # PTS colours are 8-bit
        classes = {str(k): v for k, v in sorted(cloud.classes.items())}
        meta = {"origin": [float(v) for v in cloud.origin], "crs": cloud.crs, "rgb_bits": rgb_bits}
        lines += [
            f"# {CLASSES_COMMENT} {json.dumps(classes)}",
            f"# {META_COMMENT} {json.dumps(meta)}",
            " ".join(names),
        ]
    with atomic_path(path) as tmp:
        with open(tmp, "w", encoding="utf-8", newline="\n") as handle:
            handle.write("\n".join(lines) + "\n")
            for lines_text in format_rows(table, formats):
                handle.write(lines_text)
    return path


def _plain_pts(names: list[str]) -> bool:
    """True when the columns are one of the unnamed layouts of :data:`_BY_COUNT`."""
    expected = _BY_COUNT.get(len(names))
    short = {"r": "red", "g": "green", "b": "blue"}
    return expected is not None and tuple(short.get(n, n) for n in names) == expected


def format_rows(table: np.ndarray, formats: list[str], block: int = 100_000) -> Iterator[str]:
    """Space separated lines of the (N, C) ``table``, one printf format per column;
    ``block`` rows are formatted in one string operation (faster than ``np.savetxt``)."""
    row = " ".join(formats) + "\n"
    for start in range(0, len(table), block):
        part = table[start : start + block]
        yield (row * len(part)) % tuple(part.ravel().tolist())


def _table(cloud: PointCloud, config: CloudIOConfig):
    """Column names, (N, C) float64 table, printf formats and colour depth of ``cloud``."""
    coordinate = f"%.{config.text_precision}f"
    parts: list[tuple[list[str], np.ndarray, str]] = [(["x", "y", "z"], cloud.xyz, coordinate)]
    rgb_bits = None
    if cloud.intensity is not None:
        parts.append((["intensity"], cloud.intensity[:, None], "%d"))
    if cloud.rgb is not None:
        rgb_bits = 8 if not np.any(cloud.rgb % 257) else 16
        parts.append((["r", "g", "b"], cloud.rgb // 257 if rgb_bits == 8 else cloud.rgb, "%d"))
    if cloud.normals is not None:
        parts.append((["nx", "ny", "nz"], cloud.normals, "%.6f"))
    if cloud.label is not None:
        parts.append((["label"], cloud.label[:, None], "%d"))
    if cloud.instance is not None:
        parts.append((["instance"], cloud.instance[:, None], "%d"))
    names = [name for part_names, _, _ in parts for name in part_names]
    formats = [fmt for part_names, _, fmt in parts for _ in part_names]
    table = np.column_stack([np.asarray(values, dtype=np.float64) for _, values, _ in parts])
    return names, table, formats, rgb_bits


register_format(CloudFormat("text", (".xyz", ".pts", ".txt"), read_text, write_text))
