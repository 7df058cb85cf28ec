"""The examples in the docstrings of every stage's front (objects, workflow, folder) run
and give what they show. Examples that need a scan and templates are marked +SKIP."""

from __future__ import annotations

import doctest
import importlib
import sys

import pytest

STAGES = ("prepare", "segment", "mesh", "model", "structural")
FRONT = ("objects", "workflow", "folder")
MODULES = [f"bridgetwin.{stage}.{part}" for stage in STAGES for part in FRONT] + ["bridgetwin.model.inputs"]


@pytest.mark.parametrize("name", MODULES)
def test_the_examples_of_the_stage_front_run(name, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # examples that write relative paths write here
    module = importlib.import_module(name)
    finder = doctest.DocTestFinder(exclude_empty=True)
    runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    tests = [t for t in finder.find(module, name) if t.examples]
    assert tests, f"{name} has no example in its docstrings"
    report = sys.stdout.write  # doctest swaps sys.stdout while an example runs
    for test in tests:
        runner.run(test, out=report)
    result = runner.summarize(verbose=False)
    assert result.failed == 0, f"{result.failed} of {result.attempted} examples of {name} failed (output above)"


def test_every_public_function_of_the_front_has_an_example():
    missing = []
    for name in MODULES:
        module = importlib.import_module(name)
        for key, value in vars(module).items():
            if key.startswith("_") or getattr(value, "__module__", None) != name:
                continue
            if callable(value) and not isinstance(value, type) and ">>>" not in (value.__doc__ or ""):
                missing.append(f"{name}.{key}")
    assert missing == []
