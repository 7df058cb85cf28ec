"""Template-matching segmentation benchmark on synthetic bridges with ground truth.

    .venv/bin/python bench/segment.py [--work DIR] [--presets demo curved-350 skewed]
        [--sweep 0 0.2 0.4 0.6 0.7 0.8] [--search-on skewed] [--no-sweep]

For each preset: the paper's Table 1 (sections, matching operations, success rate),
per-class IoU, mIoU, instances found vs true, and time and peak memory per step. The
incompleteness sweep removes a share of every element in contiguous chunks (synth
``--incomplete``) on the demo bridge. ``--search-on`` repeats presets with the
rotation/scale search on, for its cost and gain. Each segmentation runs in a fresh
process so its peak memory is its own. Prints tables, writes bench/results/segment.json.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

from rich.console import Console
from rich.table import Table

from bridgetwin.io.atomic import atomic_path

RESULTS = Path(__file__).resolve().parent / "results"
CLI = [sys.executable, "-c", "from bridgetwin.cli import main; main()"]

RUN = r"""
import json, resource, sys, time
from bridgetwin.segment.config import MatchConfig, SegmentConfig
from bridgetwin.segment.workflow import segment_files
from bridgetwin.evaluate.segmentation import evaluate_files
scan, templates, out, search = sys.argv[1], sys.argv[2], sys.argv[3], sys.argv[4] == "1"
start = time.perf_counter()
result = segment_files(scan, templates, out, None, SegmentConfig(match=MatchConfig(search=search)))
total = time.perf_counter() - start
peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
report = evaluate_files(f"{out}/labeled.laz", scan).to_dict()
print(json.dumps({"points": len(result.cloud), "steps_s": result.timings, "total_s": total,
                  "peak_mb": peak, "report": report}))
"""


def synth(preset: str, folder: Path, incomplete: float | None) -> None:
    """Write the synthetic bridge unless it is there already."""
    if (folder / "scan.laz").is_file():
        return
    args = ["synth", preset, "-o", str(folder)]
    if incomplete:
        args += ["--incomplete", str(incomplete)]
    subprocess.run([*CLI, *args], check=True, capture_output=True)


def segment(folder: Path, search: bool) -> dict:
    out = folder / ("segmented-search" if search else "segmented")
    done = subprocess.run(
        [sys.executable, "-c", RUN, str(folder / "scan.laz"), str(folder / "templates"), str(out), "1" if search else "0"],
        capture_output=True, text=True,
    )
    if done.returncode != 0:
        raise SystemExit(f"segmentation of {folder} failed: {done.stderr.strip().splitlines()[-1]}")
    return json.loads(done.stdout.strip().splitlines()[-1])


def show(console: Console, title: str, figures: dict) -> None:
    report = figures["report"]
    table = Table(title=title)
    for column in ("figure", "value"):
        table.add_column(column)
    table.add_row("points", f"{figures['points']:,}")
    table.add_row("sections processed", str(report["sections"]))
    table.add_row("matching operations", str(report["operations"]))
    table.add_row("success (TP+TN)", f"{report['success']} ({100 * report['success_rate']:.1f}%)")
    table.add_row("failure (FP+FN)", f"{report['failure']}  TP {report['tp']} TN {report['tn']} FP {report['fp']} FN {report['fn']}")
    for name, value in report["iou"].items():
        found, true = report["instances"][name]
        table.add_row(f"IoU {name}", f"{value:.3f}  instances {found}/{true}")
    table.add_row("mIoU", f"{report['miou']:.3f}")
    for step, seconds in figures["steps_s"].items():
        table.add_row(f"time {step}", f"{seconds:.2f} s")
    table.add_row("time total (read, segment, write)", f"{figures['total_s']:.1f} s")
    table.add_row("peak memory", f"{figures['peak_mb']:.0f} MiB")
    console.print(table)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--work", type=Path, default=Path("/tmp/bridgetwin-bench-segment"))
    parser.add_argument("--presets", nargs="*", default=["demo", "curved-350", "skewed"])
    parser.add_argument("--sweep", nargs="*", type=float, default=[0.0, 0.2, 0.4, 0.6, 0.7, 0.8])
    parser.add_argument("--no-sweep", action="store_true")
    parser.add_argument("--search-on", nargs="*", default=["skewed"])
    args = parser.parse_args()
    console = Console()
    results: dict = {"presets": {}, "search": {}, "sweep": {}}
    for name in args.presets:
        folder = args.work / name
        synth(name, folder, None)
        results["presets"][name] = segment(folder, False)
        show(console, f"segmentation: {name}", results["presets"][name])
    for name in args.search_on:
        folder = args.work / name
        synth(name, folder, None)
        results["search"][name] = segment(folder, True)
        show(console, f"segmentation with rotation/scale search: {name}", results["search"][name])
    if not args.no_sweep:
        table = Table(title="incompleteness sweep (demo)")
        for column in ("removed", "success rate", "mIoU", "FN", "FP"):
            table.add_column(column)
        for level in args.sweep:
            folder = args.work / ("demo" if level == 0 else f"demo-incomplete-{level:g}")
            synth("demo", folder, level)
            figures = segment(folder, False)
            report = figures["report"]
            results["sweep"][f"{level:g}"] = figures
            table.add_row(f"{100 * level:.0f}%", f"{100 * report['success_rate']:.1f}%", f"{report['miou']:.3f}",
                          str(report["fn"]), str(report["fp"]))
        console.print(table)
    RESULTS.mkdir(exist_ok=True)
    with atomic_path(RESULTS / "segment.json") as tmp:
        tmp.write_text(json.dumps(results, indent=1))
    console.print(f"wrote {RESULTS / 'segment.json'}")


if __name__ == "__main__":
    main()
