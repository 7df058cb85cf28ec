"""Names from data that become file names: only plain names inside their folder pass."""

import pytest

from bridgetwin.core.errors import ParameterError, TemplateError
from bridgetwin.core.names import check_name, child_path, is_safe_name


@pytest.mark.parametrize("name", ["pier", "pier_cap", "box_girder_s20.0_1", "guardrail-left", "A1", "bearing_s-3.5"])
def test_plain_names_pass(name):
    assert is_safe_name(name) and check_name(name, "class") == name


@pytest.mark.parametrize(
    "name",
    ["../../x", "/somewhere/X", "a/b", "a\\b", "..", ".hidden", "", " pier", "pier cap", "x" * 101,
     "pier\x00", "é", "a..b", 5, None],
)
def test_hostile_names_are_refused_with_what_they_name(name):
    assert not is_safe_name(name)
    with pytest.raises(TemplateError, match="template name"):
        check_name(name, "template name", TemplateError)


def test_a_child_path_lies_directly_in_its_folder(tmp_path):
    assert child_path(tmp_path, "pier_2", ".ply") == tmp_path / "pier_2.ply"
    with pytest.raises(ParameterError, match="mesh instance '../pier'"):
        child_path(tmp_path, "../pier", ".ply", "mesh instance")
