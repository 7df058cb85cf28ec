"""Segmentation across the family of bridge types, with design templates and with templates
derived from three labeled sections (the protocol of the third-party check).

    .venv/bin/python bench/typologies.py [--presets beam-slab box-2cell ...] [--random 10]
        [--seed 0] [--spacing 0.1] [--incomplete 0.7] [--origins 0 0.5] [--work DIR]

For every type preset (default: every family type of ``bridgetwin.synth.family``) and
``--random`` bridges drawn from the whole family (``bridgetwin synth random --seed N`` for
N = seed .. seed + random - 1), the bench

1. synthesizes the bridge and its scan (``synthesize`` + ``write_synth``, as
   ``bridgetwin synth`` does) at ``--spacing`` metres: 0.1 m keeps a bridge's run to a
   minute or two on two cores (the paper's 5 cm scans hold four times the points);
2. segments the scan with the bridge's design templates (``segment_files`` with
   ``--uncertain accept``, the CLI defaults) and evaluates it (``evaluate_files``);
3. derives templates from three labeled sections (and records the share of each class's
   points within the estimated axis, ``axis_coverage``): with the axis the first segmentation
   estimated (its ``axis.csv``), it picks from the truth labels the station with most pier
   points, the one with most back-wall and wing-wall points (abutment points when there
   are none), and a span station with no pier or abutment point within 3 m (the one
   nearest the middle of the longest such stretch); runs ``derive_templates`` at each;
   drops ground and vegetation templates; writes the rest into one folder under unique
   names (``<station kind>_<template name>``);
4. segments and evaluates again with the derived templates.

With ``--origins 0 0.25 0.5 0.75`` each segmentation runs once per origin of the
cross-sections (``section.origin``: where their boundaries fall along the axis; a user's
axis starts wherever it starts). The table shows the first origin's figures; the JSON
keeps every origin's mIoU, Table 1 success and IoU per class under ``origins``, and the
summary the mIoU mean over origins and the spread (largest minus smallest) per bridge.

Each segmentation runs in a fresh process (its time and memory are its own). A crash is
recorded with the last line of its traceback and the bench goes on. Prints one table
(Table 1 success, mIoU, IoU per class, instances right = classes whose instances found
equal the true ones, axis covers = the class with the smallest share of points within the
estimated axis, segmentation time) and writes bench/results/typologies.json with every
figure (instances found / true per class among them).

With ``--incomplete R`` every element of every scan loses the share R of its points in
one contiguous run along its longest side (``incomplete_mode = "run"``), the labeled
sections and the truth included; the figures go to ``typologies-inc<R %>.json``, and
when ``typologies.json`` holds the complete scans' figures for the same bridges, the
table ends with the share of each bridge's complete mIoU that is kept.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
from rich.console import Console
from rich.table import Table

from bridgetwin.io.atomic import atomic_path

RESULTS = Path(__file__).resolve().parent / "results"

#: truth classes that mark a pier section and an abutment section (the protocol's words)
PIER_CLASSES = ("pier", "pier_cap")
WALL_CLASSES = ("back_wall", "wing_wall")
ABUTMENT_CLASSES = ("abutment", "back_wall", "wing_wall", "approach_slab")
DROPPED = ("ground", "vegetation")
SPAN_CLEARANCE = 3.0  # metres: no pier or abutment point this near the span station

RUN = r"""
import json, resource, sys, time
from bridgetwin.segment.config import MatchConfig, SectionConfig, SegmentConfig
from bridgetwin.segment.workflow import segment_files
from bridgetwin.evaluate.segmentation import evaluate_files
scan, templates, out, origin = sys.argv[1], sys.argv[2], sys.argv[3], float(sys.argv[4])
start = time.perf_counter()
config = SegmentConfig(section=SectionConfig(origin=origin), match=MatchConfig(uncertain="accept"))
result = segment_files(scan, templates, out, None, config)
total = time.perf_counter() - start
peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
report = evaluate_files(f"{out}/labeled.laz", scan).to_dict()
print(json.dumps({"points": len(result.cloud), "steps_s": result.timings, "total_s": total,
                  "peak_mb": peak, "report": report}))
"""


def synth(name: str, seed: int, spacing: float, folder: Path, incomplete: float = 0.0) -> dict:
    """Write bridge ``name`` (a preset, or ``random`` with ``seed``) unless it is there;
    ``incomplete`` > 0 takes that share off every element in one run."""
    from bridgetwin.synth.family import ontology_keys
    from bridgetwin.synth.output import read_truth, write_synth
    from bridgetwin.synth.run import synthesize

    if not (folder / "scan.laz").is_file():
        start = time.perf_counter()
        options: dict = {"spacing": spacing}
        if incomplete > 0:
            elements = tuple(sorted(set(ontology_keys()) - set(DROPPED)))
            options |= {"incomplete": incomplete, "incomplete_classes": elements, "incomplete_mode": "run"}
        made = synthesize(name, [], options, seed)
        write_synth(made.bridge, folder, made.cloud, made.templates)
        (folder / "synth_s.txt").write_text(f"{time.perf_counter() - start:.3f}")
    truth = read_truth(folder)
    return {"synth_s": float((folder / "synth_s.txt").read_text()) if (folder / "synth_s.txt").is_file() else None,
            "axis_length_m": truth["axis_length"],
            "instances": truth["instances"], "points": truth.get("points"),
            "types": {k: truth["params"][k]["type"] for k in ("deck", "pier", "barrier") if isinstance(truth["params"].get(k), dict)}}


def segment(scan: Path, templates: Path, out: Path, origin: float = 0.0) -> dict:
    """Segment (sections from ``origin``) and evaluate in a fresh process; {"error": ...}
    if it fails. The figures are kept in ``out/figures.json`` and reused by a later run
    (delete the folder to redo)."""
    kept = out / "figures.json"
    if kept.is_file():
        return json.loads(kept.read_text())
    done = subprocess.run([sys.executable, "-c", RUN, str(scan), str(templates), str(out), repr(origin)],
                          capture_output=True, text=True)
    if done.returncode != 0:
        lines = done.stderr.strip().splitlines()
        return {"error": lines[-1] if lines else f"exit {done.returncode}", "traceback": lines[-12:]}
    figures = json.loads(done.stdout.strip().splitlines()[-1])
    kept.write_text(json.dumps(figures))
    return figures


def choose_stations(s: np.ndarray, names: np.ndarray, length: float, thickness: float = 1.0) -> dict[str, float]:
    """The protocol's three stations from truth labels.

    s : (N,) station of every point on the estimated axis, metres
    names : (N,) truth class name of every point
    Returns {"pier": s, "abutment": s, "span": s} (a kind is missing when the bridge has
    no such section, e.g. a single span has no pier).
    """
    centres = np.arange(0.0, length + 1e-9, 0.5)
    order = np.argsort(s)
    s_sorted = s[order]

    def counts(classes) -> np.ndarray:
        mine = np.sort(s[np.isin(names, classes)])
        return np.searchsorted(mine, centres + thickness / 2) - np.searchsorted(mine, centres - thickness / 2)

    chosen: dict[str, float] = {}
    pier = counts(PIER_CLASSES)
    if pier.max() > 0:
        chosen["pier"] = float(centres[int(np.argmax(pier))])
    walls = counts(WALL_CLASSES)
    if walls.max() == 0:
        walls = counts(("abutment",))
    if walls.max() > 0:
        chosen["abutment"] = float(centres[int(np.argmax(walls))])
    busy = np.sort(s[np.isin(names, (*PIER_CLASSES, *ABUTMENT_CLASSES))])
    reach = SPAN_CLEARANCE + thickness / 2
    near = np.searchsorted(busy, centres + reach) - np.searchsorted(busy, centres - reach)
    occupied = np.searchsorted(s_sorted, centres + thickness / 2) - np.searchsorted(s_sorted, centres - thickness / 2)
    free = (near == 0) & (occupied > 0)
    if free.any():
        # the middle of the longest run of free candidates
        edges = np.diff(np.concatenate([[0], free.astype(np.int8), [0]]))
        starts, stops = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
        k = int(np.argmax(stops - starts))
        chosen["span"] = float(centres[(starts[k] + stops[k] - 1) // 2])
    return chosen


def derive(scan: Path, axis_csv: Path, folder: Path) -> dict:
    """Templates from three labeled sections into ``folder``; returns the stations and
    the template names (or {"error": ...})."""
    from bridgetwin.axis.estimate import AxisConfig, estimate_axis
    from bridgetwin.axis.frame import axis_frame
    from bridgetwin.axis.read import read_alignment
    from bridgetwin.core.errors import BridgetwinError
    from bridgetwin.core.types import Alignment
    from bridgetwin.io import read_cloud
    from bridgetwin.io.templates import write_template
    from bridgetwin.segment.templates import DeriveConfig, derive_templates

    cloud = read_cloud(scan)
    if axis_csv.is_file():
        alignment = read_alignment(axis_csv)
    else:  # the design run crashed before writing its axis: estimate it the same way
        alignment = Alignment(np.round(estimate_axis(cloud, AxisConfig()).points, 4))
    frame = axis_frame(alignment)
    s = frame.to_sth(cloud.xyz)[:, 0]
    lookup = np.array([cloud.classes.get(k, "unlabeled") for k in range(256)], dtype=object)
    names = lookup[cloud.label.astype(np.int64)]
    stations = choose_stations(s, names, frame.length)
    # how much of each element class lies within the estimated axis (sections exist there)
    within = (s >= 0) & (s <= frame.length)
    coverage = {str(c): float(within[names == c].mean()) for c in np.unique(names)
                if c not in (*DROPPED, "unlabeled")}
    written, errors = [], {}
    for kind, station in stations.items():
        try:
            templates = derive_templates(cloud, alignment, station, DeriveConfig())
        except BridgetwinError as error:
            errors[kind] = str(error)
            continue
        for template in templates:
            if template.class_name in DROPPED:
                continue
            unique = replace(template, name=f"{kind}_{template.name}")
            write_template(unique, folder)
            written.append(unique.name)
    if not written:
        return {"error": f"no templates derived: {errors}", "stations": stations, "axis_coverage": coverage}
    return {"stations": stations, "templates": written, "errors": errors, "axis_coverage": coverage,
            "axis_length_m": frame.length}


def segment_at(scan: Path, templates: Path, out: Path, origins: tuple[float, ...]) -> dict:
    """:func:`segment` at the first origin, with every origin's figures under "origins"
    when there are more (the others in ``out-o<origin>``)."""
    first = segment(scan, templates, out, origins[0])
    if len(origins) < 2 or "error" in first:
        return first
    runs = {origins[0]: first}
    for origin in origins[1:]:
        runs[origin] = segment(scan, templates, out.with_name(f"{out.name}-o{origin:g}"), origin)
    first["origins"] = {f"{o:g}": {k: run["report"][k] for k in ("miou", "success_rate", "iou")}
                        if "report" in run else {"error": run.get("error")} for o, run in runs.items()}
    return first


def run_bridge(name: str, seed: int, spacing: float, work: Path, console: Console, incomplete: float = 0.0,
               origins: tuple[float, ...] = (0.0,)) -> dict:
    label = name if name != "random" else f"random-{seed}"
    folder = work / (label if incomplete == 0 else f"{label}-inc{100 * incomplete:.0f}")
    console.log(f"{label}: synth")
    result: dict = {"bridge": label, "seed": seed, **synth(name, seed, spacing, folder, incomplete)}
    console.log(f"{label}: segment with design templates")
    result["design"] = segment_at(folder / "scan.laz", folder / "templates", folder / "segment-design", origins)
    console.log(f"{label}: derive templates from three labeled sections")
    derived, record_path = folder / "templates-derived", folder / "derive.json"
    if not record_path.is_file():
        import shutil

        shutil.rmtree(derived, ignore_errors=True)
        record = derive(folder / "scan.laz", folder / "segment-design" / "axis.csv", derived)
        record_path.write_text(json.dumps(record))
    record = json.loads(record_path.read_text())
    result["derive"] = record
    if "error" in record:
        result["derived"] = {"error": record["error"]}
    else:
        console.log(f"{label}: segment with derived templates")
        result["derived"] = segment_at(folder / "scan.laz", derived, folder / "segment-derived", origins)
    return result


def _axis_cell(result: dict) -> str:
    coverage = result.get("derive", {}).get("axis_coverage")
    if not coverage:
        return ""
    worst = min(coverage, key=coverage.get)
    return f"{100 * coverage[worst]:.0f} {worst}" if coverage[worst] < 0.995 else "100"


def _row(result: dict, mode: str, classes: list[str]) -> list[str]:
    figures = result[mode]
    if "error" in figures:
        return [result["bridge"], mode, "crashed", "", *["" for _ in classes], "", "", figures["error"][:60]]
    report = figures["report"]
    iou = report["iou"]
    right = sum(1 for c, (found, true) in report["instances"].items() if found == true)
    cells = [f"{iou[c]:.2f}" if c in iou else "" for c in classes]
    return [result["bridge"], mode, f"{100 * report['success_rate']:.1f}", f"{report['miou']:.3f}", *cells,
            f"{right}/{len(report['instances'])}", _axis_cell(result), f"{figures['total_s']:.0f}"]


def table(results: list[dict]) -> Table:
    classes = sorted({c for r in results for m in ("design", "derived") if "report" in r.get(m, {})
                      for c in r[m]["report"]["iou"]})
    t = Table(title="segmentation across bridge types: design templates vs three labeled sections")
    for column in ("bridge", "templates", "Table 1 %", "mIoU", *classes, "instances right", "axis covers %", "time s"):
        t.add_column(column, justify="left" if column in ("bridge", "templates") else "right")
    for result in results:
        for mode in ("design", "derived"):
            t.add_row(*_row(result, mode, classes))
    return t


def summary(results: list[dict]) -> dict:
    out = {}
    for mode in ("design", "derived"):
        ok = [r[mode]["report"] for r in results if "report" in r.get(mode, {})]
        if ok:
            out[mode] = {"bridges": len(ok), "crashed": len(results) - len(ok),
                         "miou_mean": float(np.mean([r["miou"] for r in ok])),
                         "miou_min": float(np.min([r["miou"] for r in ok])),
                         "success_mean": float(np.mean([r["success_rate"] for r in ok]))}
        runs = [[o["miou"] for o in r[mode]["origins"].values() if "miou" in o]
                for r in results if "origins" in r.get(mode, {})]
        if runs:
            out[mode] |= {"miou_origins_mean": float(np.mean([np.mean(m) for m in runs])),
                          "miou_origins_spread_mean": float(np.mean([np.ptp(m) for m in runs])),
                          "miou_origins_spread_max": float(np.max([np.ptp(m) for m in runs]))}
    return out


def kept_table(incomplete: list[dict], complete: list[dict], share: float) -> Table:
    """The share of each bridge's mIoU on its complete scan kept on the incomplete one."""
    before = {r["bridge"]: r for r in complete}
    t = Table(title=f"mIoU kept with {100 * share:.0f} % of every element missing (incomplete / complete)")
    for column in ("bridge", "design kept %", "derived kept %"):
        t.add_column(column, justify="left" if column == "bridge" else "right")
    for result in incomplete:
        cells = []
        for mode in ("design", "derived"):
            now, then = result.get(mode, {}).get("report"), before.get(result["bridge"], {}).get(mode, {}).get("report")
            cells.append(f"{100 * now['miou'] / then['miou']:.0f}" if now and then and then["miou"] > 0 else "")
        t.add_row(result["bridge"], *cells)
    return t


def main() -> None:
    from bridgetwin.synth.family import FAMILY_PRESETS

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--presets", nargs="*", default=list(FAMILY_PRESETS))
    parser.add_argument("--random", type=int, default=10, help="random bridges from the family")
    parser.add_argument("--seed", type=int, default=0, help="first random seed; presets use it for the scan")
    parser.add_argument("--spacing", type=float, default=0.1, help="scan point spacing, metres")
    parser.add_argument("--incomplete", type=float, default=0.0,
                        help="share of every element's points removed in one run, 0..1 (e.g. 0.7)")
    parser.add_argument("--origins", type=float, nargs="+", default=[0.0],
                        help="section origins (section.origin, metres) to segment at, the first one in the table")
    parser.add_argument("--work", type=Path, default=Path("/tmp/bridgetwin-bench-typologies"))
    args = parser.parse_args()
    if not 0.0 <= args.incomplete < 1.0:
        parser.error(f"--incomplete must be in [0, 1), got {args.incomplete}")
    console = Console(width=max(Console().width, 200))  # one wide table, also into a file
    bridges = [(name, args.seed) for name in args.presets]
    bridges += [("random", args.seed + k) for k in range(args.random)]
    results = []
    RESULTS.mkdir(exist_ok=True)
    out = RESULTS / ("typologies.json" if args.incomplete == 0 else f"typologies-inc{100 * args.incomplete:.0f}.json")
    for name, seed in bridges:
        start = time.perf_counter()
        result = run_bridge(name, seed, args.spacing, args.work, console, args.incomplete, tuple(args.origins))
        result["wall_s"] = time.perf_counter() - start
        results.append(result)
        with atomic_path(out) as tmp:  # after every bridge, so a stopped run keeps its figures
            tmp.write_text(json.dumps({"spacing": args.spacing, "seed": args.seed, "incomplete": args.incomplete,
                                       "summary": summary(results), "results": results}, indent=1))
    console.print(table(results))
    if args.incomplete > 0 and (RESULTS / "typologies.json").is_file():
        console.print(kept_table(results, json.loads((RESULTS / "typologies.json").read_text())["results"],
                                 args.incomplete))
    for mode, f in summary(results).items():
        console.print(f"{mode}: mIoU mean {f['miou_mean']:.3f} (min {f['miou_min']:.3f}), Table 1 success "
                      f"{100 * f['success_mean']:.1f} %, {f['bridges']} bridges, {f['crashed']} crashed")
        if "miou_origins_mean" in f:
            console.print(f"{mode}: over {len(args.origins)} section origins, mIoU mean {f['miou_origins_mean']:.3f}, "
                          f"spread per bridge mean {f['miou_origins_spread_mean']:.3f} "
                          f"(max {f['miou_origins_spread_max']:.3f})")
    console.print(f"wrote {out}")


if __name__ == "__main__":
    main()
