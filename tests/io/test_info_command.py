import json
import sys

import numpy as np
import pytest

from bridgetwin.cli import main
from bridgetwin.core.types import PointCloud
from bridgetwin.io import write_cloud


def run(monkeypatch, capsys, *args):
    """Run the console entry point in-process; returns (exit code, stdout, stderr)."""
    monkeypatch.setattr(sys, "argv", ["bridgetwin", *map(str, args)])
    code = 0
    try:
        main()
    except SystemExit as exit_:
        code = exit_.code
    out = capsys.readouterr()
    return code, out.out, out.err


@pytest.fixture
def labeled(tmp_path, rng):
    cloud = PointCloud(
        rng.uniform(0, 10, (500, 3)), label=np.repeat([1, 2], 250), instance=np.repeat([1, 2], 250)
    )
    return write_cloud(cloud, tmp_path / "labeled.laz")


def test_info_json_reports_counts_by_class_name(monkeypatch, capsys, labeled):
    code, out, _ = run(monkeypatch, capsys, "info", labeled, "--json")
    summary = json.loads(out)
    assert code == 0
    assert summary["count"] == 500
    assert summary["label_counts"] == {"box_girder": 250, "pier": 250}
    assert summary["instance_counts"] == {"box_girder": 1, "pier": 1}


def test_info_prints_a_table_for_people(monkeypatch, capsys, labeled):
    code, out, _ = run(monkeypatch, capsys, "info", labeled)
    assert code == 0
    assert "box_girder" in out and "500" in out and "LAZ" in out


def test_info_on_an_empty_cloud_reports_zero_points(monkeypatch, capsys, tmp_path):
    path = write_cloud(PointCloud(np.zeros((0, 3))), tmp_path / "empty.ply")
    code, out, _ = run(monkeypatch, capsys, "info", path, "--json")
    assert code == 0 and json.loads(out)["count"] == 0


def _bad_files(tmp_path):
    good = write_cloud(PointCloud(np.random.default_rng(1).uniform(0, 1, (2000, 3))), tmp_path / "c.laz")
    cut = tmp_path / "cut.laz"
    cut.write_bytes(good.read_bytes()[:1500])
    (tmp_path / "scan.obj").write_text("v 0 0 0\n")
    (tmp_path / "nan.xyz").write_text("1 2 3\nnan 2 3\n")
    (tmp_path / "broken.e57").write_bytes(b"ASTM-E57" + bytes(2000))
    return {
        "missing": (tmp_path / "missing.las", "not found"),
        "unknown extension": (tmp_path / "scan.obj", "unknown point cloud extension"),
        "truncated laz": (cut, "cut.laz"),
        "nan coordinates": (tmp_path / "nan.xyz", "1 point(s) have NaN"),
        "corrupt e57": (tmp_path / "broken.e57", "not a readable E57"),
    }


@pytest.mark.parametrize(
    "case", ["missing", "unknown extension", "truncated laz", "nan coordinates", "corrupt e57"]
)
def test_bad_input_exits_with_code_2_and_one_line_on_stderr(monkeypatch, capsys, tmp_path, case):
    path, expected = _bad_files(tmp_path)[case]
    code, out, err = run(monkeypatch, capsys, "info", path)
    assert code == 2
    assert err.count("\n") == 1 and err.startswith("bridgetwin: error: ")
    assert expected in err
    assert "Traceback" not in err + out
