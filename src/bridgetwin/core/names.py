"""File names made from data: class names, template names, instance names.

A name read from a file (a LAS class table, a template sidecar) or given on the command
line becomes part of a file name in an output folder. It must never reach outside that
folder, so every such name is checked against one pattern before it is used.
"""

from __future__ import annotations

import re
from pathlib import Path

from bridgetwin.core.errors import ParameterError

#: letters, digits, ``_``, ``-`` and ``.``; starts with a letter or digit; at most 100
#: characters. No separator, no ``..``, no leading dot (hidden and temporary files).
SAFE_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.\-]{0,99}")


def is_safe_name(name: object) -> bool:
    """True when ``name`` can be used as (part of) a file name inside a folder."""
    return isinstance(name, str) and SAFE_NAME.fullmatch(name) is not None and ".." not in name


def check_name(name: object, what: str, error: type[Exception] = ParameterError) -> str:
    """``name`` itself when it is a safe file name; else ``error`` naming ``what``.

    >>> check_name("pier_cap", "class name")
    'pier_cap'
    """
    if not is_safe_name(name):
        raise error(
            f"{what} {name!r} cannot be used as a file name: use letters, digits, '_', '-' "
            "and '.' only (at most 100, starting with a letter or digit, no '..')"
        )
    return str(name)


def child_path(folder: str | Path, name: str, suffix: str = "", what: str = "name") -> Path:
    """``folder / (name + suffix)`` after checking that ``name`` is a safe file name, so the
    path lies directly inside ``folder``.

    >>> child_path("meshes", "pier_2", ".ply").as_posix()
    'meshes/pier_2.ply'
    """
    return Path(folder) / f"{check_name(name, what)}{suffix}"
