"""A small synthetic bridge run through the whole pipeline once, for the report tests."""

from pathlib import Path

import pytest

from bridgetwin.pipeline import load_project, run_project, write_project_file
from bridgetwin.synth.output import write_synth
from bridgetwin.synth.run import synthesize


@pytest.fixture(scope="session")
def small_run(tmp_path_factory):
    """(folder, RunResult) of a two-span 20 m bridge scanned at 0.1 m, with its truth."""
    folder: Path = tmp_path_factory.mktemp("report-run")
    made = synthesize("demo", ["spans=2", "span_length=10"], {"spacing": 0.1}, seed=3)
    write_synth(made.bridge, folder / "synth", made.cloud, made.templates)
    values = {
        "project": {"name": "small bridge", "cloud": "synth/scan.laz", "templates": "synth/templates",
                    "truth": "synth/truth", "epsg": 2056, "output": "out"},
        "prepare": {"spacing": 0.1},
        "segment": {"uncertain": "accept"},
        "mesh": {"method": "auto", "allow_partial": True},
        "report": {"express_rules": False},
    }
    project = load_project(write_project_file(folder / "project.toml", values))
    return folder, run_project(project)
