"""`bridgetwin info` against a plain laspy read of the same file.

    .venv/bin/python bench/info_speed.py [CLOUD.laz ...] [--repeat 3] [--old]

Without files it uses the prepared clouds of the demo and curved-350 bridges, made in
bench/results/data/info_speed/ on first use (`bridgetwin synth PRESET` then `bridgetwin
prepare --spacing 0.05`, as `bridgetwin demo` does). For every file, the best of
``--repeat`` runs of:

- laspy read : ``laspy.read(FILE)`` in a fresh interpreter, imports included (the floor)
- info command : ``bridgetwin info FILE --json`` in a fresh interpreter, imports included
- info in process : :func:`bridgetwin.io.info.cloud_info` once laspy and scipy are imported
- info streamed : the same with the spacing searched block by block, as for files above
  ``CloudIOConfig.info_memory_points`` (two passes over the file)
- old blocked (``--old``) : the spacing as it was computed before (one KD-tree per 1 M point
  block, each searched for every sample point); minutes on these files

and checks that every way gives the same spacing. Prints a table and writes
bench/results/info_speed.json.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
RESULTS = HERE / "results"
WORK = RESULTS / "data" / "info_speed"
ENV = {**os.environ, "PYTHONPATH": str(ROOT / "src") + os.pathsep + os.environ.get("PYTHONPATH", "")}
sys.path.insert(0, str(ROOT / "src"))  # this checkout's bridgetwin, in process as in the subprocesses


def _cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "bridgetwin.cli", *args], env=ENV, capture_output=True, text=True)


def prepared(preset: str) -> Path:
    """The prepared cloud of ``preset``, made on first use."""
    folder = WORK / preset
    out = folder / "prepared.laz"
    if not out.is_file():
        for args in (("synth", preset, "-o", str(folder)),
                     ("prepare", str(folder / "scan.laz"), "-o", str(out), "--spacing", "0.05")):
            done = _cli(*args)
            if done.returncode:
                sys.exit(f"bridgetwin {' '.join(args)} failed: {done.stderr.strip()}")
    return out


def _wall(command: list[str]) -> tuple[float, str]:
    start = time.perf_counter()
    done = subprocess.run(command, env=ENV, capture_output=True, text=True, check=True)
    return time.perf_counter() - start, done.stdout


def old_blocked_spacing(path: Path) -> float:
    """The spacing as bridgetwin 0.1 computed it: every sample point searched in the
    KD-tree of every 1 M point block, with no bound on the first block."""
    import numpy as np
    from scipy.spatial import cKDTree

    from bridgetwin.io.info import spacing_sample
    from bridgetwin.io.las import iter_las_chunks

    xyz = np.concatenate([chunk.xyz for chunk in iter_las_chunks(path)])
    picks = spacing_sample(len(xyz))
    sample = xyz[picks]
    best = np.full(len(sample), np.inf)
    step = 1_000_000
    for start in range(0, len(xyz), step):
        block = xyz[start : start + step]
        distance, _ = cKDTree(block).query(sample, k=2, distance_upper_bound=float(best.max()))
        inside = (picks >= start) & (picks < start + len(block))
        np.minimum(best, np.where(inside, distance[:, 1], distance[:, 0]), out=best)
    return float(np.median(best[np.isfinite(best)]))


def measure(path: Path, repeat: int, old: bool) -> dict:
    import laspy  # noqa: F401  (imported before the in-process timings)
    import scipy.spatial  # noqa: F401

    from bridgetwin.io import CloudIOConfig
    from bridgetwin.io.info import cloud_info

    laspy_s = min(_wall([sys.executable, "-c", f"import laspy; laspy.read({str(path)!r})"])[0] for _ in range(repeat))
    runs = [_wall([sys.executable, "-m", "bridgetwin.cli", "info", str(path), "--json"]) for _ in range(repeat)]
    command_s = min(seconds for seconds, _ in runs)
    summary = json.loads(runs[0][1])
    in_process, streamed = [], []
    for _ in range(repeat):
        start = time.perf_counter()
        info = cloud_info(path)
        in_process.append(time.perf_counter() - start)
        start = time.perf_counter()
        twice = cloud_info(path, CloudIOConfig(info_memory_points=0))
        streamed.append(time.perf_counter() - start)
    row = {
        "file": str(path), "points": info.count, "spacing_m": info.spacing,
        "laspy_read_s": laspy_s, "info_command_s": command_s,
        "info_in_process_s": min(in_process), "info_streamed_s": min(streamed),
        "same_spacing": summary["spacing"] == info.spacing == twice.spacing,
    }
    if old:
        start = time.perf_counter()
        before = old_blocked_spacing(path)
        row["old_blocked_s"] = time.perf_counter() - start
        row["same_spacing"] = row["same_spacing"] and before == info.spacing
    return row


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("clouds", nargs="*", type=Path)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--old", action="store_true", help="also time the spacing as it was computed before")
    args = parser.parse_args()
    clouds = args.clouds or [prepared("demo"), prepared("curved-350")]
    rows = [measure(path, args.repeat, args.old) for path in clouds]
    columns = ["points", "laspy_read_s", "info_command_s", "info_in_process_s", "info_streamed_s"]
    if args.old:
        columns.append("old_blocked_s")
    print(f"{'file':<44} " + " ".join(f"{c:>17}" for c in columns) + "  same spacing")
    for row in rows:
        cells = " ".join(f"{row[c]:>17,}" if c == "points" else f"{row[c]:>17.2f}" for c in columns)
        print(f"{Path(row['file']).parent.name + '/' + Path(row['file']).name:<44} {cells}  {row['same_spacing']}"
              f" ({row['spacing_m']:.5f} m)")
    RESULTS.mkdir(parents=True, exist_ok=True)
    (RESULTS / "info_speed.json").write_text(json.dumps({"cpu_count": os.cpu_count(), "rows": rows}, indent=2))
    print(f"wrote {RESULTS / 'info_speed.json'}")


if __name__ == "__main__":
    main()
