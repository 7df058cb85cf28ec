"""Synthetic bridge and simulated scan benchmark: for each preset, the time to build the
bridge and to scan it, the points per class and the share of each element's surface the
scan sees (per class: mean and min over instances, and area-weighted).

    .venv/bin/python bench/synth.py [--presets demo curved-350] [--spacing 0.05] [--seed 0]

Prints a table per preset and writes bench/results/synth.json. Times are wall clock and,
for the scan, CPU time of all threads (on a shared machine the wall time grows with load).
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np
from rich.console import Console
from rich.table import Table

from bridgetwin.evaluate.timing import peak_rss_mb
from bridgetwin.io.atomic import atomic_path
from bridgetwin.synth.bridge import build_bridge
from bridgetwin.synth.coverage import class_coverage, surface_coverage
from bridgetwin.synth.params import preset
from bridgetwin.synth.run import scan_config_for
from bridgetwin.synth.scan import ScanConfig, scan_stations, simulate_scan

RESULTS = Path(__file__).resolve().parent / "results"


def run_preset(name: str, config: ScanConfig) -> dict:
    """Build, scan and measure one preset; returns the figures as plain data."""
    start = time.perf_counter()
    bridge = build_bridge(preset(name))
    built = time.perf_counter() - start
    start, cpu = time.perf_counter(), time.process_time()
    cloud = simulate_scan(bridge, config)
    scanned, scanned_cpu = time.perf_counter() - start, time.process_time() - cpu
    start = time.perf_counter()
    coverage = surface_coverage(bridge, cloud, spacing=config.spacing)
    per_class = class_coverage(bridge, coverage)
    measured = time.perf_counter() - start
    counts = {cloud.classes[int(k)]: int((cloud.label == k).sum()) for k in np.unique(cloud.label)}
    return {
        "preset": name,
        "length_m": float(bridge.alignment.length),
        "elements": len(bridge.elements),
        "triangles": int(sum(len(e.faces) for e in bridge.elements)),
        "stations": int(len(scan_stations(bridge, config))),
        "build_bridge_s": built,
        "simulate_scan_s": scanned,
        "simulate_scan_cpu_s": scanned_cpu,
        "coverage_s": measured,
        "points": len(cloud),
        "points_per_class": counts,
        "coverage_per_class": {
            k: {"mean": v.mean, "min": v.min, "area": v.area, "instances": v.instances}
            for k, v in per_class.items()
        },
        "coverage_per_element": {f"{c}_{i}": share for (c, i), share in sorted(coverage.items())},
        "peak_rss_mb": peak_rss_mb(),
    }


def _table(result: dict) -> Table:
    table = Table(
        title=(
            f"{result['preset']}: {result['length_m']:.0f} m, build {result['build_bridge_s']:.1f} s, "
            f"scan {result['simulate_scan_s']:.1f} s (CPU {result['simulate_scan_cpu_s']:.1f} s), "
            f"{result['points']:,} points, "
            f"{result['stations']} stations"
        )
    )
    for column in ("class", "points", "instances", "seen mean", "seen min", "seen (area)"):
        table.add_column(column, justify="left" if column == "class" else "right")
    coverage = result["coverage_per_class"]
    for name, count in sorted(result["points_per_class"].items(), key=lambda kv: -kv[1]):
        c = coverage.get(name)
        cells = ("", "", "", "") if c is None else (
            str(c["instances"]), f"{c['mean']:.2f}", f"{c['min']:.2f}", f"{c['area']:.2f}")
        table.add_row(name, f"{count:,}", *cells)
    return table


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--presets", nargs="+", default=["demo", "curved-350"])
    parser.add_argument("--spacing", type=float, default=0.05)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    console = Console()
    results = []
    for name in args.presets:
        # the scan options `bridgetwin synth` uses for this preset
        config = scan_config_for(name, {"spacing": args.spacing}, args.seed)
        result = run_preset(name, config)
        console.print(_table(result))
        results.append(result)
    out = RESULTS / "synth.json"
    with atomic_path(out) as tmp:
        tmp.write_text(json.dumps({"spacing": args.spacing, "seed": args.seed, "results": results}, indent=2))
    console.print(f"wrote {out}")


if __name__ == "__main__":
    main()
