import dataclasses
import typing

import pytest

from bridgetwin.core.config import config_from_table, override_config
from bridgetwin.core.errors import ParameterError
from bridgetwin.mesh.config import MeshConfig


def test_every_number_option_declares_its_bounds_and_names_one_group():
    seen = {}
    hints = typing.get_type_hints(MeshConfig)
    for f in dataclasses.fields(MeshConfig):
        group = hints[f.name]
        group_hints = typing.get_type_hints(group)
        for option in dataclasses.fields(group):
            assert option.name not in seen, f"{option.name} is in {seen.get(option.name)} and {f.name}"
            seen[option.name] = f.name
            hint = group_hints[option.name]
            kinds = {hint, *typing.get_args(hint), *(a for t in typing.get_args(hint) for a in typing.get_args(t))}
            if kinds & {int, float}:
                assert "bounds" in option.metadata, f"{f.name}.{option.name} has no bounds"


def test_the_partition_override_and_the_simplification_are_options_like_any_other():
    config = config_from_table(MeshConfig, {"partition": {"cells": [20, 2, 1]}, "partition.overlap": 0.1,
                                            "simplify.simplify_tolerance": 0}, "[mesh]")
    assert config.partition.cells == (20, 2, 1) and config.partition.overlap == 0.1
    assert config.simplify.simplify_tolerance == 0.0
    assert config_from_table(MeshConfig, {"cells": [20, 2, 1]}, "[mesh]").partition.cells == (20, 2, 1)
    with pytest.raises(ParameterError, match=r"100,100,100 makes 1,000,000 partition cells"):
        override_config(MeshConfig(), {"partition.cells": "100,100,100"}, "mesh")
    with pytest.raises(ParameterError, match=r"mesh.partition: unknown option 'cels'; did you mean cells"):
        override_config(MeshConfig(), {"partition.cels": "1,1,1"}, "mesh")
