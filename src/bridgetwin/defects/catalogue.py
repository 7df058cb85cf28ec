"""The defect catalogue (``data/defects/catalogue.toml``): which defect types exist, which
lose material (an IfcVoidingFeature in the model) and which carry crack width and length."""

from __future__ import annotations

import functools
import tomllib
from dataclasses import dataclass
from importlib import resources

from bridgetwin.core.errors import DefectError


@dataclass(frozen=True)
class DefectType:
    """One entry of the catalogue."""

    key: str
    label: str
    loses_material: bool
    crack: bool
    description: str


@functools.cache
def load_catalogue() -> dict[str, DefectType]:
    """The built-in catalogue, by key."""
    text = resources.files("bridgetwin.data").joinpath("defects/catalogue.toml").read_text("utf-8")
    table = tomllib.loads(text)
    return {
        key: DefectType(key, entry["label"], bool(entry["loses_material"]), bool(entry["crack"]), entry["description"])
        for key, entry in table.items()
    }


def defect_type(key: str) -> DefectType:
    """The catalogue entry ``key``; :class:`DefectError` naming the known keys otherwise."""
    catalogue = load_catalogue()
    if key not in catalogue:
        raise DefectError(f"type: unknown defect type {key!r}; use one of {', '.join(catalogue)} (data/defects/catalogue.toml)")
    return catalogue[key]


@functools.cache
def severity_table() -> dict[str, dict]:
    """``{severity: {"colour": (r, g, b) 0..1, "grades": [...]}}`` from data/defects/severity.toml."""
    text = resources.files("bridgetwin.data").joinpath("defects/severity.toml").read_text("utf-8")
    return tomllib.loads(text)


#: KUBA condition grade (1 good ... 5 alarming) -> severity, and severity -> the grade a
#: defect gets when only its severity is given.
GRADE_SEVERITY = {grade: name for name, entry in severity_table().items() for grade in entry["grades"]}
SEVERITY_GRADE = {name: entry["default_grade"] for name, entry in severity_table().items()}
