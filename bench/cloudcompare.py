"""What CloudCompare (Debian's 2.11, headless, from its command line) shows of a labeled
cloud bridgetwin writes, in every format bridgetwin writes.

    .venv/bin/python bench/cloudcompare.py [LABELED.laz] [--points 200000]

LABELED defaults to the demo bridge's scan with its true classes and instances
(``bridgetwin synth demo``, made in bench/results/data/cloudcompare/ on first use); a seeded
sample of ``--points`` points is written as LAS, LAZ, E57, PLY and XYZ. Each file is opened
with ``CloudCompare -SILENT -O -GLOBAL_SHIFT AUTO FILE`` (``QT_QPA_PLATFORM=offscreen``) and
saved back as ASCII with a header, which says what CloudCompare loaded:

- loaded : CloudCompare could open the file at all
- fields : the scalar fields and colours it made
- classes : the Classification field holds the class labels, point for point
- points per class : counts of the Classification values, named from the file's class table
- class names in console : the class table appears in CloudCompare's console log

Prints a table and writes bench/results/cloudcompare.json.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
RESULTS = HERE / "results"
WORK = RESULTS / "data" / "cloudcompare"
FORMATS = (".las", ".laz", ".e57", ".ply", ".xyz")
TIMEOUT = 120  # seconds; a file CloudCompare asks questions about never loads headless


def labeled_scan() -> Path:
    scan = WORK / "demo" / "scan.laz"
    if not scan.is_file():
        env = {**os.environ, "PYTHONPATH": str(ROOT / "src")}
        subprocess.run([sys.executable, "-m", "bridgetwin.cli", "synth", "demo", "-o", str(scan.parent)],
                       env=env, check=True)
    return scan


def cloudcompare_version(binary: str) -> str:
    done = subprocess.run(["dpkg-query", "-W", "-f=${Version}", "cloudcompare"], capture_output=True, text=True)
    return done.stdout.strip() or binary


def open_in_cloudcompare(binary: str, path: Path) -> tuple[str, list[str], np.ndarray | None]:
    out = path.with_suffix(path.suffix + ".seen.asc")
    out.unlink(missing_ok=True)
    try:
        done = subprocess.run(
            [binary, "-SILENT", "-AUTO_SAVE", "OFF", "-O", "-GLOBAL_SHIFT", "AUTO", str(path),
             "-C_EXPORT_FMT", "ASC", "-ADD_HEADER", "-PREC", "6", "-SAVE_CLOUDS", "FILE", str(out)],
            env={**os.environ, "QT_QPA_PLATFORM": "offscreen"}, capture_output=True, text=True, cwd=path.parent,
            timeout=TIMEOUT,
        )
    except subprocess.TimeoutExpired:  # it waits for a dialog nobody can answer
        return f"[ERROR] no answer after {TIMEOUT} s (CloudCompare waits for an import dialog)", [], None
    log = done.stdout + done.stderr
    if not out.is_file():
        return log, [], None
    lines = out.read_text().splitlines()
    return log, lines[0].lstrip("/").split(), np.loadtxt(lines[1:], ndmin=2)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("labeled", nargs="?", type=Path)
    parser.add_argument("--points", type=int, default=200_000)
    args = parser.parse_args()
    binary = shutil.which("CloudCompare")
    if binary is None:
        sys.exit("CloudCompare is not installed: apt-get install cloudcompare (scripts/bootstrap does)")
    sys.path.insert(0, str(ROOT / "src"))
    from bridgetwin.io import read_cloud, write_cloud

    source = args.labeled or labeled_scan()
    cloud = read_cloud(source)
    rng = np.random.default_rng(0)
    if len(cloud) > args.points:
        cloud = cloud.subset(np.sort(rng.choice(len(cloud), args.points, replace=False)))
    WORK.mkdir(parents=True, exist_ok=True)
    rows = []
    for suffix in FORMATS:
        path = write_cloud(cloud, WORK / f"labeled{suffix}")
        print(f"opening {path.name} in CloudCompare", flush=True)
        log, header, values = open_in_cloudcompare(binary, path)
        row = {"format": suffix, "file": str(path), "loaded": values is not None, "fields": header[3:],
               "class_names_in_console": "bridgetwin_classes" in log and all(n in log for n in cloud.classes.values())}
        reason = [line.strip() for line in log.splitlines() if "Can't guess file format" in line or "[ERROR]" in line]
        row["why_not"] = reason[0] if reason and values is None else None
        if values is not None and "Classification" in header:
            labels = values[:, header.index("Classification")].astype(int)
            row["classes_match"] = bool(len(labels) == len(cloud) and np.array_equal(labels, cloud.label))
            names, counts = np.unique(labels, return_counts=True)
            row["points_per_class"] = {cloud.classes.get(int(k), str(k)): int(c) for k, c in zip(names, counts)}
        else:
            row["classes_match"] = False
        rows.append(row)
    print(f"CloudCompare {cloudcompare_version(binary)}; {len(cloud):,} labeled points of {source}")
    print(f"{'format':<7} {'loaded':<7} {'classes match':<14} {'names in console':<17} fields / why not")
    for row in rows:
        detail = ", ".join(row["fields"]) if row["loaded"] else row["why_not"] or "not loaded"
        print(f"{row['format']:<7} {str(row['loaded']):<7} {str(row['classes_match']):<14} "
              f"{str(row['class_names_in_console']):<17} {detail}")
    for row in rows:
        if row.get("points_per_class"):
            print(f"{row['format']} points per class: {row['points_per_class']}")
    RESULTS.mkdir(parents=True, exist_ok=True)
    summary = {"cloudcompare": cloudcompare_version(binary), "source": str(source), "points": len(cloud), "rows": rows}
    (RESULTS / "cloudcompare.json").write_text(json.dumps(summary, indent=2))
    print(f"wrote {RESULTS / 'cloudcompare.json'}")


if __name__ == "__main__":
    main()
