"""Shape checks of the JSON metadata that files carry: the bridgetwin VLR of a LAS file,
the comments of PLY and text point lists, the E57 extension nodes, template sidecars.

A file format declares once what each of its keys may hold (a :data:`Spec` of checks such
as :func:`numbers` or :func:`class_table`), and :func:`parse_metadata` turns JSON text of
another shape — a list for an object, a two-value origin, ``"crs": 5``, NaN, a number of
5000 digits, nesting deeper than the parser goes — into one error that names the file,
the key, what it must be, and what to do. Keys a spec does not name are ignored, so files
of later versions still read.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Mapping

from bridgetwin.core.errors import BridgetwinError, InputFileError


class Wrong(Exception):
    """Raised by a check: ``expected`` says what the value must be ("3 numbers")."""

    def __init__(self, expected: str) -> None:
        super().__init__(expected)
        self.expected = expected


Check = Callable[[object], object]
Spec = Mapping[str, Check]


def _preview(value: object, limit: int = 40) -> str:
    text = json.dumps(value) if _jsonable(value) else repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _jsonable(value: object) -> bool:
    try:
        json.dumps(value)
    except (TypeError, ValueError, RecursionError):
        return False
    return True


def _kind(value: object) -> str:
    names = {dict: "an object", list: "a list", str: "a string", bool: "true/false", type(None): "null"}
    for kind, name in names.items():
        if isinstance(value, kind):
            return name
    return "a number" if isinstance(value, (int, float)) else type(value).__name__


# --- checks ----------------------------------------------------------------------------


def text(value: object) -> str:
    """A non-empty string."""
    if not isinstance(value, str) or not value.strip():
        raise Wrong("a non-empty string")
    return value


def file_name(value: object) -> str:
    """The name of a file beside the one that names it: no folder, not '.' or '..'."""
    if not isinstance(value, str) or not value or "/" in value or "\\" in value or value in (".", ".."):
        raise Wrong("a file name beside it (no folder)")
    return value


def number(*, low: float | None = None, high: float | None = None, above: float | None = None) -> Check:
    """A finite number (not true/false) within [low, high], and > ``above`` when given."""
    bounds = [f">= {low:g}" if low is not None else "", f"<= {high:g}" if high is not None else ""]
    bounds.append(f"> {above:g}" if above is not None else "")
    expected = " ".join(["a finite number"] + [b for b in bounds if b])

    def check(value: object) -> float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise Wrong(expected)
        try:
            result = float(value)
        except OverflowError:
            raise Wrong(expected) from None
        if not math.isfinite(result) or (low is not None and result < low) or (high is not None and result > high):
            raise Wrong(expected)
        if above is not None and result <= above:
            raise Wrong(expected)
        return result

    return check


def integer(*, low: int | None = None, high: int | None = None) -> Check:
    """A whole number (not true/false, not 2.5) within [low, high]."""
    expected = "a whole number"
    expected += (f" >= {low}" if low is not None else "") + (f" <= {high}" if high is not None else "")

    def check(value: object) -> int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise Wrong(expected)
        if (low is not None and value < low) or (high is not None and value > high):
            raise Wrong(expected)
        return int(value)

    return check


def numbers(count: int, *, ordered: bool = False, **bounds: float) -> Check:
    """A list of exactly ``count`` numbers, each passing :func:`number` with ``bounds``;
    ``ordered``: the first not above the second ([min, max])."""
    one = number(**bounds)
    expected = f"a list of {count} finite numbers" + (" [min, max]" if ordered else "")
    limits = " ".join(f"{k} {v:g}" for k, v in bounds.items())
    expected += f" ({limits})" if limits else ""

    def check(value: object) -> tuple[float, ...]:
        if not isinstance(value, list) or len(value) != count:
            raise Wrong(expected)
        try:
            result = tuple(one(v) for v in value)
        except Wrong:
            raise Wrong(expected) from None
        if ordered and result[0] > result[1]:
            raise Wrong(expected)
        return result

    return check


def choice(*allowed: str) -> Check:
    """One of the strings ``allowed``."""
    expected = "one of " + ", ".join(repr(a) for a in allowed)

    def check(value: object) -> str:
        if not isinstance(value, str) or value not in allowed:
            raise Wrong(expected)
        return value

    return check


def choice_of(*allowed: int) -> Check:
    """One of the whole numbers ``allowed``."""
    expected = "one of " + ", ".join(str(a) for a in allowed)

    def check(value: object) -> int:
        if isinstance(value, bool) or not isinstance(value, int) or value not in allowed:
            raise Wrong(expected)
        return value

    return check


def strings(value: object) -> tuple[str, ...]:
    """A list of strings."""
    if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
        raise Wrong("a list of strings")
    return tuple(value)


def optional(check: Check) -> Check:
    """``check``, or null (None)."""

    def wrapped(value: object) -> object:
        if value is None:
            return None
        try:
            return check(value)
        except Wrong as wrong:
            raise Wrong(f"{wrong.expected} or null") from None

    return wrapped


def polygons(*, max_polygons: int = 1000, max_rings: int = 1000, max_points: int = 100_000) -> Check:
    """A list of polygons, each a list of rings (the outer one first, then its holes),
    each ring a list of at least 3 points of 2 finite numbers: GeoJSON's polygon
    coordinates. Sizes beyond the bounds are refused (a file is not read into memory
    without end). Returns a tuple of polygons of tuples of ((x, y), ...) rings."""
    expected = ("a list of polygons, each a list of rings of at least 3 [x, y] points "
                f"(at most {max_polygons} polygons, {max_rings} rings each, {max_points} points a ring)")
    one = number()

    def ring(value: object) -> tuple[tuple[float, float], ...]:
        if not isinstance(value, list) or not 3 <= len(value) <= max_points:
            raise Wrong(expected)
        if not all(isinstance(p, list) and len(p) == 2 for p in value):
            raise Wrong(expected)
        return tuple((one(p[0]), one(p[1])) for p in value)

    def check(value: object) -> tuple:
        if not isinstance(value, list) or not 1 <= len(value) <= max_polygons:
            raise Wrong(expected)
        try:
            out = []
            for polygon in value:
                if not isinstance(polygon, list) or not 1 <= len(polygon) <= max_rings:
                    raise Wrong(expected)
                out.append(tuple(ring(r) for r in polygon))
            return tuple(out)
        except Wrong:
            raise Wrong(expected) from None

    return check


def class_table(value: object) -> dict[int, str]:
    """A class table: an object of class ids 0-255 (written as decimal strings) to
    non-empty names, e.g. ``{"1": "pier"}``."""
    expected = 'an object of class ids 0-255 to names, e.g. {"1": "pier"}'
    if not isinstance(value, dict):
        raise Wrong(expected)
    table = {}
    for key, name in value.items():
        if not (isinstance(key, str) and key.isdecimal() and len(key) <= 3 and int(key) <= 255):
            raise Wrong(expected)
        if not isinstance(name, str) or not name.strip():
            raise Wrong(expected)
        table[int(key)] = name
    return table


# --- the front door ----------------------------------------------------------------------


def check_object(
    value: object,
    spec: Spec,
    *,
    where: str,
    remedy: str,
    required: tuple[str, ...] = (),
    error: type[BridgetwinError] = InputFileError,
) -> dict[str, object]:
    """The keys of ``spec`` present in the JSON object ``value``, each converted by its
    check; ``required`` keys must be present.

    where : what holds the metadata, for the message ("bridge.las: the bridgetwin VLR")
    remedy : what to do, ending the message ("write the file again")
    error : the BridgetwinError subclass raised
    """
    if not isinstance(value, dict):
        raise error(f"{where} must be a JSON object, got {_kind(value)}; {remedy}")
    for key in required:
        if key not in value:
            raise error(f"{where} lacks the required key '{key}'; {remedy}")
    checked = {}
    for key, check in spec.items():
        if key not in value:
            continue
        try:
            checked[key] = check(value[key])
        except Wrong as wrong:
            raise error(
                f"{where}: '{key}' must be {wrong.expected}, got {_preview(value[key])}; {remedy}"
            ) from None
    return checked


def parse_json(data: str | bytes, *, where: str, remedy: str, error: type[BridgetwinError] = InputFileError) -> object:
    """The value of the JSON text ``data``; text that is not UTF-8 or not JSON, numbers of
    more digits than Python converts and nesting deeper than its parser goes are ``error``."""
    try:
        if isinstance(data, bytes):
            data = data.decode("utf-8")
        return json.loads(data)
    except UnicodeDecodeError:
        reason = "not UTF-8 text"
    except RecursionError:
        reason = "nested too deeply"
    except ValueError as problem:  # JSONDecodeError, and int() of thousands of digits
        lines = str(problem).splitlines()
        reason = f"broken JSON ({lines[0] if lines else 'no details'})"
    raise error(f"{where} is {reason}; {remedy}")


def parse_value(
    data: str | bytes, check: Check, *, where: str, remedy: str, error: type[BridgetwinError] = InputFileError
) -> object:
    """:func:`parse_json`, then ``check`` on the whole value (a class table, say)."""
    value = parse_json(data, where=where, remedy=remedy, error=error)
    try:
        return check(value)
    except Wrong as wrong:
        raise error(f"{where} must be {wrong.expected}, got {_preview(value)}; {remedy}") from None


def parse_metadata(
    data: str | bytes,
    spec: Spec,
    *,
    where: str,
    remedy: str,
    required: tuple[str, ...] = (),
    error: type[BridgetwinError] = InputFileError,
) -> dict[str, object]:
    """:func:`parse_json` then :func:`check_object`: JSON text of a metadata object."""
    value = parse_json(data, where=where, remedy=remedy, error=error)
    return check_object(value, spec, where=where, remedy=remedy, required=required, error=error)


# --- what the point cloud formats carry ----------------------------------------------------

#: The metadata object of a point cloud file (LAS VLR; PLY, text and E57 "meta"): every
#: key optional. ``classes`` is a separate object in PLY, text and E57 files.
CLOUD_META: Spec = {
    "classes": class_table,
    "origin": numbers(3),
    "crs": optional(text),
    "attributes": strings,
    "rgb_bits": optional(choice_of(8, 16)),
}
