import sys

import pytest
from prepare_scenes import small_bridge

from bridgetwin.cli import main
from bridgetwin.io import read_cloud, write_cloud


def run(monkeypatch, *args) -> int:
    monkeypatch.setattr(sys, "argv", ["bridgetwin", *map(str, args)])
    try:
        main()
    except SystemExit as stop:
        return int(stop.code or 0)
    return 0


@pytest.fixture
def scan_file(rng, tmp_path):
    path = tmp_path / "scan.laz"
    write_cloud(small_bridge(rng, density=300), path)
    return path


def test_prepare_writes_the_output_and_tells_points_in_and_out(monkeypatch, capsys, scan_file, tmp_path):
    out = tmp_path / "prepared.laz"
    code = run(monkeypatch, "prepare", scan_file, "-o", out, "--spacing", "0.1", "--stream",
               "--chunk-size", "5000", "--tile-points", "3000")
    text = capsys.readouterr().err
    assert code == 0
    n = len(read_cloud(out))
    assert f"{n:,} points of {len(read_cloud(scan_file)):,}" in text and "streamed" in text


@pytest.mark.parametrize(
    "options, words",
    [
        (["--spacing", "0"], "spacing"),
        (["--spacing", "-0.05"], "spacing"),
        (["--crop-box", "100,100,0,101,101,1"], "crop box"),
        (["--crop-box", "1,2,3"], "--crop-box"),
    ],
)
@pytest.mark.parametrize("stream", ["--stream", "--no-stream"])
def test_bad_input_gives_exit_code_2_and_one_line_on_stderr(
    monkeypatch, capsys, scan_file, tmp_path, options, words, stream
):
    out = tmp_path / "prepared.laz"
    code = run(monkeypatch, "prepare", scan_file, "-o", out, stream, *options)
    err = capsys.readouterr().err
    assert code == 2
    assert err.count("\n") == 1 and err.startswith("bridgetwin: error:") and words in err
    assert not out.exists()


def test_a_polygon_crop_from_a_file_is_applied(monkeypatch, capsys, scan_file, tmp_path):
    plan = tmp_path / "plan.csv"
    plan.write_text("x,y\n-5,-3\n0,-3\n0,3\n-5,3\n")
    out = tmp_path / "west.laz"
    assert run(monkeypatch, "prepare", scan_file, "-o", out, "--crop-polygon", plan) == 0
    assert read_cloud(out).xyz[:, 0].max() <= 0.0005
