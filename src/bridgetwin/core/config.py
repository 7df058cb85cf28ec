"""Build a stage's config dataclass from a table of options (a ``project.toml`` section or
CLI ``--set key=value`` pairs), checking names and types before any data is read; and
check every number of a config against the bounds its field declares
(:func:`bounded`, :func:`check_fields`), NaN refused.

A config may group its options by subject: a field whose type is itself a (frozen)
dataclass is a group, set from a table as ``group.key`` (a dotted key, or a nested TOML
table ``[segment.match]``), and checked field by field like the top level."""

from __future__ import annotations

import dataclasses
import difflib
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


def check_fields(config: Any, where: str, fallback: Bounds = Bounds(), prefix: str = "") -> None:
    """Raise :class:`ParameterError` naming ``where: field`` for a number of the dataclass
    ``config`` (or inside one of its tuples) that is NaN, infinite or outside its field's
    bounds (:func:`bounded`; ``fallback`` for fields that declare none), for a float
    given to an integer field, or for a value outside a ``Literal`` field's choices. None
    passes: it turns an option off. A group (a field holding a dataclass) is checked
    field by field, named ``group.field``."""
    hints = typing.get_type_hints(type(config))
    for field in dataclasses.fields(config):
        value = getattr(config, field.name)
        name = prefix + field.name
        if dataclasses.is_dataclass(value) and not isinstance(value, type):
            check_fields(value, where, fallback, f"{name}.")
            continue
        hint = hints.get(field.name)
        if get_origin(hint) is Literal and value not in get_args(hint):
            raise ParameterError(f"{where}: {name} must be one of {', '.join(map(repr, get_args(hint)))}, got {value!r}")
        bounds = field.metadata.get("bounds", fallback)
        for number in value if isinstance(value, tuple) else (value,):
            if isinstance(number, bool) or not isinstance(number, (int, float)):
                continue
            if hint is int and not float(number).is_integer():
                raise ParameterError(f"{where}: {name} must be an integer, got {value!r}")
            if not bounds.holds(float(number)):
                raise ParameterError(f"{where}: {name} must be {bounds.describe()}, got {value!r}")


def is_group(hint: Any) -> bool:
    """Whether a field of this type is a group of options (a dataclass)."""
    return isinstance(hint, type) and dataclasses.is_dataclass(hint)


def option_names(cls: type, prefix: str = "") -> list[str]:
    """Every option of dataclass ``cls``, a group's as ``group.key``."""
    hints = typing.get_type_hints(cls)
    names = []
    for field in dataclasses.fields(cls):
        if is_group(hints[field.name]):
            names.extend(option_names(hints[field.name], f"{prefix}{field.name}."))
        else:
            names.append(prefix + field.name)
    return names


def config_from_table(cls: type, table: dict[str, Any], where: str) -> Any:
    """An instance of dataclass ``cls`` from ``table``; ``where`` names the section.

    A group's options are given as a nested table (``{"match": {"t1": 0.8}}``) or as
    dotted keys (``{"match.t1": 0.8}``); a group's key alone (``{"t1": 0.8}``), as the
    configs had before they were grouped, is read as that group's. Unknown keys and
    values of the wrong type raise :class:`ParameterError` naming ``where.key`` and what
    is expected. Missing keys keep the dataclass defaults.
    """
    return cls(**_checked_values(cls, table, where))


def override_config(config: Any, table: dict[str, Any], where: str) -> Any:
    """``config`` (a dataclass instance) with the options of ``table`` replaced, checked
    as in :func:`config_from_table`; ``-`` in keys is read as ``_``."""
    table = {key.replace("-", "_"): value for key, value in table.items()}
    return dataclasses.replace(config, **_checked_values(type(config), table, where, config))


def _checked_values(cls: type, table: dict[str, Any], where: str, current: Any = None) -> dict[str, Any]:
    hints = typing.get_type_hints(cls)
    values = {}
    for key, value in _nested(cls, table, where).items():
        if is_group(hints[key]):
            base = getattr(current, key) if current is not None else None
            group = _checked_values(hints[key], value, f"{where}.{key}", base)
            values[key] = hints[key](**group) if base is None else dataclasses.replace(base, **group)
        else:
            values[key] = coerce(value, hints[key], f"{where}.{key}")
    return values


def _nested(cls: type, table: dict[str, Any], where: str) -> dict[str, Any]:
    """``table`` with dotted keys and a group's bare keys gathered into one table per
    group; :class:`ParameterError` for a key that names no option."""
    hints = typing.get_type_hints(cls)
    fields = [field.name for field in dataclasses.fields(cls)]
    groups = {name: hints[name] for name in fields if is_group(hints[name])}
    owners: dict[str, list[str]] = {}
    for group, sub in groups.items():
        for key in (f.name for f in dataclasses.fields(sub)):
            owners.setdefault(key, []).append(group)
    # a bare key is read as its group's only where exactly one group has it
    owner = {key: names[0] for key, names in owners.items() if len(names) == 1 and key not in fields}
    out: dict[str, Any] = {}

    def into(group: str, key: str, value: Any) -> None:
        out.setdefault(group, {})[key] = value

    for key, value in table.items():
        head, dot, rest = key.partition(".")
        if dot and head in groups:
            into(head, rest, value)
        elif isinstance(value, dict) and key not in groups:  # a nested table or a dotted key's
            raise ParameterError(_unknown(cls, f"{key}.{next(iter(value), '')}", where, groups))
        elif key in groups:
            if not isinstance(value, dict):
                raise ParameterError(
                    f"{where}: '{key}' is a group of options, not one; set them as {key}.KEY = value "
                    f"({', '.join(option_names(groups[key], key + '.'))})")
            for sub, item in value.items():
                into(key, sub, item)
        elif key in fields:
            out[key] = value
        elif key in owner and not dot:
            into(owner[key], key, value)
        else:
            raise ParameterError(_unknown(cls, key, where, groups))
    return out


def _unknown(cls: type, key: str, where: str, groups: dict[str, type]) -> str:
    head, dot, _ = key.partition(".")
    if dot and groups and head not in groups:
        return f"{where}: unknown group '{head}' in '{key}'; groups: {', '.join(groups)}"
    known = option_names(cls)
    close = difflib.get_close_matches(key, known, n=3)
    hint = f"did you mean {' or '.join(close)}? " if close else ""
    if not groups:
        return f"{where}: unknown option '{key}'; {hint}known options: {', '.join(sorted(known))}"
    return (f"{where}: unknown option '{key}'; {hint}options are GROUP.KEY with the groups "
            f"{', '.join(groups)} (each documented in its config class)")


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
