"""The axis readers (``template derive --axis``, ``segment --axis``) end every input — byte
flips and truncations of a small IFC file, alignments broken in one way each, CSV axes of
NaN or no length — in an axis or one AxisError/InputFileError line naming the file."""

import sys

import numpy as np
import pytest
from axis_samples import AXIS_BREAKS, AXIS_POINTS, write_axis_sample
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from bridgetwin.axis.read import read_alignment
from bridgetwin.cli import main
from bridgetwin.core.errors import AxisError, BridgetwinError, InputFileError


def test_the_sample_alignment_reads(tmp_path):
    np.testing.assert_allclose(read_alignment(write_axis_sample(tmp_path / "axis.ifc")).points, AXIS_POINTS)


@settings(
    max_examples=60,
    deadline=None,
    derandomize=True,
    database=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture],
)
@given(
    flips=st.lists(st.tuples(st.integers(0, 1200), st.integers(0, 255)), min_size=1, max_size=6),
    cut=st.one_of(st.none(), st.integers(0, 1200)),
)
def test_a_damaged_ifc_axis_reads_or_is_refused_in_one_line(tmp_path, flips, cut):
    data = bytearray(write_axis_sample(tmp_path / "valid.ifc").read_bytes())
    for position, value in flips:
        data[position % len(data)] = value
    path = tmp_path / "damaged.ifc"
    path.write_bytes(bytes(data if cut is None else data[:cut]))
    try:
        alignment = read_alignment(path)
    except BridgetwinError as error:
        assert "damaged.ifc" in str(error) and "\n" not in str(error), str(error)
    else:
        assert len(alignment.points) >= 2 and np.isfinite(alignment.points).all()


@pytest.mark.parametrize("brk", AXIS_BREAKS[:-1], ids=lambda b: b[1][:40])
def test_an_alignment_broken_in_one_way_is_refused_by_name(tmp_path, brk):
    path = write_axis_sample(tmp_path / "broken.ifc", brk)
    with pytest.raises((AxisError, InputFileError), match="broken.ifc"):
        read_alignment(path)


def test_a_damaged_line_outside_the_alignment_is_passed_over(tmp_path):
    path = write_axis_sample(tmp_path / "axis.ifc", AXIS_BREAKS[-1])
    np.testing.assert_allclose(read_alignment(path).points, AXIS_POINTS)


@pytest.mark.parametrize(
    "rows, match",
    [("0,0,1\nnan,0,1\n", "NaN"), ("5,5,1\n5,5,2\n", "no length"), ("0,0,1\n", "at least 2 rows"), ("0,0\n1,1\n", "x,y,z")],
)
def test_a_csv_axis_of_nan_or_no_length_is_refused_by_name(tmp_path, rows, match):
    path = tmp_path / "axis.csv"
    path.write_text("x,y,z\n" + rows)
    with pytest.raises(AxisError, match=match):
        read_alignment(path)


def test_template_derive_with_a_broken_axis_prints_one_line_and_exits_2(tmp_path, monkeypatch, capsys):
    path = write_axis_sample(tmp_path / "broken.ifc", AXIS_BREAKS[0])
    cloud = tmp_path / "labeled.las"
    from bridgetwin.core.types import PointCloud
    from bridgetwin.io import write_cloud

    rng = np.random.default_rng(3)
    write_cloud(PointCloud(rng.uniform(0, 10, (200, 3)), label=np.ones(200, np.uint8)), cloud)
    command = ["template", "derive", str(cloud), "--station", "5", "--axis", str(path), "-o", str(tmp_path / "t")]
    monkeypatch.setattr(sys, "argv", ["bridgetwin", *command])
    with pytest.raises(SystemExit) as exit_:
        main()
    err = capsys.readouterr().err
    assert exit_.value.code == 2 and err.count("\n") == 1 and "broken.ifc" in err, err
