"""The defects commands: one line and exit code 2 on bad input, nothing changed; JSON
output of list and docs."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[2] / "src"


def run(*args: str, stdin: str | None = None) -> subprocess.CompletedProcess:
    env = dict(os.environ, PYTHONPATH=str(SRC), BRIDGETWIN_USER="carla")
    return subprocess.run([sys.executable, "-m", "bridgetwin.cli", *args], capture_output=True, text=True, env=env,
                          input=stdin)


def listed(folder: Path) -> list[dict]:
    from bridgetwin.defects import DefectProject

    with DefectProject(folder) as project:
        return project.list()


@pytest.fixture(scope="module")
def cli_project(small_bridge, tmp_path_factory):
    folder = tmp_path_factory.mktemp("cli") / "project"
    assert run("defects", "init", "--ifc", str(small_bridge.ifc), "-p", str(folder)).returncode == 0
    return folder


def test_add_attach_list_and_docs_as_json(cli_project, small_bridge, tmp_path):
    x, y, z = small_bridge.on_pier(0.7)
    added = run("defects", "add", "-p", str(cli_project), "--element", small_bridge.guids["pier"], "--type", "crack",
                "--at", f"{x},{y},{z}", "--radius", "0.3", "--grade", "3", "--crack-width", "0.2")
    assert added.returncode == 0, added.stderr
    guid = added.stdout.strip()
    photo = tmp_path / "p.png"
    photo.write_bytes(b"\x89PNG\r\n\x1a\n" + bytes(10))
    assert run("defects", "attach", guid, str(photo), "--type", "photo", "-p", str(cli_project)).returncode == 0
    listed = json.loads(run("defects", "list", "--json", "--type", "crack", "-p", str(cli_project)).stdout)
    assert [d["guid"] for d in listed] == [guid] and listed[0]["created_by"] == "carla"
    docs = json.loads(run("defects", "docs", guid, "--json", "--type", "photo", "-p", str(cli_project)).stdout)
    assert docs[0]["versions"][0]["filename"] == "p.png"
    history = json.loads(run("defects", "history", guid, "--json", "-p", str(cli_project)).stdout)
    assert [(h["who"], h["action"]) for h in history] == [("carla", "create")]


@pytest.mark.parametrize("case", ["unknown element", "off the surface", "unknown type", "missing columns", "stale version",
                                  "NaN position", "absurd position", "absurd radius", "zero normal"])
def test_bad_input_is_one_line_exit_2_and_changes_nothing(cli_project, small_bridge, tmp_path, case):
    pier = small_bridge.guids["pier"]
    x, y, z = small_bridge.on_pier(2.0)
    before = listed(cli_project)
    if case == "stale version":
        guid = run("defects", "add", "-p", str(cli_project), "--element", pier, "--type", "leakage", "--at",
                   f"{x},{y},{z}", "--radius", "0.3", "--severity", "low").stdout.strip()
        assert run("defects", "edit", guid, "--version", "1", "--status", "monitored", "-p", str(cli_project)).returncode == 0
        before = listed(cli_project)
        args = ["defects", "edit", guid, "--version", "1", "--status", "repaired"]
    elif case == "missing columns":
        path = tmp_path / "short.csv"
        path.write_text(f"element,type,x,y\n{pier},crack,{x},{y}\n")
        args = ["defects", "import", str(path)]
    else:
        element = "1234567890123456789012" if case == "unknown element" else pier
        kind = "mould" if case == "unknown type" else "crack"
        at = {"off the surface": f"{x},{y},{z + 30}", "NaN position": f"nan,{y},{z}",
              "absurd position": f"1e300,{y},{z}"}.get(case, f"{x},{y},{z}")
        radius = "1e300" if case == "absurd radius" else "0.3"
        args = ["defects", "add", "--element", element, "--type", kind, "--at", at, "--radius", radius, "--grade", "2"]
        if case == "zero normal":
            args += ["--normal", "0,0,0"]
    result = run(*args, "-p", str(cli_project))
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("bridgetwin: error: ") and "Traceback" not in result.stderr
    assert listed(cli_project) == before
