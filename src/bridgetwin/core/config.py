"""Build a stage's config dataclass from a table of options (a ``project.toml`` section or
CLI ``--set key=value`` pairs), checking names and types before any data is read; and
check every number of a config against the bounds its field declares
(:func:`bounded`, :func:`check_fields`), NaN refused."""

from __future__ import annotations

import dataclasses
import math
import types
import typing
from dataclasses import dataclass
from typing import Any, Literal, get_args, get_origin

from bridgetwin.core.errors import ParameterError


@dataclass(frozen=True)
class Bounds:
    """What a number option may be: at least ``low``, at most ``high``, above ``above``
    (each None = no such bound); always finite."""

    low: float | None = None
    high: float | None = None
    above: float | None = None

    def holds(self, value: float) -> bool:
        return (
            math.isfinite(value)
            and (self.low is None or value >= self.low)
            and (self.high is None or value <= self.high)
            and (self.above is None or value > self.above)
        )

    def describe(self) -> str:
        parts = [f"> {self.above:g}" if self.above is not None else "",
                 f">= {self.low:g}" if self.low is not None else "",
                 f"<= {self.high:g}" if self.high is not None else ""]
        return "a finite number " + " and ".join(p for p in parts if p) if any(parts) else "a finite number"


def bounded(default: Any = dataclasses.MISSING, *, low: float | None = None, high: float | None = None,
            above: float | None = None) -> Any:
    """A dataclass field whose numbers (a tuple's each) must lie within these bounds;
    :func:`check_fields` checks them.

    >>> @dataclasses.dataclass
    ... class C:
    ...     spacing: float = bounded(0.05, above=0.0)
    >>> check_fields(C(spacing=-1.0), "prepare")
    Traceback (most recent call last):
    ...
    bridgetwin.core.errors.ParameterError: prepare: spacing must be a finite number > 0, got -1.0
    """
    return dataclasses.field(default=default, metadata={"bounds": Bounds(low, high, above)})


def check_fields(config: Any, where: str, fallback: Bounds = Bounds()) -> None:
    """Raise :class:`ParameterError` naming ``where: field`` for a number of the dataclass
    ``config`` (or inside one of its tuples) that is NaN, infinite or outside its field's
    bounds (:func:`bounded`; ``fallback`` for fields that declare none), or for a float
    given to an integer field. None passes: it turns an option off."""
    hints = typing.get_type_hints(type(config))
    for field in dataclasses.fields(config):
        value = getattr(config, field.name)
        bounds = field.metadata.get("bounds", fallback)
        for number in value if isinstance(value, tuple) else (value,):
            if isinstance(number, bool) or not isinstance(number, (int, float)):
                continue
            if hints.get(field.name) is int and not float(number).is_integer():
                raise ParameterError(f"{where}: {field.name} must be an integer, got {value!r}")
            if not bounds.holds(float(number)):
                raise ParameterError(f"{where}: {field.name} must be {bounds.describe()}, got {value!r}")


def config_from_table(cls: type, table: dict[str, Any], where: str) -> Any:
    """An instance of dataclass ``cls`` from ``table``; ``where`` names the section.

    Unknown keys and values of the wrong type raise :class:`ParameterError` naming
    ``where.key`` and what is expected. Missing keys keep the dataclass defaults.
    """
    return cls(**_checked_values(cls, table, where))


def override_config(config: Any, table: dict[str, Any], where: str) -> Any:
    """``config`` (a dataclass instance) with the options of ``table`` replaced, checked
    as in :func:`config_from_table`; ``-`` in keys is read as ``_``."""
    table = {key.replace("-", "_"): value for key, value in table.items()}
    return dataclasses.replace(config, **_checked_values(type(config), table, where))


def _checked_values(cls: type, table: dict[str, Any], where: str) -> dict[str, Any]:
    fields = {field.name for field in dataclasses.fields(cls)}
    hints = typing.get_type_hints(cls)
    values = {}
    for key, value in table.items():
        if key not in fields:
            known = ", ".join(sorted(fields))
            raise ParameterError(f"{where}: unknown option '{key}'; known options: {known}")
        values[key] = coerce(value, hints[key], f"{where}.{key}")
    return values


def parse_assignments(pairs: list[str], where: str) -> dict[str, str]:
    """``["radius=600", "spans=7"]`` -> ``{"radius": "600", "spans": "7"}``."""
    table = {}
    for pair in pairs:
        key, sep, value = pair.partition("=")
        if not sep or not key.strip():
            raise ParameterError(f"{where}: '{pair}' is not of the form key=value")
        table[key.strip()] = value.strip()
    return table


def coerce(value: Any, hint: Any, name: str) -> Any:
    """``value`` converted to the type ``hint``; strings from the command line are parsed."""
    origin = get_origin(hint)
    if origin in (typing.Union, types.UnionType):
        options = get_args(hint)
        if value is None or (isinstance(value, str) and value.lower() in ("none", "null")):
            if type(None) in options:
                return None
        errors = []
        for option in options:
            if option is type(None):
                continue
            try:
                return coerce(value, option, name)
            except ParameterError as error:
                errors.append(str(error))
        raise ParameterError(errors[0] if errors else f"{name}: invalid value {value!r}")
    if origin is Literal:
        allowed = get_args(hint)
        if value not in allowed:
            raise ParameterError(f"{name}: must be one of {', '.join(map(repr, allowed))}, got {value!r}")
        return value
    if origin in (tuple, list):
        items = value.split(",") if isinstance(value, str) else value
        if not isinstance(items, (list, tuple)):
            raise ParameterError(f"{name}: expected a list, got {value!r}")
        args = get_args(hint)
        if origin is tuple and args and args[-1] is not Ellipsis:
            if len(items) != len(args):
                raise ParameterError(f"{name}: expected {len(args)} values, got {len(items)}")
            return tuple(coerce(item, arg, name) for item, arg in zip(items, args))
        item_hint = args[0] if args else Any
        converted = [coerce(item, item_hint, name) for item in items]
        return tuple(converted) if origin is tuple else converted
    if hint is bool:
        if isinstance(value, bool):
            return value
        if isinstance(value, str) and value.lower() in ("true", "yes", "1", "false", "no", "0"):
            return value.lower() in ("true", "yes", "1")
        raise ParameterError(f"{name}: expected true or false, got {value!r}")
    if hint in (int, float):
        if isinstance(value, bool):
            raise ParameterError(f"{name}: expected a number, got {value!r}")
        try:
            number = float(value) if isinstance(value, str) else value
        except ValueError:
            raise ParameterError(f"{name}: expected a number, got {value!r}") from None
        if not isinstance(number, (int, float)):
            raise ParameterError(f"{name}: expected a number, got {value!r}")
        if number != number:
            raise ParameterError(f"{name}: expected a number, got NaN")
        if hint is int:
            if isinstance(number, float) and not number.is_integer():
                raise ParameterError(f"{name}: expected an integer, got {value!r}")
            return int(number)
        return float(number)
    if hint is str:
        if not isinstance(value, str):
            raise ParameterError(f"{name}: expected a string, got {value!r}")
        return value
    return value
