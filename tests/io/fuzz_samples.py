"""Small valid files of every format a reader takes, their mutations and files whose JSON
metadata has the wrong shape, for the reader fuzz tests (and bench/fuzz_readers.py).

Every reader must end each of these in success or in a BridgetwinError whose message is
one line naming the file, never in another exception.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path

import numpy as np

from bridgetwin.core.errors import BridgetwinError
from bridgetwin.core.types import PointCloud, Template

CLASSES = {0: "unlabeled", 1: "box_girder", 2: "pier"}
CLOUD_SUFFIXES = (".las", ".laz", ".ply", ".xyz", ".pts", ".txt", ".e57")

# JSON texts of the wrong shape for a metadata object, and for single values in it
NOT_OBJECTS = ["[1, 2]", '"text"', "5", "null", "true", "[]"]
BROKEN_JSON = ['{"classes": ', "{'origin': 1}", "{" * 30_000, "[" * 30_000 + "]" * 30_000]
HUGE_NUMBER = "1" + "0" * 5000  # Python refuses int() of more than 4300 digits
WRONG_CLASSES = [
    "[1, 2]", '"pier"', "5", '{"x": "pier"}', '{"1": 5}', '{"1": ["pier"]}', '{"999": "pier"}',
    '{"-1": "pier"}', '{"1": ""}', '{"1.5": "pier"}', f'{{"{HUGE_NUMBER}": "pier"}}',
]
WRONG_META = [
    '{"origin": [1, 2]}', '{"origin": "abc"}', '{"origin": [NaN, 0, 0]}', '{"origin": [1e400, 0, 0]}',
    '{"origin": [true, 0, 0]}', '{"origin": {"x": 1}}', '{"origin": [[1], 2, 3]}',
    f'{{"origin": [{HUGE_NUMBER}, 0, 0]}}',
    '{"crs": 5}', '{"crs": ["EPSG:2056"]}', '{"crs": {"epsg": 2056}}',
    '{"rgb_bits": "8"}', '{"rgb_bits": 7}', '{"rgb_bits": NaN}',
    '{"attributes": "label"}', '{"attributes": [5]}', '{"attributes": {"label": 1}}',
    '{"classes": [1, 2]}', '{"classes": {"1": 5}}',
]


def small_cloud(seed: int = 7, n: int = 64) -> PointCloud:
    """A labeled cloud of ``n`` points with every attribute, far from 0 (Swiss coordinates)."""
    rng = np.random.default_rng(seed)
    normals = rng.normal(size=(n, 3))
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    return PointCloud(
        rng.uniform([0, -6, -20], [30, 6, 2], (n, 3)) + [2_600_000.0, 1_200_000.0, 400.0],
        intensity=rng.integers(0, 65536, n),
        rgb=rng.integers(0, 256, (n, 3)) * 257,
        normals=normals,
        label=rng.choice(list(CLASSES), n),
        instance=rng.integers(0, 4, n),
        classes=CLASSES,
        origin=[2_600_000.0, 1_200_000.0, 400.0],
        crs="EPSG:2056",
    )


def write_cloud_samples(folder: Path) -> dict[str, Path]:
    """One small valid file per cloud extension in ``folder``: extension -> path."""
    from bridgetwin.io import write_cloud
    from bridgetwin.io.ply import write_ply

    cloud = small_cloud()
    paths = {suffix: write_cloud(cloud, folder / f"sample{suffix}") for suffix in CLOUD_SUFFIXES}
    paths[".ply ascii"] = write_ply(cloud, folder / "ascii.ply", binary=False)
    return paths


def write_template_sample(folder: Path) -> Path:
    """A valid 'pier' template (PNG, mask, sidecar) in ``folder``; returns the sidecar."""
    from bridgetwin.io.templates import write_template

    image = np.zeros((24, 16), np.uint8)
    image[4:20, 4:12] = 200
    template = Template(
        image=image, mask=image > 0, class_name="pier", pixel_size=0.05, name="pier",
        expected_count=2, rotation_range=(-5.0, 5.0), scale_range=(0.9, 1.1), anchor=(-1.0, -2.0),
    )
    return write_template(template, folder)


# --- mutations --------------------------------------------------------------------------


def mutate(data: bytes, flips: list[tuple[int, int]], cut: int | None) -> bytes:
    """``data`` with byte ``position % len`` set to ``value`` for each flip, then cut to
    ``cut`` bytes (None = not cut)."""
    out = bytearray(data)
    for position, value in flips:
        out[position % len(out)] = value
    return bytes(out if cut is None else out[:cut])


def random_mutation(data: bytes, rng: np.random.Generator, head: int = 4096) -> bytes:
    """A seeded random mutation: 1-8 byte flips (mostly in the first ``head`` bytes, where
    headers and metadata lie), and a truncation in one case out of four."""
    count = int(rng.integers(1, 9))
    reach = len(data) if rng.random() < 0.3 else min(head, len(data))
    flips = [(int(p), int(v)) for p, v in zip(rng.integers(0, reach, count), rng.integers(0, 256, count))]
    cut = int(rng.integers(0, len(data))) if rng.random() < 0.25 else None
    return mutate(data, flips, cut)


# --- metadata of the wrong shape --------------------------------------------------------


def las_with_vlr(sample: Path, payload: bytes, path: Path) -> Path:
    """The LAS/LAZ ``sample`` with the bridgetwin VLR's record data set to ``payload``."""
    import laspy

    las = laspy.read(sample)
    for vlr in las.header.vlrs:
        if vlr.user_id == "bridgetwin":
            vlr.record_data = payload
    las.write(path)
    return path


def _replace_comment(text: str, key: str, payload: str, prefix: str) -> str:
    lines = text.split("\n")
    for i, line in enumerate(lines):
        if line.startswith(f"{prefix}{key} "):
            lines[i] = f"{prefix}{key} {payload}"
    return "\n".join(lines)


def ply_with_comment(sample: Path, key: str, payload: str, path: Path) -> Path:
    """The PLY ``sample`` with its ``comment <key> {json}`` line holding ``payload``."""
    data = sample.read_bytes()
    end = data.index(b"end_header\n") + len(b"end_header\n")
    header = _replace_comment(data[:end].decode("ascii"), key, payload, "comment ")
    path.write_bytes(header.encode("utf-8", errors="surrogateescape") + data[end:])
    return path


def text_with_comment(sample: Path, key: str, payload: str, path: Path) -> Path:
    """The point list ``sample`` with its ``# <key> {json}`` line holding ``payload``."""
    path.write_text(_replace_comment(sample.read_text(), key, payload, "# "))
    return path


def e57_with_root(key: str, payload: str, path: Path) -> Path:
    """A one-scan E57 file whose bridgetwin root node ``key`` ("classes" or "meta") is the
    string ``payload`` (the other one valid)."""
    import pye57

    from bridgetwin.io import e57 as e57_io

    cloud = small_cloud()
    texts = {
        "classes": json.dumps({str(k): v for k, v in CLASSES.items()}),
        "meta": json.dumps({"origin": list(cloud.origin), "crs": cloud.crs}),
    }
    texts[key] = payload
    with pye57.E57(str(path), mode="w") as e57:
        libe57 = pye57.libe57
        e57.image_file.extensionsAdd(e57_io.EXTENSION_PREFIX, e57_io.EXTENSION_URI)
        e57.root.set(e57_io.CLASSES_NODE, libe57.StringNode(e57.image_file, texts["classes"]))
        e57.root.set(e57_io.META_NODE, libe57.StringNode(e57.image_file, texts["meta"]))
        e57_io._write_scan(e57, e57_io.E57Scan(cloud))
    return path


def sidecar_cases() -> list[object]:
    """Sidecar changes of the wrong shape: a whole JSON text (str), or a dict of keys to
    set (a value of None... is JSON null) merged into the valid sidecar."""
    nan, inf = float("nan"), float("inf")
    return [
        "[1, 2]", '"pier"', "5", "null", '{"class": ', "{" * 30_000,
        {"class": 5}, {"class": ""}, {"class": ["pier"]}, {"class": None},
        {"pixel_size": "0.05"}, {"pixel_size": nan}, {"pixel_size": inf}, {"pixel_size": -1}, {"pixel_size": 0},
        {"pixel_size": True}, {"pixel_size": [0.05]},
        {"view": 5}, {"view": "plan"}, {"view": None},
        {"mask": 5}, {"mask": ""}, {"mask": "../../etc/passwd"}, {"mask": "a/b.png"}, {"mask": ["x"]},
        {"image": 5}, {"image": ".."},
        {"expected_count": "two"}, {"expected_count": 2.5}, {"expected_count": True}, {"expected_count": -3},
        {"expected_count": 0}, {"expected_count": 10**30}, {"expected_count": nan},
        {"rotation_deg": [0]}, {"rotation_deg": [10, -10]}, {"rotation_deg": "a"}, {"rotation_deg": [nan, 1]},
        {"rotation_deg": 5}, {"rotation_deg": [0, 1, 2]}, {"rotation_deg": [-1e300, 1e300]},
        {"scale": [0, 1]}, {"scale": [1]}, {"scale": [2, 1]}, {"scale": None}, {"scale": [1, inf]},
        {"anchor": [1]}, {"anchor": 5}, {"anchor": [nan, 0]}, {"anchor": ["a", "b"]}, {"anchor": {"t": 1}},
        {"anchor": [1e300, 0]}, {"anchor_xyz": [0, 0, 1e300]},
        {"offset": "x"}, {"offset": nan}, {"offset": [1]}, {"offset": inf}, {"offset": -1e12},
        {"depth": 0}, {"depth": -0.4}, {"depth": nan}, {"depth": "thick"}, {"depth": 1e300}, {"top_depth": -1},
        {"section": 5}, {"section": []}, {"section": [[]]}, {"section": [[[[0, 0], [1, 0]]]]},
        {"section": [[[[0, 0], [1, 0], [1, nan]]]]}, {"section": [[[[0, 0], [1, 0], [1, "a"]]]]},
        {"section": [[[0, 0], [1, 0], [1, 1]]]}, {"section": [[[[0, 0, 0], [1, 0, 0], [1, 1, 0]]]]},
        {"section": [[[[0, 0], [1, 0], [1, 1]]]] * 1001},
    ]


def write_sidecar_case(sidecar: Path, case: object) -> Path:
    """Apply one of :func:`sidecar_cases` to the valid ``sidecar`` (in place)."""
    if isinstance(case, str):
        sidecar.write_text(case)
        return sidecar
    meta = json.loads(sidecar.read_text())
    meta.update(case)
    sidecar.write_text(json.dumps(meta))  # NaN and Infinity are written as JSON's extensions
    return sidecar


# --- outcomes ----------------------------------------------------------------------------


def outcome(read: Callable[[Path], object], path: Path) -> str:
    """'ok', 'clean' (a BridgetwinError of one line naming the file), 'unclear <type>'
    (a BridgetwinError that does not), or the name of another exception's type."""
    try:
        read(path)
    except BridgetwinError as error:
        message = str(error)
        if "\n" in message or path.name not in message:
            return f"unclear {type(error).__name__}"
        return "clean"
    except Exception as error:  # the point of the fuzzing: name what escaped
        return f"{type(error).__name__}"
    return "ok"


def read_and_describe(path: Path) -> None:
    """What `bridgetwin info` does with a cloud file: read it, and summarise it (LAS is
    streamed by the summary, so both paths run)."""
    from bridgetwin.io import cloud_info, read_cloud

    refused = None
    for read in (read_cloud, cloud_info):
        try:
            read(path)
        except BridgetwinError as error:  # still run the other path; others escape at once
            refused = refused or error
    if refused is not None:
        raise refused
