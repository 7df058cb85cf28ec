import dataclasses
import math
import typing
from dataclasses import asdict

import pytest

from bridgetwin.core.config import config_from_table, override_config
from bridgetwin.core.errors import ParameterError
from bridgetwin.segment.config import MatchConfig, SectionConfig, SegmentConfig


def _groups(cls):
    hints = typing.get_type_hints(cls)
    return {f.name: hints[f.name] for f in dataclasses.fields(cls)}


def test_every_number_option_declares_its_bounds_and_names_one_group():
    seen = {}
    for group, cls in _groups(SegmentConfig).items():
        hints = typing.get_type_hints(cls)
        for f in dataclasses.fields(cls):
            assert f.name not in seen, f"{f.name} is in {seen.get(f.name)} and {group}"
            seen[f.name] = group
            numeric = any(t in (int, float) for t in (hints[f.name], *typing.get_args(hints[f.name]),
                                                       *(a for t in typing.get_args(hints[f.name]) for a in typing.get_args(t))))
            if numeric:
                assert "bounds" in f.metadata, f"{group}.{f.name} has no bounds"


def test_the_recorded_options_read_back_nested_and_flat_as_older_folders_hold_them():
    config = SegmentConfig(section=SectionConfig(pixel_size=0.05), match=MatchConfig(t1=0.8, foot_crops=(0.5,)))
    recorded = asdict(config)
    assert config_from_table(SegmentConfig, recorded, "matching.json") == config
    flat = {key: value for group in recorded.values() for key, value in group.items()}
    assert config_from_table(SegmentConfig, flat, "matching.json") == config


def test_command_line_settings_reach_their_group_and_are_checked():
    config = override_config(SegmentConfig(), {"match.t1": "0.9", "split.foot_reach": "none"}, "segment")
    assert config.match.t1 == 0.9 and config.split.foot_reach is None
    assert config.match.t2 == SegmentConfig().match.t2  # the rest untouched
    with pytest.raises(ParameterError, match=r"match.t2 <= match.t1"):
        override_config(SegmentConfig(), {"match.t1": "0.4"}, "segment")
    with pytest.raises(ParameterError, match=r"segment: section.pixel_size must be a finite number > 0"):
        SegmentConfig(section=SectionConfig(pixel_size=-math.inf))
    with pytest.raises(ParameterError, match=r"match.uncertain must be one of"):
        SegmentConfig(match=MatchConfig(uncertain="maybe"))  # type: ignore[arg-type]
