from dataclasses import dataclass
from typing import Literal

import pytest

from bridgetwin.core.config import config_from_table, parse_assignments
from bridgetwin.core.errors import ParameterError


@dataclass(frozen=True)
class Options:
    spacing: float = 0.05
    spans: int = 3
    policy: Literal["accept", "reject", "ask"] = "ask"
    classes: tuple[str, ...] = ()
    box: tuple[float, float] | None = None
    verbose: bool = False


def test_values_from_the_command_line_are_parsed_to_the_field_types():
    table = parse_assignments(["spacing=0.1", "spans=7", "classes=pier,bearing", "box=1,2", "verbose=yes"], "synth")
    options = config_from_table(Options, table, "synth")
    assert options == Options(0.1, 7, "ask", ("pier", "bearing"), (1.0, 2.0), True)


def test_an_unknown_option_is_named_with_its_section():
    with pytest.raises(ParameterError, match=r"prepare: unknown option 'spacin'.*spacing"):
        config_from_table(Options, {"spacin": 0.1}, "prepare")


def test_a_wrong_type_names_the_option():
    with pytest.raises(ParameterError, match=r"segment.spans: expected an integer"):
        config_from_table(Options, {"spans": 2.5}, "segment")
    with pytest.raises(ParameterError, match=r"segment.policy: must be one of"):
        config_from_table(Options, {"policy": "maybe"}, "segment")
    with pytest.raises(ParameterError, match=r"segment.spacing: expected a number"):
        config_from_table(Options, {"spacing": "fast"}, "segment")


def test_a_malformed_assignment_is_refused():
    with pytest.raises(ParameterError, match="key=value"):
        parse_assignments(["radius"], "synth")
