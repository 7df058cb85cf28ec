"""Every point cloud and template reader ends every input — byte flips and truncations of
small valid files, JSON metadata of the wrong shape — in success or in one BridgetwinError
line naming the file; never in another exception.

The examples are drawn by hypothesis with a fixed derandomized seed, so CI runs the same
cases every time; bench/fuzz_readers.py runs the same readers on many more.
"""

import json
import struct
import sys
from pathlib import Path

import fuzz_samples as fs
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from bridgetwin.cli import main
from bridgetwin.core.errors import BridgetwinError, InputFileError, TemplateError
from bridgetwin.io import cloud_info, read_cloud
from bridgetwin.io.templates import read_template

FUZZ = settings(
    max_examples=25,
    deadline=None,
    derandomize=True,
    database=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)

# flips mostly in the first bytes (headers, VLRs, comments), some anywhere; a cut or none
flips = st.lists(
    st.tuples(st.one_of(st.integers(0, 3000), st.integers(0, 1 << 20)), st.integers(0, 255)),
    min_size=1,
    max_size=8,
)
cuts = st.one_of(st.none(), st.integers(0, 1 << 16))


def ends_cleanly(read, path: Path, name: str | None = None) -> None:
    """``read(path)`` succeeds or raises a one-line BridgetwinError naming the file (or
    ``name``, the file it read beside it); any other exception propagates and fails the
    test with its traceback."""
    try:
        read(path)
    except BridgetwinError as error:
        message = str(error)
        assert (name or path.name) in message and "\n" not in message, message


@pytest.fixture(scope="module")
def samples(tmp_path_factory) -> dict[str, Path]:
    return fs.write_cloud_samples(tmp_path_factory.mktemp("samples"))


@pytest.fixture(scope="module")
def template_folder(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("template")
    fs.write_template_sample(folder)
    return folder


def test_the_samples_themselves_read(samples, template_folder):
    for path in samples.values():
        assert len(read_cloud(path)) == 64
    assert read_template(template_folder / "pier.json").expected_count == 2


@pytest.mark.parametrize("kind", [".las", ".laz", ".ply", ".ply ascii", ".xyz", ".pts", ".txt", ".e57"])
@FUZZ
@given(flips=flips, cut=cuts)
def test_a_damaged_cloud_file_reads_or_is_refused_in_one_line(samples, tmp_path, kind, flips, cut):
    sample = samples[kind]
    path = tmp_path / f"damaged{sample.suffix}"
    path.write_bytes(fs.mutate(sample.read_bytes(), flips, cut))
    ends_cleanly(fs.read_and_describe, path)


@FUZZ
@given(flips=flips, cut=cuts)
def test_a_damaged_sidecar_reads_or_is_refused_in_one_line(template_folder, flips, cut):
    sidecar = template_folder / "damaged.json"
    valid = json.loads((template_folder / "pier.json").read_text())
    valid["image"], valid["mask"] = "pier.png", "pier.mask.png"
    sidecar.write_bytes(fs.mutate(json.dumps(valid).encode(), flips, cut))
    ends_cleanly(read_template, sidecar)


@FUZZ
@given(flips=flips, cut=cuts)
def test_a_damaged_template_image_reads_or_is_refused_in_one_line(template_folder, tmp_path, flips, cut):
    folder = tmp_path / "t"
    folder.mkdir(exist_ok=True)
    for name in ("pier.json", "pier.mask.png"):
        (folder / name).write_bytes((template_folder / name).read_bytes())
    (folder / "pier.png").write_bytes(fs.mutate((template_folder / "pier.png").read_bytes(), flips, cut))
    ends_cleanly(read_template, folder / "pier.json", name="pier")


# --- metadata of the wrong shape ------------------------------------------------------------

CLOUD_PAYLOADS = fs.NOT_OBJECTS + fs.BROKEN_JSON + fs.WRONG_META


@pytest.mark.parametrize("suffix", [".las", ".laz"])
@pytest.mark.parametrize("payload", CLOUD_PAYLOADS + ["\udcff\udcfe"], ids=lambda p: p[:24])
def test_a_las_vlr_of_the_wrong_shape_is_refused_by_name(samples, tmp_path, suffix, payload):
    path = fs.las_with_vlr(samples[suffix], payload.encode("utf-8", "surrogateescape"), tmp_path / f"m{suffix}")
    for read in (read_cloud, cloud_info):
        with pytest.raises(InputFileError, match="bridgetwin VLR"):
            read(path)


@pytest.mark.parametrize(
    "key, payload",
    [("bridgetwin_classes", p) for p in fs.NOT_OBJECTS + fs.BROKEN_JSON + fs.WRONG_CLASSES]
    + [("bridgetwin_meta", p) for p in fs.NOT_OBJECTS + fs.BROKEN_JSON + fs.WRONG_META],
    ids=lambda p: p[:24],
)
def test_a_ply_or_text_comment_of_the_wrong_shape_is_refused_by_name(samples, tmp_path, key, payload):
    for source in (".ply", ".ply ascii"):
        path = fs.ply_with_comment(samples[source], key, payload, tmp_path / "m.ply")
        with pytest.raises(InputFileError, match=f"comment {key}"):
            fs.read_and_describe(path)
    for suffix in (".xyz", ".pts", ".txt"):
        path = fs.text_with_comment(samples[suffix], key, payload, tmp_path / f"m{suffix}")
        with pytest.raises(InputFileError, match=f"# {key}"):
            fs.read_and_describe(path)


@pytest.mark.parametrize(
    "key, payload",
    [("classes", p) for p in fs.NOT_OBJECTS + fs.BROKEN_JSON + fs.WRONG_CLASSES]
    + [("meta", p) for p in fs.NOT_OBJECTS + fs.BROKEN_JSON + fs.WRONG_META],
    ids=lambda p: p[:24],
)
def test_an_e57_metadata_node_of_the_wrong_shape_is_refused_by_name(tmp_path, key, payload):
    path = fs.e57_with_root(key, payload, tmp_path / "m.e57")
    with pytest.raises(InputFileError, match=f"bridgetwin:{key}"):
        fs.read_and_describe(path)


@pytest.mark.parametrize("case", fs.sidecar_cases(), ids=lambda c: str(c)[:30])
def test_a_sidecar_of_the_wrong_shape_is_refused_by_name(tmp_path, case):
    sidecar = fs.write_sidecar_case(fs.write_template_sample(tmp_path), case)
    with pytest.raises(TemplateError, match="pier.json: the template sidecar"):
        read_template(sidecar)


def test_metadata_of_the_right_shape_still_reads(samples, tmp_path):
    payload = '{"origin": [1, 2, 3], "crs": null, "attributes": ["label"], "later": {"any": 1}}'
    cloud = read_cloud(fs.las_with_vlr(samples[".las"], payload.encode(), tmp_path / "m.las"))
    assert cloud.origin.tolist() == [1.0, 2.0, 3.0] and cloud.crs == "EPSG:2056"  # the WKT VLR
    assert cloud.attributes() == ["label"]
    path = fs.ply_with_comment(samples[".ply"], "bridgetwin_classes", '{"0": "a", "255": "b"}', tmp_path / "m.ply")
    cloud = read_cloud(path)
    assert cloud.classes == {0: "a", 255: "b"}


@pytest.mark.parametrize(
    "make",
    [
        lambda s, d: fs.las_with_vlr(s[".laz"], b'{"origin": [1, 2]}', d / "bad.laz"),
        lambda s, d: fs.ply_with_comment(s[".ply"], "bridgetwin_meta", '{"crs": 5}', d / "bad.ply"),
        lambda s, d: fs.text_with_comment(s[".xyz"], "bridgetwin_classes", "[1, 2]", d / "bad.xyz"),
        lambda s, d: fs.e57_with_root("classes", '{"1": 5}', d / "bad.e57"),
        lambda s, d: fs.las_with_vlr(s[".las"], b'{"classes": ' + b"{" * 30_000, d / "bad.las"),
    ],
    ids=["laz origin", "ply crs", "xyz classes", "e57 classes", "las nesting"],
)
def test_info_on_wrong_metadata_prints_one_line_and_exits_2(samples, tmp_path, monkeypatch, capsys, make):
    path = make(samples, tmp_path)
    monkeypatch.setattr(sys, "argv", ["bridgetwin", "info", str(path)])
    with pytest.raises(SystemExit) as exit_:
        main()
    err = capsys.readouterr().err
    assert exit_.value.code == 2
    assert err.count("\n") == 1 and err.startswith("bridgetwin: error: ") and path.name in err
    assert "Traceback" not in err


# --- counts that announce more than the file holds ----------------------------------------

LAS_HEADER_LIES = {
    "VLR count": (100, struct.pack("<I", 0xFFFFFFFF)),
    "point data offset": (96, struct.pack("<I", 0xFFFFFFF0)),
    "point count": (247, struct.pack("<Q", 1 << 60)),
    "EVLR count": (235, struct.pack("<QI", 400, 0xFFFFFFFF)),
}


@pytest.mark.parametrize("suffix", [".las", ".laz"])
@pytest.mark.parametrize("field", list(LAS_HEADER_LIES))
def test_a_las_header_announcing_more_than_the_file_holds_is_refused_before_reading(samples, tmp_path, suffix, field):
    offset, value = LAS_HEADER_LIES[field]
    data = bytearray(samples[suffix].read_bytes())
    data[offset : offset + len(value)] = value
    path = tmp_path / f"lying{suffix}"
    path.write_bytes(bytes(data))
    for read in (read_cloud, cloud_info):
        with pytest.raises(InputFileError, match="lying.*(header is corrupt|truncated)"):
            read(path)


@pytest.mark.parametrize("kind", [".ply", ".ply ascii"])
def test_a_ply_vertex_count_beyond_the_file_is_refused_before_reading(samples, tmp_path, kind):
    data = samples[kind].read_bytes().replace(b"element vertex 64\n", b"element vertex 99999999999999\n")
    path = tmp_path / "lying.ply"
    path.write_bytes(data)
    with pytest.raises(InputFileError, match="lying.ply.*truncated"):
        read_cloud(path)


@pytest.mark.parametrize("count", ["inf", "nan", "-5", "2.5", "1e400"])
def test_a_pts_count_that_is_no_count_is_refused_by_name(samples, tmp_path, count):
    lines = samples[".pts"].read_text().split("\n")
    path = tmp_path / "lying.pts"
    path.write_text("\n".join([count] + lines[1:]))
    with pytest.raises(InputFileError, match="lying.pts: line 1 .*point count"):
        read_cloud(path)


@pytest.mark.parametrize("damage", ["flip", "cut"])
def test_a_damaged_template_png_is_refused_without_decoder_noise(template_folder, tmp_path, capfd, damage):
    for name in ("pier.json", "pier.mask.png", "pier.png"):
        (tmp_path / name).write_bytes((template_folder / name).read_bytes())
    png = bytearray((tmp_path / "pier.png").read_bytes())
    png = png[: len(png) // 2] if damage == "cut" else png[:60] + bytes([png[60] ^ 0xFF]) + png[61:]
    (tmp_path / "pier.png").write_bytes(bytes(png))
    with pytest.raises(TemplateError, match="pier.png: not a readable PNG image"):
        read_template(tmp_path / "pier.json")
    assert capfd.readouterr().err == ""  # no libpng lines beside the one error line
