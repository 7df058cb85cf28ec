"""Shape checks for the JSON files bridgetwin reads back: ``state.json``, ``review.json``,
``sections/index.json``, ``meshes.json``, ``matching.json`` and the metadata blocks of
point cloud files.

A file that is valid JSON of another shape (a list where an object belongs, a text where
a number belongs, NaN) fails here with one line naming the file, the key and the fix,
instead of a ``KeyError`` or ``TypeError`` deep inside a stage.

A spec maps each key to the kinds its value may have: ``str``, ``int``, ``float`` (any
finite number), ``bool``, ``list``, ``dict`` or ``None``; a tuple allows several. A key
written ``"name?"`` may be missing. Keys not in the spec are allowed and left alone.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

from bridgetwin.core.errors import BridgetwinError, InputFileError

Spec = dict[str, Any]

_KIND_NAMES = {str: "a text", int: "an integer", float: "a number", bool: "true or false",
               list: "a list", dict: "an object", None: "null"}


def _is_kind(value: Any, kind: Any) -> bool:
    if kind is None:
        return value is None
    if kind is bool:
        return isinstance(value, bool)
    if kind is int:
        return isinstance(value, int) and not isinstance(value, bool)
    if kind is float:
        return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)
    return isinstance(value, kind)


def check_object(value: Any, spec: Spec, where: str, fix: str,
                 error: type[BridgetwinError] = InputFileError) -> dict:
    """``value`` itself when it is a JSON object whose keys match ``spec``; else ``error``
    naming ``where`` (the file) and the key, ending with ``fix`` (what to do).

    >>> check_object({"file": "a.png", "station": 2.5}, {"file": str, "station?": float}, "index.json", "rerun")
    {'file': 'a.png', 'station': 2.5}
    """
    if not isinstance(value, dict):
        raise error(f"{where}: expected a JSON object, got {type(value).__name__}; {fix}")
    for key, kinds in spec.items():
        optional = key.endswith("?")
        key = key.rstrip("?")
        if key not in value:
            if optional:
                continue
            raise error(f"{where}: the key '{key}' is missing; {fix}")
        kinds = kinds if isinstance(kinds, tuple) else (kinds,)
        if not any(_is_kind(value[key], kind) for kind in kinds):
            wanted = " or ".join(_KIND_NAMES.get(kind, getattr(kind, "__name__", str(kind))) for kind in kinds)
            raise error(f"{where}: '{key}' must be {wanted}, got {value[key]!r:.60}; {fix}")
    return value


def check_records(value: Any, spec: Spec, where: str, fix: str,
                  error: type[BridgetwinError] = InputFileError) -> list[dict]:
    """``value`` when it is a JSON list of objects each matching ``spec``."""
    if not isinstance(value, list):
        raise error(f"{where}: expected a JSON list, got {type(value).__name__}; {fix}")
    for position, item in enumerate(value):
        check_object(item, spec, f"{where}[{position}]", fix, error)
    return value


def read_json_file(path: str | Path, what: str, fix: str,
                   error: type[BridgetwinError] = InputFileError) -> Any:
    """The parsed content of the JSON file ``path`` (``what`` names it in messages);
    a missing, unreadable or broken file raises ``error`` ending with ``fix``."""
    path = Path(path)
    if not path.is_file():
        raise error(f"{path}: {what} not found; {fix}")
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, ValueError, RecursionError) as problem:
        raise error(f"{path}: broken {what} ({str(problem)[:120]}); {fix}") from None

