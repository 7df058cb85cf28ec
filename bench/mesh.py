"""Mesh benchmark: partition, sweep and the Open3D baselines on synthetic bridges.

For each preset and incompleteness, a scan is simulated, labels are either the true ones
or those of template matching, every element instance is meshed with each method and
compared with the true element: watertight share, mean deviation from the points to the
mesh, volume error (elements at least half seen) and time. One row per class x method.

    .venv/bin/python bench/mesh.py --presets demo,curved-350 --incomplete 0,0.4,0.6 \
        --labels truth,segmented --methods partition,sweep,alpha,bpa,poisson

``--methods auto`` meshes each instance as ``bridgetwin mesh --method auto`` would (sweep
along the axis for prismatic classes, sweep across it for abutments, partition for the
others): the figure for the time target. Volume errors are given against the whole true
element and against its part above the ground surface (the truth clipped by the terrain,
:func:`bridgetwin.evaluate.mesh.volume_above_ground`: buried foundations are never seen).
With segmented labels each instance's sweep template is the one segment names in its
``instances.json`` records, as ``bridgetwin mesh`` takes it from a segment folder.
"""

from __future__ import annotations

import argparse
import json
import time
from collections import defaultdict
from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree

from bridgetwin.evaluate.mesh import evaluate_mesh, volume_above_ground
from bridgetwin.io.atomic import atomic_path
from bridgetwin.mesh.config import ACROSS_CLASSES, SWEEP_CLASSES, DesignConfig, MeshConfig
from bridgetwin.mesh.design import placed_points
from bridgetwin.mesh.partition import split_components
from bridgetwin.mesh.robust import estimate_spacing
from bridgetwin.mesh.objects import (
    SweepHint,
    hints_from_templates,
    instances,
    mesh_instance,
    terrain_points,
)

PLANAR = {"pier", "bearing", "road_divider"}  # only planar faces (paper, section 5.2)

#: points per instance used for point-to-mesh distances
DEVIATION_SAMPLE = 20000


def seen_share(truth, points: np.ndarray, reach: float = 0.06, sample: int = 4000) -> float:
    """Share of the true surface within ``reach`` metres of a scanned point."""
    import trimesh

    surface, _ = trimesh.sample.sample_surface(truth.to_trimesh(), sample, seed=0)
    if len(points) == 0:
        return 0.0
    distance, _ = cKDTree(points).query(surface, workers=-1)
    return float((distance <= reach).mean())


def scanned(preset: str, incomplete: float):
    """The bridge of ``preset`` (a box-girder preset or a type of the family) and its scan,
    with the preset's scan options as ``bridgetwin synth`` makes it (a box-girder preset
    as this benchmark always scanned it)."""
    from bridgetwin.synth.bridge import build_bridge
    from bridgetwin.synth.params import PRESETS
    from bridgetwin.synth.run import synthesize
    from bridgetwin.synth.scan import ScanConfig, simulate_scan

    if preset in PRESETS:
        bridge = build_bridge(PRESETS[preset])
        return bridge, simulate_scan(bridge, ScanConfig(incomplete=incomplete))
    made = synthesize(preset, scan_options={"incomplete": incomplete}, scan=True)
    return made.bridge, made.cloud


def segmented(bridge, cloud, templates, estimate_axis: bool = False):
    """The cloud labeled by template matching, its ``instances.json`` records and the
    axis frame segment used: the design axis, or (``estimate_axis``, as the pipeline
    does without an axis file) the one it estimates from the cloud."""
    from bridgetwin.axis.frame import axis_frame
    from bridgetwin.segment.config import MatchConfig, SegmentConfig
    from bridgetwin.segment.folder import instance_records
    from bridgetwin.segment.objects import segment_cloud

    config = SegmentConfig(match=MatchConfig(uncertain="accept"))  # the demo project's policy
    result = segment_cloud(cloud, templates, None if estimate_axis else bridge.alignment, config, decisions=None)
    return result.cloud, instance_records(result), axis_frame(result.alignment)


def truth_of(cloud_true, members: np.ndarray, class_name: str) -> str | None:
    """The true element most of an instance's points belong to."""
    label = cloud_true.label[members]
    ids = [k for k, v in cloud_true.classes.items() if v == class_name]
    own = members[np.isin(label, ids)]
    if len(own) == 0:
        return None
    numbers, counts = np.unique(cloud_true.instance[own], return_counts=True)
    return f"{class_name}_{int(numbers[np.argmax(counts)])}"


def from_folder(preset: str, folder: str):
    """A synth folder made before (``bridgetwin synth PRESET -o DIR`` with its defaults) and
    a segment folder of its scan: the bridge (rebuilt without a scan), the scan with its
    true labels, the segmented cloud with the true labels of its points (those of the
    nearest scan point: segment may have prepared the cloud), the segment's instance
    records and its axis frame. ``folder`` holds ``{preset}`` (e.g.
    ``/tmp/typo3/{preset}/segment-design``); the scan is ``scan.laz`` beside it."""
    from dataclasses import replace

    from bridgetwin.axis.frame import axis_frame
    from bridgetwin.io.axis import read_axis_csv
    from bridgetwin.io.registry import read_cloud
    from bridgetwin.synth.run import synthesize

    seg = Path(folder.format(preset=preset))
    bridge = synthesize(preset, scan=False).bridge
    scan = read_cloud(seg.parent / "scan.laz")
    work = read_cloud(seg / "labeled.laz")
    _, nearest = cKDTree(scan.xyz).query(work.xyz, workers=-1)
    cloud = replace(scan, xyz=work.xyz, label=scan.label[nearest], instance=scan.instance[nearest],
                    intensity=None, rgb=None, normals=None)
    made = json.loads((seg / "instances.json").read_text())
    return bridge, cloud, work, made, axis_frame(read_axis_csv(seg / "axis.csv"))


def run_case(preset, incomplete, label_kind, methods, config, rows, details, template_pixel=0.10,
             segment_folder=None, classes=None):
    from bridgetwin.synth.templates import design_templates

    start = time.perf_counter()
    made = None
    if label_kind == "cached":  # segmented before, read from its folder
        if incomplete:
            raise SystemExit("--labels cached: the synth folders hold complete scans; use --incomplete 0")
        bridge, cloud, work, made, axis = from_folder(preset, segment_folder)
    else:
        bridge, cloud = scanned(preset, incomplete)
        axis = bridge.frame()
    templates = design_templates(bridge, template_pixel)
    print(f"# {preset} incomplete={incomplete} labels={label_kind}: scan {time.perf_counter() - start:.0f} s, "
          f"{len(cloud)} points", flush=True)
    if label_kind == "truth":
        work = cloud
    elif label_kind != "cached":  # "segmented": design axis; "pipeline": the axis segment estimates
        work, made, axis = segmented(bridge, cloud, templates, estimate_axis=label_kind == "pipeline")
    truth = {e.name: e for e in bridge.elements}
    found = [f for f in instances(work) if classes is None or f[0] in classes]
    hints = hints_from_templates(work, templates, axis, made)
    ground = terrain_points(work)
    for method in methods:
        total = 0.0
        for name, number, members in found:
            hint = hints.get(f"{name}_{number}", SweepHint())
            if method == "sweep" and name not in SWEEP_CLASSES | ACROSS_CLASSES:
                continue
            xyz = work.xyz[members]
            true_name = f"{name}_{number}" if label_kind == "truth" else truth_of(cloud, members, name)
            true_mesh = truth.get(true_name)
            # "auto" as `bridgetwin mesh` runs it (a small element placed as its design solid)
            result = mesh_instance(xyz, name, number, method, axis, hint, config, ground)
            total += result.seconds
            record = {"preset": preset, "incomplete": incomplete, "labels": label_kind, "class": name,
                      "instance": number, "method": result.method, "requested": method,
                      "points": len(xyz), "seconds": result.seconds,
                      "error": result.error, "components": result.params.get("components"),
                      "dropped": result.params.get("dropped"), "profile": result.params.get("profile"),
                      "template": result.params.get("template"),
                      "completion": result.params.get("completion"), "surface": result.params.get("surface"),
                      "ground": result.params.get("ground"),
                      "warnings": list(result.warnings)}
            if result.ok:
                m = evaluate_mesh(result.mesh, xyz, None, result.method, result.seconds, DEVIATION_SAMPLE)
                record.update(watertight=m.watertight, mean_deviation=m.mean_deviation,
                              p95_deviation=m.p95_deviation, volume=m.volume)
                record["mean_deviation_kept"] = m.mean_deviation
                if result.params.get("stray_points"):  # a design solid's points, without the strays
                    kept = placed_points(axis.to_sth(xyz)[:, 0], result.params)
                    record["mean_deviation_kept"] = evaluate_mesh(
                        result.mesh, xyz[kept], None, result.method, result.seconds, DEVIATION_SAMPLE
                    ).mean_deviation
                if result.params.get("dropped"):  # the same points without the specks left out
                    kept = np.concatenate(split_components(xyz, estimate_spacing(xyz, config.clean.spacing_sample), config)[0])
                    record["mean_deviation_kept"] = evaluate_mesh(
                        result.mesh, xyz[kept], None, result.method, result.seconds, DEVIATION_SAMPLE
                    ).mean_deviation
            else:
                record.update(watertight=False, mean_deviation=None, p95_deviation=None, volume=None,
                              mean_deviation_kept=None)
            if true_mesh is not None:
                tv = abs(float(true_mesh.to_trimesh().volume))
                record["true_volume"] = tv
                record["seen"] = seen_share(true_mesh, xyz)
                record["volume_error"] = None if record["volume"] is None else (record["volume"] - tv) / tv
                above = volume_above_ground(true_mesh, bridge.terrain)
                record["true_volume_above_ground"] = above
                record["volume_error_above_ground"] = (
                    None if record["volume"] is None or above <= 0 else (record["volume"] - above) / above
                )
            details.append(record)
        print(f"  {method}: {total:.1f} s for {len(found)} instances", flush=True)
        rows.append({"preset": preset, "incomplete": incomplete, "labels": label_kind, "method": method,
                     "seconds_all": total})


def summarise(details):
    groups = defaultdict(list)
    for r in details:
        groups[(r["preset"], r["incomplete"], r["labels"], r["class"], r["method"])].append(r)
    table = []
    for key, items in sorted(groups.items()):
        dev = [r["mean_deviation"] for r in items if r["mean_deviation"] is not None]
        p95 = [r["p95_deviation"] for r in items if r.get("p95_deviation") is not None]
        signed = [r["volume_error"] for r in items if r.get("volume_error") is not None]
        signed_above = [r["volume_error_above_ground"] for r in items
                        if r.get("volume_error_above_ground") is not None]
        half = [abs(r["volume_error"]) for r in items if r.get("volume_error") is not None and r.get("seen", 0) >= 0.5]
        above = [abs(r["volume_error_above_ground"]) for r in items
                 if r.get("volume_error_above_ground") is not None and r.get("seen", 0) >= 0.5]
        table.append({
            "preset": key[0], "incomplete": key[1], "labels": key[2], "class": key[3], "method": key[4],
            "n": len(items), "watertight": float(np.mean([r["watertight"] for r in items])),
            "mean_deviation": float(np.mean(dev)) if dev else None,
            "p95_deviation": float(np.mean(p95)) if p95 else None,
            "volume_error": float(np.mean(signed)) if signed else None,
            "volume_error_above_ground": float(np.mean(signed_above)) if signed_above else None,
            "volume_error_half_seen": float(np.mean(half)) if half else None,
            "volume_error_above_ground_half_seen": float(np.mean(above)) if above else None,
            "half_seen": len(half), "seconds": float(sum(r["seconds"] for r in items)),
            "surface_from_points": float(np.mean([r["surface"]["points"] for r in items if r.get("surface")]))
            if any(r.get("surface") for r in items) else None,
            "surface_from_design": float(np.mean([r["surface"]["design"] for r in items if r.get("surface")]))
            if any(r.get("surface") for r in items) else None,
            "failed": [f"{r['class']}_{r['instance']}: {r['error']}" for r in items if r["error"]],
        })
    return table


def _cell(value, scale: float = 100.0, digits: int = 1) -> str:
    return "" if value is None else f"{scale * value:.{digits}f}"


def print_table(table):
    """One row per case x class x method: instances, watertight %, mean and p95 deviation
    (cm, mean over instances), signed mean volume error against the whole true element
    (dV) and against its part above the ground (dVa), % over every instance with a truth,
    then the mean |error| of each over the instances at least half seen, and seconds."""
    print(f"{'preset':11s} {'inc':>4s} {'labels':9s} {'class':13s} {'method':9s} {'n':>3s} {'wt%':>5s} "
          f"{'dev cm':>7s} {'p95 cm':>7s} {'dV%':>7s} {'dVa%':>7s} {'|dV|%':>7s} {'|dVa|%':>7s} {'half':>4s} {'s':>6s}")
    for r in table:
        print(f"{r['preset']:11s} {r['incomplete']:4.1f} {r['labels']:9s} {r['class']:13s} {r['method']:9s} "
              f"{r['n']:3d} {100 * r['watertight']:5.0f} {_cell(r['mean_deviation'], digits=2):>7s} "
              f"{_cell(r['p95_deviation'], digits=2):>7s} {_cell(r['volume_error']):>7s} "
              f"{_cell(r['volume_error_above_ground']):>7s} {_cell(r['volume_error_half_seen']):>7s} "
              f"{_cell(r['volume_error_above_ground_half_seen']):>7s} {r['half_seen']:4d} {r['seconds']:6.1f}")


def print_markdown(details):
    """One markdown table per preset and incompleteness, over the ``auto`` meshes (as
    ``bridgetwin mesh`` makes them): a row per class, the figures of each label kind side
    by side: instances, signed mean volume error against the true part above the ground
    and against the whole element (%), mean and p95 deviation (cm, mean over instances),
    watertight share (%)."""
    rows = auto_rows(details)
    cases = sorted({(r["preset"], r["incomplete"]) for r in rows})
    order = ["truth", "segmented", "pipeline", "cached"]
    kinds = sorted({r["labels"] for r in rows}, key=order.index)

    def mean(values):
        values = [v for v in values if v is not None]
        return float(np.mean(values)) if values else None

    for preset, inc in cases:
        print(f"\n{preset}, incompleteness {inc:.1f}\n")
        head = " | ".join(f"{k}: n, dVa %, dV %, dev cm, p95 cm, wt %" for k in kinds)
        print(f"| class | {head} |")
        print("|---|" + "---|" * len(kinds))
        classes = sorted({r["class"] for r in rows if (r["preset"], r["incomplete"]) == (preset, inc)})
        for name in classes:
            cells = []
            for kind in kinds:
                own = [r for r in rows if (r["preset"], r["incomplete"], r["labels"], r["class"]) ==
                       (preset, inc, kind, name)]
                if not own:
                    cells.append("-")
                    continue
                cells.append(
                    f"{len(own)}, {_cell(mean(r.get('volume_error_above_ground') for r in own))}, "
                    f"{_cell(mean(r.get('volume_error') for r in own))}, "
                    f"{_cell(mean(r['mean_deviation'] for r in own), digits=2)}, "
                    f"{_cell(mean(r['p95_deviation'] for r in own), digits=2)}, "
                    f"{100 * np.mean([r['watertight'] for r in own]):.0f}")
            print(f"| {name} | " + " | ".join(cells) + " |")


def auto_rows(rows):
    """The rows of ``--methods auto`` when it was run; else sweep for the classes auto
    sweeps (along or across the axis) and partition for the others."""
    if any(r.get("requested") == "auto" for r in rows):
        return [r for r in rows if r.get("requested") == "auto"]
    swept = SWEEP_CLASSES | ACROSS_CLASSES
    return [r for r in rows if r.get("requested", r["method"]) == "sweep"
            or (r.get("requested", r["method"]) == "partition" and r["class"] not in swept)]


def overall(details):
    """Targets over the partition/sweep (auto) meshes with true labels."""
    out = {}
    for (preset, inc, labels), _ in sorted({(r["preset"], r["incomplete"], r["labels"]): 0 for r in details}.items()):
        case = [r for r in details if r["preset"] == preset and r["incomplete"] == inc and r["labels"] == labels]
        auto = auto_rows(case)
        if not auto:
            continue
        dev = [r["mean_deviation"] for r in auto if r["mean_deviation"] is not None]
        planar = [r["mean_deviation"] for r in auto if r["mean_deviation"] is not None and r["class"] in PLANAR]
        kept = [r["mean_deviation_kept"] for r in auto if r.get("mean_deviation_kept") is not None]
        kept_planar = [r["mean_deviation_kept"] for r in auto
                       if r.get("mean_deviation_kept") is not None and r["class"] in PLANAR]
        half = [abs(r["volume_error"]) for r in auto if r.get("volume_error") is not None and r.get("seen", 0) >= 0.5]
        above = [abs(r["volume_error_above_ground"]) for r in auto
                 if r.get("volume_error_above_ground") is not None and r.get("seen", 0) >= 0.5]
        half_dev = [r["mean_deviation"] for r in auto
                    if r["mean_deviation"] is not None and r.get("seen", 0) >= 0.5]
        out[f"{preset} {inc} {labels}"] = {
            "watertight": float(np.mean([r["watertight"] for r in auto])),
            "mean_deviation_max_half_seen": float(np.max(half_dev)) if half_dev else None,
            "elements_half_seen_within_1cm": float(np.mean(np.array(half_dev) <= 0.01)) if half_dev else None,
            "volume_within_5pct_above_ground_all": float(np.mean(np.array(
                [abs(r["volume_error_above_ground"]) for r in auto if r.get("volume_error_above_ground") is not None])
                <= 0.05)),
            "mean_deviation_all": float(np.mean(dev)) if dev else None,
            "mean_deviation_planar": float(np.mean(planar)) if planar else None,
            # without the points the mesh left out as isolated specks (labeling errors)
            "mean_deviation_all_kept": float(np.mean(kept)) if kept else None,
            "mean_deviation_planar_kept": float(np.mean(kept_planar)) if kept_planar else None,
            "points_dropped": int(sum(r.get("dropped") or 0 for r in auto)),
            "volume_within_5pct_half_seen": float(np.mean(np.array(half) <= 0.05)) if half else None,
            "volume_within_5pct_above_ground_half_seen": float(np.mean(np.array(above) <= 0.05)) if above else None,
            "half_seen_instances": len(half),
            "seconds_auto": float(sum(r["seconds"] for r in auto)),
        }
    return out


def print_instances(details):
    """One row per instance of the ``auto`` meshes: volume error against the true volume
    above the ground and the whole one, mean and p95 deviation, surface shares."""
    print(f"{'case':28s} {'instance':16s} {'method':9s} {'seen':>5s} {'dVa%':>7s} {'dV%':>7s} {'dev cm':>7s} "
          f"{'p95 cm':>7s} {'pts%':>5s} {'des%':>5s} {'wt':>3s} completion")
    for r in auto_rows(details):
        case = f"{r['preset']} {r['incomplete']:.1f} {r['labels']}"
        surface = r.get("surface") or {}
        completion = r.get("completion") or {}
        print(f"{case:28s} {r['class'] + '_' + str(r['instance']):16s} {r['method']:9s} {_cell(r.get('seen'), digits=0):>5s} "
              f"{_cell(r.get('volume_error_above_ground')):>7s} {_cell(r.get('volume_error')):>7s} "
              f"{_cell(r['mean_deviation'], digits=2):>7s} {_cell(r['p95_deviation'], digits=2):>7s} "
              f"{_cell(surface.get('points'), digits=0):>5s} {_cell(surface.get('design'), digits=0):>5s} "
              f"{'y' if r['watertight'] else 'n':>3s} {completion.get('status', '')}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--presets", default="demo,curved-350")
    parser.add_argument("--incomplete", default="0,0.4,0.6")
    parser.add_argument("--labels", default="truth,segmented",
                        help="truth, segmented (on the design axis), pipeline (segmented on the "
                             "axis segment estimates, as `bridgetwin demo` runs) and/or cached (segmented "
                             "before: --segment-folder)")
    parser.add_argument("--methods", default="partition,sweep,alpha,bpa,poisson")
    parser.add_argument("--classes", default=None, help="comma-separated classes to mesh (default: all)")
    parser.add_argument("--segment-folder", default="/tmp/typo3/{preset}/segment-design",
                        help="with --labels cached: the segment folder of each preset's synth folder "
                             "({preset} is replaced), its scan.laz beside it")
    parser.add_argument("--template-pixel", type=float, default=0.10,
                        help="pixel size of the design templates, metres (segmentation and sweep)")
    parser.add_argument("--hull-small", action="store_true",
                        help="mesh small elements (bearings) from their points instead of placing their design solid")
    parser.add_argument("--no-completion", action="store_true",
                        help="sweep templates as matched, without registering them onto the points")
    parser.add_argument("--out", default="bench/results/mesh.json")
    args = parser.parse_args()
    config = MeshConfig(design=DesignConfig(small_from_design=not args.hull_small,
                                       complete_from_design=not args.no_completion))
    rows, details = [], []
    for preset in args.presets.split(","):
        for incomplete in (float(v) for v in args.incomplete.split(",")):
            for labels in args.labels.split(","):
                run_case(preset, incomplete, labels, args.methods.split(","), config, rows, details,
                         args.template_pixel, args.segment_folder,
                         None if args.classes is None else set(args.classes.split(",")))
    table = summarise(details)
    print_table(table)
    print_markdown(details)
    print_instances(details)
    targets = overall(details)
    print(json.dumps(targets, indent=2))
    with atomic_path(Path(args.out)) as tmp:
        tmp.write_text(json.dumps({"rows": table, "targets": targets, "runs": rows, "instances": details}, indent=2))


if __name__ == "__main__":
    main()
