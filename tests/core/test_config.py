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


def test_every_stage_config_refuses_nan_and_values_outside_its_field_bounds():
    import math

    import pytest

    from bridgetwin.axis.estimate import AxisConfig
    from bridgetwin.core.errors import ParameterError
    from bridgetwin.mesh.config import MeshConfig
    from bridgetwin.prepare.config import PrepareConfig
    from bridgetwin.segment.config import SegmentConfig
    from bridgetwin.segment.templates import DeriveConfig

    cases = [
        (PrepareConfig, "spacing", math.nan), (PrepareConfig, "spacing", 1e300), (PrepareConfig, "sor_k", 10**9),
        (SegmentConfig, "pixel_size", math.nan), (SegmentConfig, "max_stack_bytes", 0),
        (SegmentConfig, "deck_band", (math.inf, 0.5)), (SegmentConfig, "instance_gap", -1.0),
        (MeshConfig, "simplify_tolerance", math.nan), (MeshConfig, "bpa_radii_spacings", (1.5, -3.0)),
        (AxisConfig, "cell", 0.0), (AxisConfig, "min_width_share", 2.0), (DeriveConfig, "context", math.inf),
    ]
    for cls, name, value in cases:
        with pytest.raises(ParameterError, match=name):
            cls(**{name: value})
    for cls in (PrepareConfig, SegmentConfig, MeshConfig, AxisConfig, DeriveConfig):
        cls()  # the defaults lie within their own bounds
