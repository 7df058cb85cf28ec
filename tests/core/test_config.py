import math
from dataclasses import dataclass, field
from typing import Literal

import pytest

from bridgetwin.core.config import bounded, check_fields, config_from_table, override_config, parse_assignments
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
    from bridgetwin.mesh.config import BaselineConfig, MeshConfig, SimplifyConfig
    from bridgetwin.prepare.config import PrepareConfig
    from bridgetwin.segment.config import InstanceConfig, SectionConfig, SegmentConfig
    from bridgetwin.segment.templates import DeriveConfig

    cases = [
        (PrepareConfig, "spacing", math.nan), (PrepareConfig, "spacing", 1e300), (PrepareConfig, "sor_k", 10**9),
        (AxisConfig, "cell", 0.0), (AxisConfig, "min_width_share", 2.0), (DeriveConfig, "context", math.inf),
    ]
    for cls, name, value in cases:
        with pytest.raises(ParameterError, match=name):
            cls(**{name: value})
    grouped = [
        (lambda: SegmentConfig(section=SectionConfig(pixel_size=math.nan)), "section.pixel_size"),
        (lambda: SegmentConfig(section=SectionConfig(max_stack_bytes=0)), "section.max_stack_bytes"),
        (lambda: SegmentConfig(section=SectionConfig(deck_band=(math.inf, 0.5))), "section.deck_band"),
        (lambda: SegmentConfig(instance=InstanceConfig(instance_gap=-1.0)), "instance.instance_gap"),
        (lambda: MeshConfig(simplify=SimplifyConfig(simplify_tolerance=math.nan)), "simplify.simplify_tolerance"),
        (lambda: MeshConfig(baseline=BaselineConfig(bpa_radii_spacings=(1.5, -3.0))), "baseline.bpa_radii_spacings"),
    ]
    for make, name in grouped:
        with pytest.raises(ParameterError, match=name):
            make()
    for cls in (PrepareConfig, SegmentConfig, MeshConfig, AxisConfig, DeriveConfig):
        cls()  # the defaults lie within their own bounds


@dataclass(frozen=True)
class Inner:
    reach: float = bounded(1.0, low=0.0)
    policy: Literal["accept", "reject"] = "accept"


@dataclass(frozen=True)
class Outer:
    first: Inner = field(default_factory=Inner)
    second: Inner = field(default_factory=Inner)

    def __post_init__(self):
        check_fields(self, "stage")


def test_a_group_is_set_by_dotted_key_or_nested_table_and_its_bare_keys_are_refused_when_ambiguous():
    by_dots = config_from_table(Outer, {"first.reach": 2.0, "second.policy": "reject"}, "stage")
    by_table = config_from_table(Outer, {"first": {"reach": 2.0}, "second": {"policy": "reject"}}, "stage")
    assert by_dots == by_table == Outer(Inner(2.0), Inner(1.0, "reject"))
    changed = override_config(by_dots, {"second.reach": "3"}, "stage")
    assert changed == Outer(Inner(2.0), Inner(3.0, "reject"))  # the rest of each group kept
    with pytest.raises(ParameterError, match=r"stage: unknown option 'reach'"):
        config_from_table(Outer, {"reach": 2.0}, "stage")  # a key of two groups names neither


def test_an_unknown_group_or_key_is_one_error_naming_it():
    with pytest.raises(ParameterError, match=r"stage: unknown group 'third' in 'third.reach'; groups: first, second"):
        config_from_table(Outer, {"third.reach": 1.0}, "stage")
    with pytest.raises(ParameterError, match=r"stage.first: unknown option 'rech'"):
        config_from_table(Outer, {"first.rech": 1.0}, "stage")
    with pytest.raises(ParameterError, match=r"'first' is a group of options.*first.reach"):
        config_from_table(Outer, {"first": 1.0}, "stage")


def test_the_checker_names_a_group_field_and_refuses_nan_and_a_value_outside_a_literal():
    with pytest.raises(ParameterError, match=r"stage: second.reach must be a finite number >= 0, got nan"):
        Outer(second=Inner(reach=math.nan))
    with pytest.raises(ParameterError, match=r"stage: first.policy must be one of 'accept', 'reject', got 'maybe'"):
        Outer(first=Inner(policy="maybe"))
