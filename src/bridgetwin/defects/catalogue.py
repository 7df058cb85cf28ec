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


#: KUBA condition grades (1 good ... 5 alarming) and the severity each maps to.
GRADE_SEVERITY = {1: "low", 2: "low", 3: "medium", 4: "high", 5: "high"}
SEVERITY_GRADE = {"low": 2, "medium": 3, "high": 4}
