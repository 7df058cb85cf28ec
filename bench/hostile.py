"""Bad inputs through every command: does each end in one clear line, and nothing else?

Run on demand:  .venv/bin/python bench/hostile.py [--work DIR] [--jobs 2] [--only mesh,build]

Small valid inputs are made once in WORK/base (a two-span synthetic bridge at 10 cm, its
segmentation, meshes, IFC model and a finished project run). Then each case (missing,
empty, truncated and byte-flipped files, wrong extensions, folders where files belong,
JSON of the wrong shape, NaN/inf/negative/zero/huge options, absurd sizes, names that
point outside their folder, degenerate clouds) runs ``python -m bridgetwin.cli ...`` as
a subprocess in its own folder WORK/cases/NNN/{inputs,out}, with a timeout and an
address-space cap, and is classified:

- clean: exit 2 (or 3 = partial) and exactly one stderr line starting "bridgetwin:";
- traceback: a "Traceback" on stderr, or exit 1;
- silent empty: exit 0 but the output is missing or empty;
- success: exit 0 with a real output;
- killed / timeout: a signal (memory cap) or the timeout;
- other: any other non-zero exit or a clean exit with several or no error lines.

Beside the class, each case is checked for files written outside its own folder (the
base inputs, the cases' parent folder, a canary folder and /tmp are snapshotted), for an
output that a failed run created or changed ("half-written"), and for temporary files
left behind (``.<stem>.<12 hex><suffix>``, tile folders, lock files).

Prints one table per command and writes bench/results/hostile.json with, for every case
that is not clean or success, its command line and the last stderr lines.
"""

from __future__ import annotations

import argparse
import dataclasses
import hashlib
import json
import math
import os
import re
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from collections import Counter, defaultdict
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

RESULTS = Path(__file__).resolve().parent / "results"
TOKEN = "hostilex"  # every hostile name carries it, so a stray file is easy to find
TEMP_RE = re.compile(r"^\.(.+)\.[0-9a-f]{12}(\..*)?$")
MEMORY_CAP = 6 * 1024**3
CLASSES = ("clean", "success", "traceback", "silent_empty", "killed", "timeout", "other")


# --- cases -----------------------------------------------------------------------------


@dataclass
class Case:
    """One command line. ``args`` may hold ``{C}`` (the case folder), ``{B}`` (base) and
    ``{K}`` (the canary folder). ``setup(case_dir)`` makes the inputs; ``output`` is the
    path (with the same placeholders) whose emptiness ``check`` judges after exit 0."""

    command: str
    name: str
    args: list[str]
    setup: Callable[[Path], None] | None = None
    output: str | None = None
    check: str = "stdout"
    stdin: str = ""
    expect: str = "error"  # error | ok | any: what a correct program does
    about: str | None = None  # a word the error line should name (options of project.toml)
    explicit_outside: bool = False  # the user asked for a path outside on the command line: a write there is right
    timeout: float = 120.0


@dataclass
class Outcome:
    case: Case
    argv: list[str]
    code: int | None
    seconds: float
    result: str
    stderr_tail: list[str]
    outside: list[str] = field(default_factory=list)
    half_written: list[str] = field(default_factory=list)
    leftovers: list[str] = field(default_factory=list)
    note: str = ""


# --- base inputs -----------------------------------------------------------------------


def cli(args: list[str], cwd: Path, check: bool = True, timeout: float = 600) -> subprocess.CompletedProcess:
    run = subprocess.run([sys.executable, "-m", "bridgetwin.cli", *map(str, args)], cwd=cwd,
                         capture_output=True, text=True, timeout=timeout, env=child_env())
    if check and run.returncode != 0:
        raise SystemExit(f"base input failed: bridgetwin {' '.join(map(str, args))}\n{run.stderr[-3000:]}")
    return run


def child_env() -> dict:
    env = dict(os.environ)
    for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMEXPR_NUM_THREADS"):
        env[var] = "1"
    env["COLUMNS"] = "200"
    return env


def make_base(base: Path) -> None:
    """The valid inputs every case starts from (kept between runs of the same WORK)."""
    from bridgetwin.core.types import PointCloud
    from bridgetwin.io import read_cloud, write_cloud
    from bridgetwin.pipeline import write_project_file

    done = base / "done"
    if done.exists():
        return
    base.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    cli(["synth", "demo", "--set", "spans=2", "--set", "span_length=20", "--spacing", "0.1", "-o", "synth"], base)
    scan = read_cloud(base / "synth/scan.laz")
    rng = np.random.default_rng(12)

    def subset(cloud: PointCloud, keep: np.ndarray, xyz: np.ndarray | None = None, label=None) -> PointCloud:
        return PointCloud(
            cloud.xyz[keep] if xyz is None else xyz,
            label=None if cloud.label is None else (cloud.label[keep] if label is None else label),
            instance=None if cloud.instance is None else cloud.instance[keep],
            classes=dict(cloud.classes), origin=cloud.origin, crs=cloud.crs,
        )

    small = subset(scan, np.arange(0, len(scan.xyz), 10))
    write_cloud(small, base / "small.laz")
    for ext in ("las", "ply", "xyz", "e57", "pts"):
        write_cloud(small, base / f"small.{ext}")
    three = subset(scan, np.arange(3))
    write_cloud(three, base / "three.laz")
    write_cloud(three, base / "three.xyz")
    same = np.repeat(scan.xyz[:1], 2000, axis=0)
    write_cloud(subset(scan, np.zeros(2000, int), xyz=same), base / "identical.laz")
    far = small.xyz - small.xyz.mean(axis=0) + 1e12
    (base / "far.xyz").write_text("\n".join(f"{x:.3f} {y:.3f} {z:.3f}" for x, y, z in far[:5000]) + "\n")
    write_cloud(PointCloud(far[:5000]), base / "far.laz")
    ground = next(k for k, v in scan.classes.items() if v == "ground")
    write_cloud(subset(scan, np.arange(0, len(scan.xyz), 10), label=np.full(len(small.xyz), ground, np.uint8)),
                base / "all_ground.laz")
    write_cloud(subset(scan, np.arange(0, len(scan.xyz), 10), label=np.zeros(len(small.xyz), np.uint8)),
                base / "unlabeled.laz")
    noise = rng.uniform(-50, 50, (3000, 3)) + scan.origin
    write_cloud(PointCloud(noise), base / "noise.laz")

    cli(["segment", "synth/scan.laz", "--templates", "synth/templates", "-o", "seg"], base)
    labeled = read_cloud(base / "seg/labeled.laz")
    write_cloud(subset(labeled, np.arange(0, len(labeled.xyz), 3)), base / "labeled_small.laz")
    cli(["mesh", "labeled_small.laz", "-o", "meshes", "--axis", "seg/axis.csv", "--templates", "synth/templates",
         "--method", "partition"], base, check=False)
    if not (base / "meshes/meshes.json").exists():
        raise SystemExit("base input failed: no meshes")
    cli(["build", "labeled_small.laz", "meshes", "-o", "bridge.ifc", "--epsg", "2056"], base)

    project = base / "project"
    project.mkdir(exist_ok=True)
    shutil.copytree(base / "synth", project / "synth", dirs_exist_ok=True)
    shutil.copy(base / "small.laz", project / "small.laz")
    shutil.copy(base / "three.laz", project / "three.laz")
    write_project_file(project / "project.toml", project_table("small.laz"))
    cli(["run", "project/project.toml"], base)
    (project / "project.toml").unlink()
    done.write_text(f"{time.perf_counter() - start:.1f} s\n")


def project_table(cloud: str, **sections) -> dict:
    table = {
        "project": {"name": "small bridge", "cloud": cloud, "templates": "synth/templates", "epsg": 2056,
                    "output": "out", "axis": "synth/truth/axis.csv"},
        "prepare": {"spacing": 0.1},
        "mesh": {"method": "partition"},
        "report": {"express_rules": False},
    }
    for name, values in sections.items():
        table.setdefault(name, {}).update(values)
    return table


# --- file mutations --------------------------------------------------------------------


def copy_in(base: Path, rel: str, case: Path, to: str | None = None) -> Path:
    src, dst = base / rel, case / "inputs" / (to or Path(rel).name)
    dst.parent.mkdir(parents=True, exist_ok=True)
    if src.is_dir():
        shutil.copytree(src, dst)
    else:
        shutil.copy(src, dst)
    return dst


def flip(data: bytes, seed: int, count: int = 16, start: int = 0) -> bytes:
    rng = np.random.default_rng(seed)
    buf = bytearray(data)
    for i in rng.integers(min(start, len(buf) - 1), len(buf), count):
        buf[i] = int(rng.integers(0, 256))
    return bytes(buf)


def variant(kind: str, src: Path, dst: Path, seed: int = 0) -> None:
    """Write a broken ``dst`` from the valid file ``src``."""
    dst.parent.mkdir(parents=True, exist_ok=True)
    data = src.read_bytes() if src.is_file() else b""
    if kind == "missing":
        return
    if kind == "empty":
        dst.write_bytes(b"")
    elif kind == "truncated_head":
        dst.write_bytes(data[: min(100, len(data) // 2)])
    elif kind == "truncated_half":
        dst.write_bytes(data[: len(data) // 2])
    elif kind == "truncated_tail":
        dst.write_bytes(data[:-7])
    elif kind.startswith("flip"):
        dst.write_bytes(flip(data, seed, count=int(kind[4:] or 16)))
    elif kind == "header_flip":
        dst.write_bytes(flip(data, seed, count=4, start=0)[:] if len(data) < 400 else flip(data[:400], seed, 6) + data[400:])
    elif kind == "directory":
        dst.mkdir()
        (dst / "x").write_text("x")
    elif kind == "text":
        dst.write_text("this is not a point cloud\n")
    elif kind == "binary_noise":
        dst.write_bytes(np.random.default_rng(seed).bytes(5000))
    else:
        raise ValueError(kind)


FILE_KINDS = ("missing", "empty", "truncated_head", "truncated_half", "truncated_tail", "flip16", "flip200",
              "header_flip", "directory", "text")


def json_shapes() -> dict[str, str]:
    """Valid JSON of shapes no reader expects."""
    return {"list": "[1, 2]", "number": "5", "empty_object": "{}", "not_json": "{'a': 1",
            "deep": "[" * 5000 + "]" * 5000}


def rewrite_json(path: Path, change: Callable[[object], object]) -> None:
    path.write_text(json.dumps(change(json.loads(path.read_text())), allow_nan=True))


def set_vlr(path: Path, payload: bytes) -> None:
    """Replace the bridgetwin JSON VLR of a LAS/LAZ file by ``payload``."""
    import laspy

    las = laspy.read(path)
    for vlr in las.header.vlrs:
        if vlr.user_id == "bridgetwin" and vlr.record_id == 1:
            vlr.record_data = payload
    las.write(path)


def vlr_payload(path: Path) -> dict:
    import laspy

    with laspy.open(path) as reader:
        for vlr in reader.header.vlrs:
            if vlr.user_id == "bridgetwin" and vlr.record_id == 1:
                return json.loads(bytes(vlr.record_data).decode())
    raise SystemExit(f"{path}: no bridgetwin VLR")


def vlr_variants(payload: dict, canary: Path) -> dict[str, bytes]:
    def with_(**kw) -> bytes:
        return json.dumps({**payload, **kw}).encode()

    bad_classes = {k: v for k, v in payload["classes"].items()}
    some = next(k for k, v in bad_classes.items() if v not in ("unlabeled", "ground"))
    return {
        "vlr_list": b"[1, 2]",
        "vlr_not_json": b"{not json",
        "vlr_not_utf8": b"\xff\xfe\x00",
        "vlr_classes_list": with_(classes=["a", "b"]),
        "vlr_classes_int_names": with_(classes={"1": 5}),
        "vlr_class_key_text": with_(classes={"one": "pier"}),
        "vlr_class_key_300": with_(classes={"300": "pier"}),
        "vlr_origin_two": with_(origin=[1.0, 2.0]),
        "vlr_origin_text": with_(origin="here"),
        "vlr_origin_nan": json.dumps({**payload, "origin": [float("nan"), 0, 0]}).encode(),
        "vlr_crs_number": with_(crs=5),
        "vlr_crs_junk": with_(crs="EPSG:-1"),
        "vlr_attributes_dict": with_(attributes={"a": 1}),
        "vlr_attributes_unknown": with_(attributes=["nonsense"]),
        "vlr_class_dotdot": with_(classes={**bad_classes, some: f"../../../../{TOKEN}"}),
        "vlr_class_abs": with_(classes={**bad_classes, some: f"{canary}/{TOKEN}_abs"}),
        "vlr_class_slash": with_(classes={**bad_classes, some: f"sub/{TOKEN}"}),
        "vlr_class_empty": with_(classes={**bad_classes, some: ""}),
        "vlr_class_long": with_(classes={**bad_classes, some: "a" * 5000}),
        "vlr_class_nul": with_(classes={**bad_classes, some: "pi\u0000er"}),
    }


# --- case lists per command ------------------------------------------------------------


def cloud_file_cases(base: Path, command: str, make_args: Callable[[str], list[str]], src_rel: str,
                     output: str | None, check: str, kinds=FILE_KINDS, seed0: int = 0) -> list[Case]:
    """One case per broken variant of the cloud file ``src_rel``."""
    cases = []
    ext = Path(src_rel).suffix
    for i, kind in enumerate(kinds):
        target = f"inputs/cloud{ext}"

        def setup(c: Path, kind=kind, i=i, target=target):
            variant(kind, base / src_rel, c / target, seed=seed0 + i)

        cases.append(Case(command, f"{Path(src_rel).name}:{kind}", make_args("{C}/" + target), setup, output, check,
                          expect="any" if kind.startswith("flip") or kind == "header_flip" else "error"))
    return cases


def info_cases(base: Path, canary: Path) -> list[Case]:
    cases: list[Case] = []
    args = lambda p: ["info", p, "--json"]  # noqa: E731
    for i, name in enumerate(("small.laz", "small.las", "small.ply", "small.xyz", "small.e57", "small.pts")):
        kinds = FILE_KINDS if name.endswith("laz") else ("empty", "truncated_half", "flip16")
        cases += cloud_file_cases(base, "info", args, name, None, "info", kinds=kinds, seed0=100 * i)
    for ext in ("laz", "ply", "e57"):  # right content, wrong extension
        cases.append(Case("info", f"laz_named_.{ext}", args("{C}/inputs/c." + ext),
                          lambda c, ext=ext: copy_in(base, "small.las", c, f"c.{ext}") and None, check="info"))
    cases.append(Case("info", "unknown_extension", args("{C}/inputs/c.foo"),
                      lambda c: copy_in(base, "small.laz", c, "c.foo") and None, check="info"))
    for seed in range(8):  # seeded random byte flips of a LAS file, header included
        cases.append(Case("info", f"fuzz_las_{seed}", args("{C}/inputs/c.las"),
                          lambda c, s=seed: (c / "inputs").mkdir(parents=True, exist_ok=True) or (c / "inputs/c.las").write_bytes(
                              flip((base / "small.las").read_bytes()[:20000], 1000 + s, count=1 + s % 12)),
                          check="info", expect="any"))
    payload = vlr_payload(base / "labeled_small.laz")
    for name, data in vlr_variants(payload, canary).items():
        cases.append(Case("info", name, args("{C}/inputs/c.laz"),
                          lambda c, d=data: set_vlr(copy_in(base, "labeled_small.laz", c, "c.laz"), d),
                          check="info", expect="any"))
    for name in ("three.laz", "identical.laz", "far.xyz", "noise.laz"):
        cases.append(Case("info", f"degenerate:{name}", args(f"{{B}}/{name}"), check="info", expect="ok"))
    xyz_text = {"nan_coords": "1 2 3\nnan 2 3\n4 5 6\n", "inf_coords": "1 2 3\ninf 2 3\n",
                "one_column": "1\n2\n3\n", "huge_numbers": "1e308 1e308 1e308\n-1e308 0 0\n",
                "words": "a b c\nd e f\n", "mixed_columns": "1 2 3\n1 2\n1 2 3 4 5 6 7 8 9 10 11\n",
                "bom_crlf": "\ufeff1 2 3\r\n4 5 6\r\n"}
    for name, text in xyz_text.items():
        cases.append(Case("info", f"xyz:{name}", args("{C}/inputs/c.xyz"),
                          lambda c, t=text: (c / "inputs").mkdir(parents=True, exist_ok=True) or (c / "inputs/c.xyz").write_text(t),
                          check="info", expect="any"))
    ply_comments = {"ply_classes_list": "comment bridgetwin_classes [1,2]",
                    "ply_classes_dotdot": 'comment bridgetwin_classes {"1": "../../' + TOKEN + '"}',
                    "ply_meta_shape": 'comment bridgetwin_meta {"origin": [1], "crs": 5}',
                    "ply_meta_not_json": "comment bridgetwin_meta {oops"}
    for name, line in ply_comments.items():
        def setup(c: Path, line=line):
            data = (base / "small.ply").read_bytes()
            head, rest = data.split(b"\n", 1)
            (c / "inputs").mkdir(parents=True, exist_ok=True)
            (c / "inputs/c.ply").write_bytes(head + b"\n" + line.encode() + b"\n" + rest)
        cases.append(Case("info", name, args("{C}/inputs/c.ply"), setup, check="info", expect="any"))
    return cases


def prepare_cases(base: Path, canary: Path) -> list[Case]:
    cases: list[Case] = []
    out = "{C}/out/prepared.laz"
    args = lambda p, *extra: ["prepare", p, "-o", out, *extra]  # noqa: E731
    cases += cloud_file_cases(base, "prepare", lambda p: args(p), "small.laz", out, "cloud")
    cases += cloud_file_cases(base, "prepare", lambda p: args(p), "small.xyz", out, "cloud",
                              kinds=("truncated_half",))
    cases += cloud_file_cases(base, "prepare", lambda p: args(p), "small.ply", out, "cloud", kinds=("truncated_half",))
    cases += cloud_file_cases(base, "prepare", lambda p: args(p), "small.e57", out, "cloud", kinds=("truncated_half",))
    cloud = "{B}/small.laz"
    numeric = {
        "--spacing": ["nan", "inf", "-1", "0", "1e-6", "1e-4", "1e300"],
        "--sor-k": ["-1", "0", "1000000000"],
        "--sor-std": ["nan", "-1"],
        "--radius": ["nan", "-1", "1e300"],
        "--min-neighbours": ["-1", "1000000000"],
        "--chunk-size": ["0", "1"],
        "--tile-points": ["0", "1"],
    }
    for option, values in numeric.items():
        for value in values:
            cases.append(Case("prepare", f"{option}={value}", args(cloud, option, value), None, out, "cloud",
                              expect="any"))
    for value in ("0", "1", "-1"):
        cases.append(Case("prepare", f"stream --tile-points {value}",
                          args(cloud, "--stream", "--tile-points", value, "--chunk-size", "1000"), None, out, "cloud",
                          expect="any"))
    for value in ("nan,0,0,1,1,1", "1,1,1,0,0,0", "1,2,3,4,5", "a,b,c,d,e,f", "0,0,0,1,1,1", "-inf,-inf,-inf,inf,inf,inf"):
        cases.append(Case("prepare", f"--crop-box={value}", args(cloud, "--crop-box", value), None, out, "cloud",
                          expect="any"))
    polygons = {"missing": None, "empty": "", "garbage": "not,a\npolygon\n", "two_points": "0,0\n1,1\n",
                "nan": "nan,0\n1,0\n1,1\n", "far_away": "0,0\n1,0\n1,1\n0,1\n", "geojson_bad": '{"type": "Feature"}',
                "geojson_list": "[1,2,3]"}
    for name, text in polygons.items():
        def setup(c: Path, text=text, name=name):
            (c / "inputs").mkdir(parents=True, exist_ok=True)
            if text is not None:
                (c / ("inputs/poly.geojson" if "geojson" in name else "inputs/poly.csv")).write_text(text)
        poly = "{C}/inputs/poly.geojson" if "geojson" in name else "{C}/inputs/poly.csv"
        cases.append(Case("prepare", f"--crop-polygon:{name}", args(cloud, "--crop-polygon", poly), setup, out, "cloud"))
    for name in ("three.laz", "identical.laz", "far.xyz", "far.laz", "noise.laz"):
        cases.append(Case("prepare", f"degenerate:{name}", args(f"{{B}}/{name}"), None, out, "cloud", expect="any"))
    outputs = {"into_missing_folder": "{C}/out/deep/er/prepared.laz", "onto_folder": "{C}/out",
               "png_extension": "{C}/out/prepared.png", "no_extension": "{C}/out/prepared",
               "onto_input": "{C}/inputs/small.laz", f"dotdot_{TOKEN}": f"{{C}}/out/../../{TOKEN}.laz"}
    for name, target in outputs.items():
        def setup(c: Path):
            (c / "out").mkdir(parents=True, exist_ok=True)
            copy_in(base, "small.laz", c)
        src = "{C}/inputs/small.laz"
        cases.append(Case("prepare", f"-o {name}", ["prepare", src, "-o", target], setup, target, "cloud",
                          expect="any", explicit_outside=TOKEN in name))
    return cases


def template_variants(base: Path, canary: Path) -> dict[str, Callable[[Path], None]]:
    """Ways to break a copy of the templates folder at ``folder``."""
    import cv2

    def sidecar(change: Callable[[dict], object], name: str = "box_girder"):
        return lambda folder: rewrite_json(folder / f"{name}.json", lambda d: change(dict(d)))

    def replace(text: str, name: str = "box_girder"):
        return lambda folder: (folder / f"{name}.json").write_text(text)

    def big(folder: Path):
        cv2.imwrite(str(folder / "box_girder.png"), np.zeros((10000, 10000), np.uint8))
        cv2.imwrite(str(folder / "box_girder.mask.png"), np.zeros((10000, 10000), np.uint8))

    out: dict[str, Callable[[Path], None]] = {
        f"sidecar:{k}": replace(v) for k, v in json_shapes().items()
    }
    out |= {
        "sidecar:class_number": sidecar(lambda d: {**d, "class": 5}),
        "sidecar:class_dotdot": sidecar(lambda d: {**d, "class": f"../../../../{TOKEN}"}),
        "sidecar:class_abs": sidecar(lambda d: {**d, "class": f"{canary}/{TOKEN}_abs"}),
        "sidecar:class_unknown": sidecar(lambda d: {**d, "class": "spaceship"}),
        "sidecar:mask_number": sidecar(lambda d: {**d, "mask": 5}),
        "sidecar:mask_dotdot": sidecar(lambda d: {**d, "mask": "../../synth/templates/pier.mask.png"}),
        "sidecar:mask_abs": sidecar(lambda d: {**d, "mask": "/etc/passwd"}),
        "sidecar:mask_missing": sidecar(lambda d: {**d, "mask": "nothing.png"}),
        "sidecar:expected_count_text": sidecar(lambda d: {**d, "expected_count": "two"}),
        "sidecar:expected_count_negative": sidecar(lambda d: {**d, "expected_count": -3}),
        "sidecar:expected_count_huge": sidecar(lambda d: {**d, "expected_count": 10**9}),
        "sidecar:pixel_size_nan": sidecar(lambda d: {**d, "pixel_size": float("nan")}),
        "sidecar:pixel_size_zero": sidecar(lambda d: {**d, "pixel_size": 0}),
        "sidecar:pixel_size_negative": sidecar(lambda d: {**d, "pixel_size": -0.1}),
        "sidecar:pixel_size_tiny": sidecar(lambda d: {**d, "pixel_size": 1e-6}),
        "sidecar:pixel_size_text": sidecar(lambda d: {**d, "pixel_size": "big"}),
        "sidecar:view_bogus": sidecar(lambda d: {**d, "view": "sideways"}),
        "sidecar:rotation_one": sidecar(lambda d: {**d, "rotation_deg": [5]}),
        "sidecar:rotation_nan": sidecar(lambda d: {**d, "rotation_deg": [float("nan"), 1]}),
        "sidecar:rotation_huge": sidecar(lambda d: {**d, "rotation_deg": [-1e9, 1e9]}),
        "sidecar:scale_zero": sidecar(lambda d: {**d, "scale": [0, 0]}),
        "sidecar:scale_huge": sidecar(lambda d: {**d, "scale": [1, 1e6]}),
        "sidecar:anchor_one": sidecar(lambda d: {**d, "anchor": [1.0]}),
        "sidecar:anchor_text": sidecar(lambda d: {**d, "anchor": "left"}),
        "sidecar:offset_text": sidecar(lambda d: {**d, "offset": "far"}, "bearing_elevation"),
        "sidecar:offset_inf": sidecar(lambda d: {**d, "offset": 1e308 * 10}, "bearing_elevation"),
        "sidecar:missing_keys": replace('{"class": "pier"}'),
        "png:missing": lambda f: (f / "box_girder.png").unlink(),
        "png:empty": lambda f: (f / "box_girder.png").write_bytes(b""),
        "png:corrupt": lambda f: (f / "box_girder.png").write_bytes(flip((f / "box_girder.png").read_bytes(), 3, 30, 8)),
        "png:truncated": lambda f: (f / "box_girder.png").write_bytes((f / "box_girder.png").read_bytes()[:40]),
        "png:mask_other_size": lambda f: cv2.imwrite(str(f / "box_girder.mask.png"), np.full((7, 9), 255, np.uint8)),
        "png:mask_empty_image": lambda f: cv2.imwrite(str(f / "box_girder.mask.png"),
                                                      np.zeros(cv2.imread(str(f / "box_girder.png")).shape[:2], np.uint8)),
        "png:mask_missing": lambda f: (f / "box_girder.mask.png").unlink(),
        "png:10000x10000": big,
        "png:is_folder": lambda f: ((f / "box_girder.png").unlink(), (f / "box_girder.png").mkdir()),
        "folder:empty": lambda f: [p.unlink() for p in f.iterdir()],
        "folder:only_pngs": lambda f: [p.unlink() for p in f.glob("*.json")],
        "folder:sidecar_is_folder": lambda f: ((f / "pier.json").unlink(), (f / "pier.json").mkdir()),
    }
    return out


def segment_cases(base: Path, canary: Path) -> list[Case]:
    cases: list[Case] = []
    out = "{C}/out/seg"
    tpl = "{B}/synth/templates"
    cloud = "{B}/synth/scan.laz"
    args = lambda c, *extra, t=tpl: ["segment", c, "--templates", t, "-o", out, *extra]  # noqa: E731
    cases += cloud_file_cases(base, "segment", lambda p: args(p), "small.laz", out, "labeled",
                              kinds=("missing", "empty", "truncated_half", "flip16", "directory", "text"))
    for name, change in template_variants(base, canary).items():
        def setup(c: Path, change=change):
            change(copy_in(base, "synth/templates", c))
        cases.append(Case("segment", name, args(cloud, t="{C}/inputs/templates"), setup, out, "labeled", expect="any"))
    cases.append(Case("segment", "templates:missing", args(cloud, t="{C}/inputs/none"), None, out, "labeled"))
    cases.append(Case("segment", "templates:is_file", args(cloud, t="{B}/small.laz"), None, out, "labeled"))
    numeric = {"--pixel-size": ["nan", "-1", "0", "1e-4", "1e6"],
               "--thickness": ["nan", "-1", "1e-6", "1e6"],
               "--t1": ["nan", "-1", "2"], "--t2": ["nan", "-1", "0.9"]}
    for option, values in numeric.items():
        for value in values:
            cases.append(Case("segment", f"{option}={value}", args(cloud, option, value), None, out, "labeled",
                              expect="any"))
    cases.append(Case("segment", "--uncertain=maybe", args(cloud, "--uncertain", "maybe"), None, out, "labeled"))
    cases += axis_cases(base, "segment", lambda a: args(cloud, "--axis", a), out, "labeled")
    for name in ("three.laz", "identical.laz", "far.laz", "noise.laz", "all_ground.laz"):
        cases.append(Case("segment", f"degenerate:{name}", args(f"{{B}}/{name}"), None, out, "labeled", expect="any"))
    cases.append(Case("segment", "-o onto_file", ["segment", cloud, "--templates", tpl, "-o", "{C}/out/file"],
                      lambda c: (c / "out").mkdir(parents=True, exist_ok=True) or (c / "out/file").write_text("keep"),
                      "{C}/out/file", "labeled"))
    return cases


def axis_cases(base: Path, command: str, make_args: Callable[[str], list[str]], output: str, check: str) -> list[Case]:
    texts = {"csv_empty": "", "csv_one_row": "0,0,0\n", "csv_words": "a,b,c\nd,e,f\n", "csv_nan": "0,0,0\nnan,1,0\n2,2,0\n",
             "csv_identical": "5,5,5\n5,5,5\n5,5,5\n", "csv_two_columns": "0,0\n1,1\n2,2\n",
             "csv_far": "1e12,1e12,0\n1.00000001e12,1e12,0\n"}
    cases = []
    for name, text in texts.items():
        cases.append(Case(command, f"axis:{name}", make_args("{C}/inputs/axis.csv"),
                          lambda c, t=text: (c / "inputs").mkdir(parents=True, exist_ok=True) or (c / "inputs/axis.csv").write_text(t),
                          output, check, expect="any"))
    cases.append(Case(command, "axis:missing", make_args("{C}/inputs/axis.csv"), None, output, check))
    cases.append(Case(command, "axis:ifc_without_alignment", make_args("{B}/bridge.ifc"), None, output, check,
                      expect="any"))
    cases.append(Case(command, "axis:unknown_extension", make_args("{C}/inputs/axis.dxf"),
                      lambda c: copy_in(base, "synth/truth/axis.csv", c, "axis.dxf") and None, output, check))
    return cases


def ifc_axis_cases(base: Path, command: str, make_args, output: str, check: str, count: int) -> list[Case]:
    """Seeded byte flips of an IFC file holding an IfcAlignment (the finished run's model)."""
    src = base / "project/out/bridge.ifc"
    cases = []
    for seed in range(count):
        def setup(c: Path, seed=seed):
            (c / "inputs").mkdir(parents=True, exist_ok=True)
            text = src.read_bytes()
            (c / "inputs/axis.ifc").write_bytes(flip(text, 500 + seed, count=2 + seed % 8, start=len(text) // 10))
        cases.append(Case(command, f"axis:ifc_flip_{seed}", make_args("{C}/inputs/axis.ifc"), setup, output, check,
                          expect="any"))
    cases.append(Case(command, "axis:ifc_truncated", make_args("{C}/inputs/axis.ifc"),
                      lambda c: (c / "inputs").mkdir(parents=True, exist_ok=True) or (c / "inputs/axis.ifc").write_bytes(
                          src.read_bytes()[: src.stat().st_size // 2]), output, check))
    return cases


def review_cases(base: Path, canary: Path) -> list[Case]:
    cases: list[Case] = []

    def seg(change: Callable[[Path], None] | None):
        def setup(c: Path):
            folder = copy_in(base, "seg", c)
            if change:
                change(folder)
        return setup

    def items(change):
        return lambda f: rewrite_json(f / "review.json", change)

    variants: dict[str, Callable[[Path], None] | None] = {f"review.json:{k}": (lambda f, v=v: (f / "review.json").write_text(v))
                                                          for k, v in json_shapes().items()}
    variants |= {
        "review.json:missing": lambda f: (f / "review.json").unlink(),
        "review.json:empty": lambda f: (f / "review.json").write_text(""),
        "review.json:is_folder": lambda f: ((f / "review.json").unlink(), (f / "review.json").mkdir()),
        "review.json:items_number": items(lambda d: {**d, "items": 5}),
        "review.json:item_list": items(lambda d: {**d, "items": [[1, 2]]}),
        "review.json:item_missing_keys": items(lambda d: {**d, "items": [{"key": "x"}]}),
        "review.json:decision_bogus": items(lambda d: {**d, "items": [{**d["items"][0], "decision": "maybe"}] + d["items"][1:]}),
        "review.json:score_text": items(lambda d: {**d, "items": [{**d["items"][0], "score": "high"}] + d["items"][1:]}),
        "review.json:thumbnail_outside": items(lambda d: {**d, "items": [{**d["items"][0], "thumbnail": f"../../../../{TOKEN}.png"}]}),
        "review.json:section_huge": items(lambda d: {**d, "items": [{**d["items"][0], "section": 10**12}]}),
        "matching.json:broken": lambda f: (f / "matching.json").write_text("[1"),
        "matching.json:list": lambda f: (f / "matching.json").write_text("[]"),
        "matching.json:missing": lambda f: (f / "matching.json").unlink(),
        "labeled:missing": lambda f: (f / "labeled.laz").unlink(),
        "labeled:truncated": lambda f: (f / "labeled.laz").write_bytes((f / "labeled.laz").read_bytes()[:5000]),
        "index.json:broken": lambda f: (f / "sections/index.json").write_text("{"),
        "valid_quit": None,
    }
    for name, change in variants.items():
        cases.append(Case("review", name, ["review", "{C}/inputs/seg"], seg(change), "{C}/inputs/seg/review.json",
                          "exists", stdin="q\n", expect="ok" if change is None else "any"))
    cases.append(Case("review", "valid_accept_all", ["review", "{C}/inputs/seg"], seg(None), "{C}/inputs/seg/labeled.laz",
                      "labeled", stdin="a\n" * 400, expect="ok", timeout=180))
    cases.append(Case("review", "valid_eof", ["review", "{C}/inputs/seg"], seg(None), "{C}/inputs/seg/review.json",
                      "exists", stdin="", expect="any"))
    cases.append(Case("review", "folder_missing", ["review", "{C}/inputs/none"], None, None, "exists"))
    cases.append(Case("review", "folder_is_file", ["review", "{B}/small.laz"], None, None, "exists"))
    return cases


def cut_cases(base: Path, canary: Path) -> list[Case]:
    cases: list[Case] = []
    image = "{C}/inputs/sections/cross_0012.png"
    out = "{C}/out/templates"

    def setup_sections(change: Callable[[Path], None] | None = None):
        def setup(c: Path):
            folder = c / "inputs/sections"
            folder.mkdir(parents=True, exist_ok=True)
            for name in ("cross_0012.png", "cross_0012_mapping.png", "index.json"):
                shutil.copy(base / "seg/sections" / name, folder / name)
            (c / "out").mkdir(exist_ok=True)
            if change:
                change(folder)
        return setup

    def cut(*extra, rect="60,20,80,40", cls="pier", img=image):
        return ["template", "cut", img, "--rect", rect, "--class", cls, "-o", out, *extra]

    cases.append(Case("template", "cut:valid", cut(), setup_sections(), out, "templates", expect="ok"))
    for rect in ("nan,0,10,10", "-5,-5,10,10", "0,0,0,0", "0,0,100000,100000", "100000,100000,5,5", "0,0,-10,-10"):
        cases.append(Case("template", f"cut:--rect={rect}", cut(rect=rect), setup_sections(), out, "templates",
                          expect="any"))
    for cls in (f"../../../../{TOKEN}", f"{canary}/{TOKEN}_abs", "", "a" * 300, "pi/er"):
        cases.append(Case("template", f"cut:--class={cls[:40]}", cut(cls=cls), setup_sections(), out, "templates"))
    for name in (f"../../../../{TOKEN}", f"{canary}/{TOKEN}_abs", "..", "x/y"):
        cases.append(Case("template", f"cut:--name={name[:40]}", cut("--name", name), setup_sections(), out, "templates"))
    for value in ("nan", "0", "-1", "1e-300"):
        cases.append(Case("template", f"cut:--pixel-size={value}", cut("--pixel-size", value), setup_sections(), out,
                          "templates", expect="any"))
    for value in ("-1", "0", "1000000000"):
        cases.append(Case("template", f"cut:--expected-count={value}", cut("--expected-count", value), setup_sections(),
                          out, "templates", expect="any"))
    for colour in ("300,0,0", "-1,0,0", "0,0,1"):
        cases.append(Case("template", f"cut:--colour={colour}",
                          cut("--colour", colour, img="{C}/inputs/sections/cross_0012_mapping.png"), setup_sections(),
                          out, "templates", expect="any"))
    cases.append(Case("template", "cut:--mask missing", cut("--mask", "{C}/inputs/none.png"), setup_sections(), out,
                      "templates"))
    cases.append(Case("template", "cut:--mask other size", cut("--mask", "{B}/synth/templates/pier.png"),
                      setup_sections(), out, "templates", expect="any"))
    for kind in ("missing", "empty", "truncated_half", "flip16", "directory", "text"):
        cases.append(Case("template", f"cut:image:{kind}", cut(),
                          setup_sections(lambda f, k=kind: (f / "cross_0012.png").unlink() or variant(
                              k, base / "seg/sections/cross_0012.png", f / "cross_0012.png", 7)), out, "templates",
                          expect="any" if kind == "flip16" else "error"))
    index_changes = {f"index.json:{k}": (lambda f, v=v: (f / "index.json").write_text(v)) for k, v in json_shapes().items()}

    def entry(change):
        def apply(f: Path):
            rewrite_json(f / "index.json", lambda d: [change(dict(e)) if e["file"] == "cross_0012.png" else e for e in d])
        return apply

    index_changes |= {
        "index.json:pixel_size_nan": entry(lambda e: {**e, "pixel_size": float("nan")}),
        "index.json:pixel_size_zero": entry(lambda e: {**e, "pixel_size": 0}),
        "index.json:pixel_size_text": entry(lambda e: {**e, "pixel_size": "small"}),
        "index.json:t0_text": entry(lambda e: {**e, "t0": "left"}),
        "index.json:station_list": entry(lambda e: {**e, "station": [1, 2]}),
        "index.json:view_bogus": entry(lambda e: {**e, "view": "sideways"}),
        "index.json:missing_keys": entry(lambda e: {"file": e["file"]}),
        "index.json:entry_string": lambda f: (f / "index.json").write_text('["cross_0012.png"]'),
    }
    for name, change in index_changes.items():
        cases.append(Case("template", f"cut:{name}", cut(), setup_sections(change), out, "templates", expect="any"))
    cases.append(Case("template", "cut:-o is_file", ["template", "cut", image, "--rect", "60,20,80,40", "--class", "pier",
                                                     "-o", "{C}/out/file"],
                      lambda c: setup_sections()(c) or (c / "out/file").write_text("keep"), "{C}/out/file", "templates"))
    return cases


def derive_cases(base: Path, canary: Path) -> list[Case]:
    cases: list[Case] = []
    out = "{C}/out/templates"
    labeled = "{B}/labeled_small.laz"
    axis = "{B}/seg/axis.csv"

    def derive(cloud=labeled, *extra, station="0", ax=axis):
        return ["template", "derive", cloud, "--station", station, "-o", out, "--axis", ax, *extra]

    cases.append(Case("template", "derive:valid", derive(), None, out, "templates", expect="ok"))
    cases += cloud_file_cases(base, "template", lambda p: derive(p), "labeled_small.laz", out, "templates",
                              kinds=("missing", "empty", "truncated_half", "flip16", "directory"))
    payload = vlr_payload(base / "labeled_small.laz")
    for name, data in vlr_variants(payload, canary).items():
        if not name.startswith(("vlr_class", "vlr_list", "vlr_origin_two", "vlr_classes_list")):
            continue
        cases.append(Case("template", f"derive:{name}", derive("{C}/inputs/c.laz"),
                          lambda c, d=data: set_vlr(copy_in(base, "labeled_small.laz", c, "c.laz"), d), out, "templates",
                          expect="any"))
    for station in ("nan", "inf", "1e12", "1e308"):
        cases.append(Case("template", f"derive:--station={station}", derive(station=station), None, out, "templates",
                          expect="any"))
    for value in ("nan", "0", "1e-6", "1e6"):
        cases.append(Case("template", f"derive:--thickness={value}", derive(labeled, "--thickness", value), None, out,
                          "templates", expect="any"))
    cases += axis_cases(base, "template", lambda a: derive(ax=a), out, "templates")
    cases += ifc_axis_cases(base, "template", lambda a: derive(ax=a), out, "templates", 6)
    for name in ("three.laz", "identical.laz", "all_ground.laz", "unlabeled.laz", "noise.laz"):
        cases.append(Case("template", f"derive:degenerate:{name}", derive(f"{{B}}/{name}"), None, out, "templates",
                          expect="any"))
    return cases


def mesh_cases(base: Path, canary: Path) -> list[Case]:
    cases: list[Case] = []
    out = "{C}/out/meshes"
    labeled = "{B}/labeled_small.laz"
    common = ["--axis", "{B}/seg/axis.csv", "--method", "partition"]

    def mesh(cloud=labeled, *extra, base_args=common):
        return ["mesh", cloud, "-o", out, *base_args, *extra]

    cases += cloud_file_cases(base, "mesh", lambda p: mesh(p), "labeled_small.laz", out, "meshes",
                              kinds=("missing", "empty", "truncated_half", "flip16", "flip200", "directory", "text"))
    payload = vlr_payload(base / "labeled_small.laz")
    for name, data in vlr_variants(payload, canary).items():
        if not name.startswith(("vlr_class", "vlr_list", "vlr_origin", "vlr_crs_number", "vlr_not")):
            continue
        cases.append(Case("mesh", name, mesh("{C}/inputs/c.laz"),
                          lambda c, d=data: set_vlr(copy_in(base, "labeled_small.laz", c, "c.laz"), d), out, "meshes",
                          expect="any", timeout=180))
    for cells in ("nan,1,1", "100000,100,100", "0,0,0", "-1,2,1", "1,2", "a,b,c", "1000000000,1,1"):
        cases.append(Case("mesh", f"--cells={cells}", mesh(labeled, "--cells", cells), None, out, "meshes",
                          expect="any"))
    for overlap in ("nan", "inf", "-1", "0", "1e6"):
        cases.append(Case("mesh", f"--overlap={overlap}", mesh(labeled, "--overlap", overlap), None, out, "meshes",
                          expect="any", timeout=180))
    cases.append(Case("mesh", "--method=bogus", ["mesh", labeled, "-o", out, "--method", "bogus"], None, out, "meshes"))
    cases.append(Case("mesh", "--method=sweep no axis", ["mesh", labeled, "-o", out, "--method", "sweep"], None, out,
                      "meshes", expect="any"))
    cases += axis_cases(base, "mesh", lambda a: ["mesh", labeled, "-o", out, "--method", "sweep", "--axis", a], out,
                        "meshes")
    for name, change in list(template_variants(base, canary).items())[::5]:
        def setup(c: Path, change=change):
            change(copy_in(base, "synth/templates", c))
        cases.append(Case("mesh", f"templates:{name}",
                          mesh(labeled, "--templates", "{C}/inputs/templates", base_args=["--axis", "{B}/seg/axis.csv",
                                                                                           "--method", "sweep"]),
                          setup, out, "meshes", expect="any", timeout=180))
    for name in ("three.laz", "identical.laz", "far.laz", "all_ground.laz", "unlabeled.laz", "noise.laz"):
        cases.append(Case("mesh", f"degenerate:{name}", mesh(f"{{B}}/{name}"), None, out, "meshes", expect="any"))
    cases.append(Case("mesh", "-o onto_file", ["mesh", labeled, "-o", "{C}/out/file", *common],
                      lambda c: (c / "out").mkdir(parents=True, exist_ok=True) or (c / "out/file").write_text("keep"), "{C}/out/file",
                      "meshes"))
    return cases


def meshes_json_variants(base: Path, canary: Path) -> dict[str, Callable[[Path], None]]:
    def records(change):
        return lambda f: rewrite_json(f / "meshes.json", change)

    out: dict[str, Callable[[Path], None]] = {f"meshes.json:{k}": (lambda f, v=v: (f / "meshes.json").write_text(v))
                                              for k, v in json_shapes().items()}
    out |= {
        "meshes.json:missing": lambda f: (f / "meshes.json").unlink(),
        "meshes.json:empty_list": lambda f: (f / "meshes.json").write_text("[]"),
        "meshes.json:list_of_strings": lambda f: (f / "meshes.json").write_text('["pier_1.ply"]'),
        "meshes.json:file_dotdot": records(lambda d: [{**d[0], "file": "../../bridge.ifc"}] + d[1:]),
        "meshes.json:file_abs": records(lambda d: [{**d[0], "file": "/etc/passwd"}] + d[1:]),
        "meshes.json:file_missing": records(lambda d: [{**d[0], "file": "nothing_9.ply"}] + d[1:]),
        "meshes.json:file_number": records(lambda d: [{**d[0], "file": 5}] + d[1:]),
        "meshes.json:instance_text": records(lambda d: [{**d[0], "instance": "one"}] + d[1:]),
        "meshes.json:class_dotdot": records(lambda d: [{**d[0], "class": f"../../../../{TOKEN}"}] + d[1:]),
        "meshes.json:class_unknown": records(lambda d: [{**d[0], "class": "spaceship"}] + d[1:]),
        "meshes.json:status_bogus": records(lambda d: [{**d[0], "status": "maybe"}] + d[1:]),
        "meshes.json:all_failed": records(lambda d: [{**r, "status": "failed", "error": "x"} for r in d]),
        "meshes.json:duplicate": records(lambda d: d + d),
        "meshes.json:params_list": records(lambda d: [{**d[0], "params": [1]}] + d[1:]),
        "ply:empty": lambda f: (f / "box_girder_1.ply").write_bytes(b""),
        "ply:truncated": lambda f: (f / "box_girder_1.ply").write_bytes((f / "box_girder_1.ply").read_bytes()[:300]),
        "ply:flipped": lambda f: (f / "box_girder_1.ply").write_bytes(flip((f / "box_girder_1.ply").read_bytes(), 9, 40)),
        "ply:is_folder": lambda f: ((f / "box_girder_1.ply").unlink(), (f / "box_girder_1.ply").mkdir()),
        "ply:all_missing": lambda f: [p.unlink() for p in f.glob("*.ply")],
        "folder:empty": lambda f: [p.unlink() for p in f.iterdir() if p.is_file()],
    }
    return out


def build_cases(base: Path, canary: Path) -> list[Case]:
    cases: list[Case] = []
    out = "{C}/out/bridge.ifc"
    labeled = "{B}/labeled_small.laz"
    meshes = "{B}/meshes"

    def build(cloud=labeled, folder=meshes, *extra):
        return ["build", cloud, folder, "-o", out, "--epsg", "2056", *extra]

    def setup_out(c: Path):
        (c / "out").mkdir(parents=True, exist_ok=True)

    cases.append(Case("build", "valid", build(), setup_out, out, "ifc", expect="ok"))
    cases += cloud_file_cases(base, "build", lambda p: build(p), "labeled_small.laz", out, "ifc",
                              kinds=("missing", "empty", "truncated_half", "flip16", "directory"))
    for name, change in meshes_json_variants(base, canary).items():
        def setup(c: Path, change=change):
            setup_out(c)
            change(copy_in(base, "meshes", c))
        cases.append(Case("build", name, build(labeled, "{C}/inputs/meshes"), setup, out, "ifc", expect="any"))
    cases.append(Case("build", "meshes:missing", build(labeled, "{C}/inputs/none"), setup_out, out, "ifc"))
    cases.append(Case("build", "meshes:is_file", build(labeled, "{B}/small.laz"), setup_out, out, "ifc"))
    for epsg in ("nan", "-1", "0", "999999", "abc", "1e300", "EPSG:2056:x"):
        cases.append(Case("build", f"--epsg={epsg}", ["build", labeled, meshes, "-o", out, "--epsg", epsg], setup_out,
                          out, "ifc", expect="any"))
    for name in (f"../../../../{TOKEN}", "", "a" * 10000, "tab\tand\nnewline"):  # argv cannot hold NUL
        cases.append(Case("build", f"--name={name[:30]!r}", build(labeled, meshes, "--name", name), setup_out, out, "ifc",
                          expect="any"))
    cases.append(Case("build", "--report=../../x", build(labeled, meshes, "--report", f"../../../../{TOKEN}.html"), setup_out,
                      out, "ifc", expect="any"))
    ontologies = {"missing": None, "empty": "", "garbage": "@prefix nonsense\n<<<", "no_classes": "@prefix x: <http://x/> .\n"}
    for name, text in ontologies.items():
        def setup(c: Path, text=text):
            setup_out(c)
            (c / "inputs").mkdir(exist_ok=True)
            if text is not None:
                (c / "inputs/o.ttl").write_text(text)
        cases.append(Case("build", f"--ontology:{name}", build(labeled, meshes, "--ontology", "{C}/inputs/o.ttl"), setup,
                          out, "ifc", expect="error" if name != "no_classes" else "any"))
    cases.append(Case("build", "--ontology:folder", build(labeled, meshes, "--ontology", "{B}/meshes"), setup_out, out,
                      "ifc"))
    for name, target in {"onto_folder": "{C}/out", "txt_extension": "{C}/out/bridge.txt",
                         "into_missing_folder": "{C}/out/a/b/bridge.ifc", f"dotdot": f"{{C}}/out/../../{TOKEN}.ifc"}.items():
        cases.append(Case("build", f"-o {name}", ["build", labeled, meshes, "-o", target, "--epsg", "2056"], setup_out,
                          target, "ifc", expect="any", explicit_outside=name == "dotdot"))
    for name in ("three.laz", "all_ground.laz", "far.laz"):
        cases.append(Case("build", f"degenerate:{name}", build(f"{{B}}/{name}"), setup_out, out, "ifc", expect="any"))
    return cases


def run_cases(base: Path, canary: Path) -> list[Case]:
    """project.toml: broken files, paths outside the folder, every numeric option."""
    from bridgetwin.pipeline import write_project_file
    from bridgetwin.prepare.config import PrepareConfig
    from bridgetwin.segment.config import SegmentConfig

    cases: list[Case] = []
    toml = "{C}/inputs/project/project.toml"
    out = "{C}/inputs/project/out/bridge.ifc"

    def project(table: dict | None = None, text: str | None = None, with_out: bool = False):
        def setup(c: Path):
            folder = c / "inputs/project"
            folder.mkdir(parents=True, exist_ok=True)
            for name in ("synth", "three.laz", "small.laz"):
                src = base / "project" / name
                (shutil.copytree if src.is_dir() else shutil.copy)(src, folder / name)
            if with_out:
                shutil.copytree(base / "project/out", folder / "out")
            if text is not None:
                (folder / "project.toml").write_text(text)
            elif table is not None:
                write_project_file(folder / "project.toml", table)
        return setup

    def raw(table: dict, section: str, key: str, literal: str) -> str:
        """The TOML text of ``table`` with section.key set to a literal (nan, inf, 1e300)."""
        lines = []
        for name, values in table.items():
            if name == section:
                values = {k: v for k, v in values.items() if k != key}
            lines.append(f"[{name}]")
            lines += [f"{k} = {json.dumps(v)}" for k, v in values.items()]
            if name == section:
                lines.append(f"{key} = {literal}")
        if section not in table:
            lines += [f"[{section}]", f"{key} = {literal}"]
        return "\n".join(lines) + "\n"

    valid_text = raw(project_table("three.laz"), "project", "name", '"small bridge"')
    for kind in ("missing", "empty", "truncated_half", "flip16", "directory", "binary_noise"):
        def setup(c: Path, kind=kind):
            project(text=valid_text)(c)
            tmp = c / "inputs/project/project.toml"
            saved = tmp.read_bytes()
            tmp.unlink()
            (c / "inputs/src.toml").write_bytes(saved)
            variant(kind, c / "inputs/src.toml", tmp, 3)
        cases.append(Case("run", f"toml:{kind}", ["run", toml], setup, out, "ifc", expect="any"))
    texts = {"unknown_section": "[spaceship]\nx = 1\n", "section_not_table": 'prepare = 5\n',
             "unknown_key": "[prepare]\nwarp = 9\n", "wrong_type": '[prepare]\nspacing = "fine"\n',
             "list_for_float": "[prepare]\nspacing = [1, 2]\n", "bool_for_int": "[prepare]\nsor_k = true\n",
             "crop_box_five": "[prepare]\ncrop_box = [1, 2, 3, 4, 5]\n", "crop_box_nan": "[prepare]\ncrop_box = [nan, 0, 0, 1, 1, 1]\n",
             "cells_two": "[mesh]\ncells = [1, 2]\n", "cells_huge": "[mesh]\ncells = [100000, 100, 100]\n",
             "cells_zero": "[mesh]\ncells = [0, 0, 0]\n", "method_bogus": '[mesh]\nmethod = "magic"\n',
             "express_text": '[report]\nexpress_rules = "yes"\n', "uncertain_bogus": '[segment]\nuncertain = "maybe"\n',
             "deck_band_one": "[segment]\ndeck_band = [1]\n", "ground_classes_number": "[segment]\nground_classes = 5\n",
             "ground_classes_dotdot": f'[segment]\nground_classes = ["../../../../{TOKEN}"]\n',
             "longitudinal_offsets_nan": "[segment]\nlongitudinal_offsets = [nan]\n",
             "search_rotation_inverted": "[segment]\nsearch_rotation = [15.0, -15.0]\n"}
    for name, extra in texts.items():
        body = "\n".join(line for line in valid_text.splitlines())
        section = extra.split("]")[0].lstrip("[") if extra.startswith("[") else None
        if section and f"[{section}]" in body:
            body = body.replace(f"[{section}]", extra.rstrip("\n"), 1)
        else:
            body += "\n" + extra
        cases.append(Case("run", f"toml:{name}", ["run", toml], project(text=body + "\n"), out, "ifc", expect="any"))
    paths = {
        "output_dotdot": {"output": f"../../../../{TOKEN}_out"},
        "output_abs": {"output": f"{canary}/{TOKEN}_out"},
        "output_dot": {"output": "."},
        "output_is_cloud": {"output": "three.laz"},
        "output_is_templates": {"output": "synth/templates"},
        "templates_dotdot": {"templates": "../../../base/synth/templates"},
        "templates_abs": {"templates": str(base / "synth/templates")},
        "axis_dotdot": {"axis": "../../../base/seg/axis.csv"},
        "truth_abs": {"truth": str(base / "synth/truth")},
        "ontology_abs": {"ontology": "/etc/passwd"},
        "cloud_passwd": {"cloud": "/etc/passwd"},
        "cloud_dotdot_missing": {"cloud": "../../../../nothing.laz"},
        "cloud_folder": {"cloud": "synth"},
        "cloud_empty_name": {"cloud": ""},
        "templates_missing": {"templates": "none"},
        "epsg_negative": {"epsg": -1},
        "epsg_unknown": {"epsg": 999999},
        "epsg_text": {"epsg": "2056"},
        "name_dotdot": {"name": f"../../../../{TOKEN}"},
        "name_number": {"name": 5},
    }
    for name, values in paths.items():
        table = project_table("three.laz")
        table["project"].update(values)
        cases.append(Case("run", f"project:{name}", ["run", toml], project(table), out, "ifc", expect="any",
                          about=list(values)[0]))
    cases.append(Case("run", "project:output_dotdot --allow-outside", ["run", toml, "--allow-outside"],
                      project({**project_table("three.laz"), "project": {**project_table("three.laz")["project"],
                                                                        "output": f"../../../../{TOKEN}_out"}}),
                      out, "ifc", expect="any", explicit_outside=True))

    def numeric_fields(cls, prefix: str = "") -> list[str]:
        names = []
        for f in dataclasses.fields(cls):
            if dataclasses.is_dataclass(f.default_factory if callable(f.default_factory) else None):
                names += numeric_fields(f.default_factory, f"{prefix}{f.name}.")  # a group of options
            elif str(f.type).replace(" | None", "") in ("float", "int"):
                names.append(prefix + f.name)
        return names

    for key in numeric_fields(PrepareConfig):
        for literal in ("nan",) + (("inf", "-1", "0", "1e300") if key in ("spacing", "sor_k", "tile_points") else ()):
            text = raw(project_table("three.laz"), "prepare", key, literal)
            cases.append(Case("run", f"[prepare] {key}={literal}", ["run", toml], project(text=text), out, "ifc",
                              expect="any", about=key))
    for key in numeric_fields(SegmentConfig)[::3] + ["section.max_template_pixels", "ground.ground_cell"]:
        for literal in ("nan",) + (("-1", "1e300", "0") if key.split(".")[-1] in (
                "pixel_size", "thickness", "max_image_side", "max_stack_bytes", "max_template_pixels",
                "ground_cell") else ()):
            text = raw(project_table("three.laz"), "segment", key, literal)
            cases.append(Case("run", f"[segment] {key}={literal}", ["run", toml], project(text=text), out, "ifc",
                              expect="any", about=key))
    for literal in ("nan", "inf", "-1"):
        text = raw(project_table("three.laz"), "mesh", "partition.overlap", literal)
        cases.append(Case("run", f"[mesh] overlap={literal}", ["run", toml], project(text=text), out, "ifc",
                          expect="error", about="overlap"))
    # a finished run with broken bookkeeping: state.json, meshes.json, index.json
    done = project_table("small.laz")
    state_changes = {f"state.json:{k}": (lambda f, v=v: (f / "state.json").write_text(v)) for k, v in json_shapes().items()
                     if k in ("list", "not_json", "number", "empty_object", "deep")}
    state_changes |= {
        "state.json:stage_values_text": lambda f: rewrite_json(f / "state.json", lambda d: {k: "x" for k in d}
                                                               if isinstance(d, dict) else d),
        "out/meshes/meshes.json:list_of_strings": lambda f: (f / "meshes/meshes.json").write_text('["x"]'),
        "out/meshes/meshes.json:file_dotdot": lambda f: rewrite_json(
            f / "meshes/meshes.json", lambda d: [{**d[0], "file": "../../../three.laz"}] + d[1:]),
        "out/segment/labeled.laz:truncated": lambda f: (f / "segment/labeled.laz").write_bytes(
            (f / "segment/labeled.laz").read_bytes()[:4000]),
        "out/bridge.ifc:deleted": lambda f: (f / "bridge.ifc").unlink(),
        "out/stale_lock": lambda f: (f / ".bridgetwin.lock").write_text("12345"),
        f"out/stale_temp": lambda f: (f / ".bridge.0123456789ab.ifc").write_text("half"),
    }
    for name, change in state_changes.items():
        def setup(c: Path, change=change):
            project(done, with_out=True)(c)
            change(c / "inputs/project/out")
        cases.append(Case("run", f"rerun:{name}", ["run", toml], setup, out, "ifc", expect="any", timeout=240))
    return cases


def evaluate_cases(base: Path, canary: Path) -> list[Case]:
    cases: list[Case] = []
    truth = "{B}/synth/scan.laz"
    labeled = "{B}/seg/labeled.laz"
    seg = lambda l=labeled, t=truth: ["evaluate", "segmentation", l, "--truth", t, "--json"]  # noqa: E731
    cases.append(Case("evaluate", "segmentation:valid", seg(), expect="ok"))
    cases += cloud_file_cases(base, "evaluate", lambda p: seg(p), "labeled_small.laz", None, "stdout",
                              kinds=("missing", "empty", "truncated_half", "flip16", "directory"))
    cases += cloud_file_cases(base, "evaluate", lambda p: seg(labeled, p), "small.laz", None, "stdout",
                              kinds=("missing", "empty", "truncated_half", "directory"), seed0=50)
    for name in ("labeled_small.laz", "three.laz", "unlabeled.laz", "all_ground.laz"):
        cases.append(Case("evaluate", f"segmentation:other_count:{name}", seg(f"{{B}}/{name}"), expect="any"))
    cases.append(Case("evaluate", "segmentation:truth_unlabeled", seg(labeled, "{B}/noise.laz")))
    points = "{B}/labeled_small.laz"
    em = lambda m="{C}/inputs/meshes", p=points, *extra: ["evaluate", "mesh", m, "--points", p, "--json", *extra]  # noqa: E731
    cases.append(Case("evaluate", "mesh:valid", em("{B}/meshes"), expect="ok"))
    for name, change in list(meshes_json_variants(base, canary).items())[::2]:
        cases.append(Case("evaluate", f"mesh:{name}", em(), lambda c, ch=change: ch(copy_in(base, "meshes", c)),
                          expect="any"))
    cases.append(Case("evaluate", "mesh:truth_missing", em("{B}/meshes", points, "--truth", "{C}/none")))
    cases.append(Case("evaluate", "mesh:truth_is_file", em("{B}/meshes", points, "--truth", "{B}/small.laz")))
    cases.append(Case("evaluate", "mesh:points_missing", em("{B}/meshes", "{C}/none.laz")))
    cases.append(Case("evaluate", "mesh:points_three", em("{B}/meshes", "{B}/three.laz"), expect="any"))
    return cases


COMMANDS: dict[str, Callable[[Path, Path], list[Case]]] = {
    "info": info_cases, "prepare": prepare_cases, "segment": segment_cases, "review": review_cases,
    "template": lambda b, k: cut_cases(b, k) + derive_cases(b, k), "mesh": mesh_cases, "build": build_cases,
    "run": run_cases, "evaluate": evaluate_cases,
}


# --- running and judging ---------------------------------------------------------------


def limit_memory() -> None:
    resource.setrlimit(resource.RLIMIT_AS, (MEMORY_CAP, MEMORY_CAP))
    os.setsid()


def fill(text: str, case_dir: Path, base: Path, canary: Path) -> str:
    return text.replace("{C}", str(case_dir)).replace("{B}", str(base)).replace("{K}", str(canary))


def tree_stamp(folder: Path, skip: Path | None = None) -> dict[str, tuple]:
    stamps = {}
    if not folder.exists():
        return stamps
    for root, dirs, files in os.walk(folder):
        dirs[:] = [d for d in dirs if skip is None or Path(root, d) != skip]
        for name in files + dirs:
            path = Path(root, name)
            if skip is not None and path == skip:
                continue
            try:
                st = path.lstat()
            except FileNotFoundError:
                continue
            stamps[str(path)] = (st.st_size, st.st_mtime_ns, path.is_dir())
    return stamps


def path_stamp(path: Path) -> object:
    if not path.exists():
        return None
    if path.is_dir():
        return sorted((str(p.relative_to(path)), p.stat().st_size, p.stat().st_mtime_ns) for p in path.rglob("*"))
    return (path.stat().st_size, hashlib.sha256(path.read_bytes()).hexdigest())


def outside_snapshot(work: Path, case_dir: Path, canary: Path) -> dict[str, object]:
    """What a case must not touch: base inputs, the canary, the case's own sentinel parent
    (everything but the case folder), the folder of all cases (names other than the case
    folders; other cases run at the same time), the work folder, /tmp and /."""
    sentinel = case_dir.parent
    return {
        "base": tree_stamp(work / "base"),
        "canary": tree_stamp(canary),
        "sentinel": tree_stamp(sentinel, skip=case_dir),
        "work": sorted(str(p) for p in work.iterdir()),
        "cases": sorted(str(p) for p in sentinel.parent.iterdir() if not re.fullmatch(r"\d{4}", p.name)),
        "tmp": sorted(str(p) for p in Path("/tmp").iterdir() if TOKEN in p.name),
        "root": sorted(str(p) for p in Path("/").iterdir() if TOKEN in p.name),
    }


def diff_snapshots(before: dict, after: dict) -> list[str]:
    changed = []
    for key in before:
        a, b = before[key], after[key]
        if isinstance(a, dict):
            changed += [f"{key}: {p}" for p in sorted(set(a) | set(b)) if a.get(p) != b.get(p)]
        else:
            changed += [f"{key}: {p}" for p in sorted(set(a) ^ set(b))]
    return changed


def leftovers(case_dir: Path) -> list[str]:
    from bridgetwin.io.atomic import temporary_name_of

    found = []
    for path in case_dir.rglob("*"):
        rel = str(path.relative_to(case_dir))
        if rel.startswith("inputs/") and not rel.startswith(("inputs/project/out", "inputs/seg", "inputs/templates",
                                                             "inputs/meshes", "inputs/sections")):
            if not path.name.startswith("."):
                continue
        name = path.name
        if temporary_name_of(name) is not None or TEMP_RE.match(name) or name.endswith(".tmp") or name.endswith(".lock"):
            found.append(rel)
    return found


def judge_output(check: str, output: Path | None, stdout: str, before: object) -> tuple[bool, str]:
    """(real output?, note) after exit 0."""
    try:
        if check in ("stdout", "info"):
            if not stdout.strip():
                return False, "no output on stdout"
            if check == "info":
                count = json.loads(stdout).get("count", json.loads(stdout).get("points"))
                return True, f"{count} points"
            try:
                printed = json.loads(stdout)
            except ValueError:
                return True, ""
            return bool(printed), "" if printed else f"printed {stdout.strip()[:20]}"
        if output is None:
            return True, ""
        if not output.exists():
            return False, f"{output.name} missing"
        if path_stamp(output) == before and check != "exists":
            return False, f"{output.name} unchanged"
        if check == "exists":
            return True, ""
        if check == "cloud":
            from bridgetwin.io import read_cloud

            n = len(read_cloud(output).xyz)
            return n > 0, f"{n} points"
        if check == "labeled":
            from bridgetwin.io import read_cloud

            labeled = output / "labeled.laz" if output.is_dir() else output
            if not labeled.exists():
                return False, "no labeled.laz"
            cloud = read_cloud(labeled)
            kinds = set(np.unique(cloud.label).tolist()) - {0} if cloud.label is not None else set()
            return bool(len(cloud.xyz)) and bool(kinds), f"{len(cloud.xyz)} points, {len(kinds)} classes"
        if check == "templates":
            made = [p for p in output.glob("*.json")] if output.is_dir() else []
            return bool(made), f"{len(made)} templates"
        if check == "meshes":
            records = json.loads((output / "meshes.json").read_text())
            ok = [r for r in records if r.get("status") == "ok" and (output / r["file"]).is_file()]
            return bool(ok), f"{len(ok)} of {len(records)} meshes"
        if check == "ifc":
            import ifcopenshell

            model = ifcopenshell.open(str(output))
            n = len(model.by_type("IfcBuiltElement")) + len(model.by_type("IfcElementAssembly"))
            return n > 0, f"{n} elements"
    except Exception as error:  # a broken output is an empty one
        return False, f"output unreadable: {type(error).__name__}: {str(error)[:200]}"
    return True, ""


def case_folder(work: Path, index: int) -> Path:
    """WORK/cases/NNNN/c: the case works in c; NNNN is its own sentinel parent."""
    return work / "cases" / f"{index:04d}" / "c"


def token_files(folder: Path) -> set[str]:
    return {str(p) for p in folder.rglob(f"*{TOKEN}*")}


def run_case(index: int, case: Case, work: Path, canary: Path) -> Outcome:
    case_dir = case_folder(work, index)
    if case_dir.parent.exists():
        shutil.rmtree(case_dir.parent)
    (case_dir / "out").mkdir(parents=True)
    base = work / "base"
    if case.setup is not None:
        case.setup(case_dir)
    argv = [fill(a, case_dir, base, canary) for a in case.args]
    output = Path(fill(case.output, case_dir, base, canary)) if case.output else None
    out_before = path_stamp(output) if output is not None else None
    before = outside_snapshot(work, case_dir, canary)
    tokens_before = token_files(case_dir)
    start = time.perf_counter()
    try:
        run = subprocess.run([sys.executable, "-m", "bridgetwin.cli", *argv], cwd=case_dir, input=case.stdin,
                             capture_output=True, text=True, timeout=case.timeout, env=child_env(),
                             preexec_fn=limit_memory, errors="replace")
        code, stdout, stderr = run.returncode, run.stdout, run.stderr
    except subprocess.TimeoutExpired as stop:
        code, stdout = None, ""
        stderr = stop.stderr.decode(errors="replace") if isinstance(stop.stderr, bytes) else (stop.stderr or "")
    seconds = time.perf_counter() - start
    errors = [line for line in stderr.splitlines() if line.startswith("bridgetwin:")]
    note = ""
    if code is None:
        result = "timeout"
    elif code < 0 or "MemoryError" in stderr:
        result = "killed"
    elif "Traceback" in stderr or code == 1:
        result = "traceback"
    elif code == 0:
        real, note = judge_output(case.check, output, stdout, out_before)
        result = "success" if real else "silent_empty"
    elif code in (2, 3) and len(errors) == 1:
        result = "clean"
    else:
        result = "other"
    outcome = Outcome(case, argv, code, seconds, result, stderr.strip().splitlines()[-6:], note=note)
    outside = diff_snapshots(before, outside_snapshot(work, case_dir, canary))
    # a file named after a hostile name inside the case but outside its output is misplaced too
    outside += [f"case: {p}" for p in sorted(token_files(case_dir) - tokens_before)]
    if case.explicit_outside:
        allowed = [p for p in outside if output is not None and (str(output.resolve()) in p or TOKEN in p)]
        outside = [p for p in outside if p not in allowed]
        outcome.note = (outcome.note + "; " if outcome.note else "") + f"wrote where -o/--allow-outside asked: {allowed}"
    outcome.outside = outside
    if code not in (0, 3) and output is not None:
        after = path_stamp(output)
        if after != out_before and not (isinstance(after, list) and not [p for p in after if not Path(p[0]).name.startswith(".")]):
            outcome.half_written = [str(output)]
    outcome.leftovers = leftovers(case_dir)
    if case.about and result == "clean" and case.about not in errors[0]:
        outcome.note = f"error does not name {case.about}"
    return outcome


def table(outcomes: list[Outcome]) -> list[list]:
    rows = []
    by_command: dict[str, list[Outcome]] = defaultdict(list)
    for outcome in outcomes:
        by_command[outcome.case.command].append(outcome)
    for command, group in [*by_command.items(), ("total", outcomes)]:
        counts = Counter(o.result for o in group)
        rows.append([command, len(group), counts["clean"], counts["success"], counts["traceback"], counts["silent_empty"],
                     counts["killed"] + counts["timeout"], counts["other"], sum(bool(o.outside) for o in group),
                     sum(bool(o.half_written) for o in group), sum(bool(o.leftovers) for o in group)])
    return rows


HEADER = ["command", "cases", "clean", "success", "traceback", "silent empty", "killed/timeout", "other",
          "outside writes", "half-written", "leftovers"]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--work", type=Path, default=None, help="work folder (default: a new temp folder)")
    parser.add_argument("--jobs", type=int, default=2, help="cases run at once")
    parser.add_argument("--only", default=None, help="comma-separated commands (default: all)")
    parser.add_argument("--limit", type=int, default=None, help="at most this many cases per command")
    parser.add_argument("--keep", action="store_true", help="keep the case folders")
    parser.add_argument("--dry", action="store_true", help="make every case's inputs, run nothing")
    options = parser.parse_args()
    work = (options.work or Path(tempfile.mkdtemp(prefix="bridgetwin-hostile-"))).resolve()
    work.mkdir(parents=True, exist_ok=True)
    canary = work / "canary"
    canary.mkdir(exist_ok=True)
    (canary / "keep.txt").write_text("must not change\n")
    start = time.perf_counter()
    make_base(work / "base")
    base_seconds = time.perf_counter() - start
    if (work / "cases").exists():
        shutil.rmtree(work / "cases")
    (work / "cases").mkdir()
    cases: list[Case] = []
    for command, make in COMMANDS.items():
        if options.only and command not in options.only.split(","):
            continue
        cases += make(work / "base", canary)[: options.limit]
    print(f"{len(cases)} cases in {work} (base inputs {base_seconds:.0f} s)", flush=True)

    if options.dry:
        for index, case in enumerate(cases):
            case_dir = case_folder(work, index)
            (case_dir / "out").mkdir(parents=True)
            try:
                case.setup and case.setup(case_dir)
            except Exception as error:
                print(f"{index} {case.command} {case.name}: {type(error).__name__}: {error}")
        return

    def one(item):
        index, case = item
        try:
            outcome = run_case(index, case, work, canary)
        except Exception as error:  # a case whose setup breaks is a harness bug: say so, go on
            outcome = Outcome(case, case.args, None, 0.0, "other", [f"harness: {type(error).__name__}: {error}"])
        if not options.keep and outcome.result in ("clean", "success") and not (outcome.outside or outcome.leftovers):
            if not outcome.half_written:
                shutil.rmtree(case_folder(work, index).parent, ignore_errors=True)
        mark = "" if outcome.result in ("clean", "success") else "  <--"
        print(f"{index:4d} {outcome.case.command:9s} {outcome.result:12s} {outcome.seconds:6.1f}s "
              f"{outcome.case.name[:60]}{mark}", flush=True)
        return outcome

    with ThreadPoolExecutor(options.jobs) as pool:
        outcomes = list(pool.map(one, enumerate(cases)))
    wall = time.perf_counter() - start

    from rich.console import Console
    from rich.table import Table

    rows = table(outcomes)
    view = Table(title=f"hostile inputs: {len(outcomes)} cases, {wall:.0f} s")
    for column in HEADER:
        view.add_column(column, justify="left" if column == "command" else "right")
    for row in rows:
        view.add_row(*map(str, row))
    Console(width=200).print(view)

    def record(o: Outcome) -> dict:
        return {"command": o.case.command, "name": o.case.name, "result": o.result, "exit": o.code,
                "seconds": round(o.seconds, 2), "expect": o.case.expect, "argv": ["bridgetwin", *o.argv],
                "stderr_tail": o.stderr_tail, "outside": o.outside, "half_written": o.half_written,
                "leftovers": o.leftovers, "note": o.note}

    flagged = [o for o in outcomes if o.result not in ("clean", "success") or o.outside or o.half_written or o.leftovers]
    surprising = [o for o in outcomes if o.result == "success" and o.case.expect == "error"]
    unnamed = [o for o in outcomes if o.note.startswith("error does not name")]
    RESULTS.mkdir(exist_ok=True)
    report = {
        "cases": len(outcomes), "wall_s": round(wall, 1), "base_s": round(base_seconds, 1), "work": str(work),
        "python": sys.version.split()[0], "memory_cap_bytes": MEMORY_CAP,
        "table": [dict(zip(HEADER, row)) for row in rows],
        "flagged": [record(o) for o in flagged],
        "success_where_an_error_was_expected": [record(o) for o in surprising],
        "clean_but_not_naming_the_option": [record(o) for o in unnamed],
        "all": [{"command": o.case.command, "name": o.case.name, "result": o.result, "exit": o.code,
                 "seconds": round(o.seconds, 2), "note": o.note} for o in outcomes],
    }
    (RESULTS / "hostile.json").write_text(json.dumps(report, indent=1))
    print(f"{len(flagged)} flagged, {len(surprising)} succeeded where an error was expected; "
          f"wrote {RESULTS / 'hostile.json'}")


if __name__ == "__main__":
    main()
