"""Synthetic truth before and after a change: element meshes, scan labels and templates of
every preset, built by two versions of the code and compared.

    .venv/bin/python bench/synth_truth.py --before REV [--after REV] [--presets demo skewed]
        [--samples 4000] [--scan-samples 20000] [--control demo curved-350 skewed]
    .venv/bin/python bench/synth_truth.py --show      # the tables of the last run again

Each side runs ``bridgetwin synth``'s own ``synthesize`` (bridge, design templates and the
preset's simulated scan, seed 0) in a separate interpreter on the ``src`` of one git
revision (``git archive`` into a temporary folder); without ``--after`` the working tree's
``src``. The sides are then compared:

- meshes, per element instance: vertex and face counts, whether the vertex and face arrays
  are byte-identical, whether the triangles are the same set (vertices matched within
  1e-7 m, faces compared as oriented triangles), the relative volume difference, the
  largest vertex-to-vertex distance, and a Hausdorff distance on ``--samples`` surface
  samples each way (``trimesh.proximity.closest_point``);
- the scan: whether points, labels and instances are byte-identical; if not, the point
  counts per class, and for ``--scan-samples`` points of each side how much farther the
  point is from the *other* side's mesh of the element it is labelled with than from its
  own side's (zero: the other side would give the point the same label); whether the
  scanner stations are the same, and how many plants the scan sees;
- a control for the ``--control`` presets: the reference bridge scanned again with each
  mesh's faces in reverse order (the same triangles), to show what the order of the faces
  alone does to a scan (surface samples are drawn face by face from one generator);
- templates: pixels that differ per template image and mask.

Prints two tables and writes bench/results/synth_truth.json.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import subprocess
import sys
import tarfile
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
RESULTS = ROOT / "bench" / "results"
DEFAULT_PRESETS = ["demo", "curved-350", "skewed", "beam-slab", "box-2cell", "slab-wall", "composite-curved",
                   "box-column", "beam-slab-check", "box-2cell-check"]


# --- one side: build and dump ------------------------------------------------------------


def _digest(*arrays: np.ndarray) -> str:
    h = hashlib.sha256()
    for a in arrays:
        h.update(np.ascontiguousarray(a).tobytes())
    return h.hexdigest()[:16]


def _scan_figures(cloud, stations) -> dict:
    label = np.asarray(cloud.label)
    instance = np.zeros(len(cloud), np.int32) if cloud.instance is None else np.asarray(cloud.instance)
    names, counts = np.unique(label, return_counts=True)
    vegetation = [k for k, v in cloud.classes.items() if v == "vegetation"]
    return {
        "points": len(cloud),
        "xyz": _digest(cloud.xyz),
        "label": _digest(label),
        "instance": _digest(instance),
        "per_class": {cloud.classes[int(c)]: int(n) for c, n in zip(names, counts)},
        "classes": {str(k): v for k, v in cloud.classes.items()},
        "stations": [len(stations), _digest(stations)],
        "plants_seen": int(len(np.unique(instance[np.isin(label, vegetation)]))),
    }


def dump(presets: list[str], out: Path, scan_samples: int, control: list[str]) -> None:
    """Build every preset with the ``bridgetwin`` on the path; one npz and json each.
    For presets in ``control``, also scan the same bridge with every mesh's faces in
    reverse order: what the order of the same triangles alone does to the scan."""
    from dataclasses import replace

    from bridgetwin.synth.run import synthesize
    from bridgetwin.synth.scan import scan_stations, simulate_scan

    for name in presets:
        start = time.perf_counter()
        synthetic = synthesize(name, seed=0)
        seconds = time.perf_counter() - start
        bridge, cloud = synthetic.bridge, synthetic.cloud
        arrays: dict[str, np.ndarray] = {}
        elements = []
        for k, e in enumerate([*bridge.elements, bridge.terrain]):
            arrays[f"v{k}"], arrays[f"f{k}"] = e.vertices, e.faces
            elements.append([e.class_name, int(e.instance)])
        label = np.asarray(cloud.label)
        instance = np.zeros(len(cloud), np.int32) if cloud.instance is None else np.asarray(cloud.instance)
        stations = scan_stations(bridge, synthetic.scan_config)
        pick = np.random.default_rng(1).choice(len(cloud), min(scan_samples, len(cloud)), replace=False)
        arrays["stations"] = stations
        arrays["scan_xyz"], arrays["scan_label"], arrays["scan_instance"] = cloud.xyz[pick], label[pick], instance[pick]
        for k, t in enumerate(synthetic.templates):
            arrays[f"timage{k}"], arrays[f"tmask{k}"] = t.image, t.mask
        meta = {
            "seconds": seconds,
            "elements": elements,
            "templates": [t.name for t in synthetic.templates],
            "scan": _scan_figures(cloud, stations),
        }
        if name in control:
            reordered = replace(bridge, elements=tuple(replace(e, faces=e.faces[::-1]) for e in bridge.elements))
            again = simulate_scan(reordered, synthetic.scan_config)
            meta["control"] = _scan_figures(again, scan_stations(reordered, synthetic.scan_config))
        np.savez(out / f"{name}.npz", **arrays)
        (out / f"{name}.json").write_text(json.dumps(meta))
        print(f"{name}: {seconds:.1f} s", flush=True)


def _export(rev: str, into: Path) -> Path:
    """The ``src`` folder of git revision ``rev``, unpacked under ``into``."""
    archive = into / "src.tar"
    subprocess.run(["git", "-C", str(ROOT), "archive", "--format=tar", "-o", str(archive), rev, "src"], check=True)
    with tarfile.open(archive) as tar:
        tar.extractall(into, filter="data")
    return into / "src"


def _run_side(src: Path, presets: list[str], out: Path, scan_samples: int, control: list[str]) -> None:
    out.mkdir(parents=True, exist_ok=True)
    env = {**os.environ, "PYTHONPATH": str(src)}
    command = [sys.executable, str(Path(__file__).resolve()), "--dump", str(out),
               "--scan-samples", str(scan_samples), "--presets", *presets, "--control", *control]
    subprocess.run(command, env=env, check=True)


# --- comparison --------------------------------------------------------------------------


def _trimesh(v, f):
    import trimesh

    return trimesh.Trimesh(v, f, process=False)


def _same_triangles(va, fa, vb, fb, tol: float = 1e-7) -> bool:
    """Whether two meshes have the same oriented triangles, whatever their order."""
    from scipy.spatial import cKDTree

    if len(va) != len(vb) or len(fa) != len(fb):
        return False
    d, j = cKDTree(va).query(vb)
    if d.max() > tol or len(np.unique(j)) != len(va):
        return False
    fb = j[fb]  # b's faces in a's vertex numbers

    def canonical(f):  # rotate each triangle to start at its smallest index, keep winding
        r = np.argmin(f, axis=1)
        f = np.stack([f[np.arange(len(f)), (r + k) % 3] for k in range(3)], axis=1)
        return f[np.lexsort(f.T[::-1])]

    return bool(np.array_equal(canonical(fa), canonical(fb)))


def compare_mesh(va, fa, vb, fb, samples: int) -> dict:
    """Figures for one element instance, meshes a (before) and b (after), CRS metres."""
    from scipy.spatial import cKDTree
    import trimesh

    centre = va.mean(axis=0)  # compare about a common centre, for precision in a CRS
    ma, mb = _trimesh(va - centre, fa), _trimesh(vb - centre, fb)
    identical = va.shape == vb.shape and fa.shape == fb.shape and np.array_equal(va, vb) and np.array_equal(fa, fb)
    vertex_gap = max(cKDTree(va).query(vb)[0].max(), cKDTree(vb).query(va)[0].max())
    hausdorff = 0.0
    if not identical:
        for m, other, seed in ((ma, mb, 0), (mb, ma, 1)):
            points, _ = trimesh.sample.sample_surface(m, samples, seed=seed)
            _, distance, _ = trimesh.proximity.closest_point(other, points)
            hausdorff = max(hausdorff, float(distance.max()))
    volume_a = ma.volume if ma.is_watertight else float("nan")
    volume_b = mb.volume if mb.is_watertight else float("nan")
    return {
        "vertices": [len(va), len(vb)],
        "faces": [len(fa), len(fb)],
        "identical": bool(identical),
        "same_triangles": bool(identical or _same_triangles(va, fa, vb, fb)),
        "volume": [volume_a, volume_b],
        "volume_rel_diff": abs(volume_b - volume_a) / abs(volume_a) if volume_a else float("nan"),
        "max_vertex_gap_m": float(vertex_gap),
        "hausdorff_m": hausdorff,
    }


def _scan_on_other(xyz, label, instance, classes, own, other) -> dict:
    """How much farther scan points (labelled class, instance) are from the *other*
    side's mesh of their element than from their own side's: ``own`` and ``other`` map
    (class, instance) to (V, F). The scan adds range noise, so the distance to the own
    mesh is not zero; the same surface gives the same distance. Points of classes without
    a mesh (vegetation, ground) are skipped."""
    import trimesh

    def distance(meshes, element, points):
        v, f = meshes[element]
        centre = v.mean(axis=0)
        return trimesh.proximity.closest_point(_trimesh(v - centre, f), points - centre)[1]

    gaps, skipped = [], 0
    for key in sorted(set(zip(label.tolist(), instance.tolist()))):
        pick = (label == key[0]) & (instance == key[1])
        element = (classes.get(key[0], ""), key[1])
        if element not in other:
            skipped += int(pick.sum())
            continue
        gaps.append(distance(other, element, xyz[pick]) - distance(own, element, xyz[pick]))
    d = np.abs(np.concatenate(gaps)) if gaps else np.zeros(0)
    return {
        "checked": int(len(d)),
        "skipped_clutter": skipped,
        "max_abs_gap_m": float(d.max()) if len(d) else 0.0,
        "over_1um": int((d > 1e-6).sum()),
    }


def compare_preset(name: str, before: Path, after: Path, samples: int) -> dict:
    ma, mb = json.loads((before / f"{name}.json").read_text()), json.loads((after / f"{name}.json").read_text())
    a, b = np.load(before / f"{name}.npz"), np.load(after / f"{name}.npz")
    elements = {}
    side_meshes = []
    for meta, arrays in ((ma, a), (mb, b)):
        side_meshes.append({(c, i): (arrays[f"v{k}"], arrays[f"f{k}"]) for k, (c, i) in enumerate(meta["elements"])})
    if sorted(side_meshes[0]) != sorted(side_meshes[1]):
        raise SystemExit(f"{name}: the element instances differ between the sides")
    for key in sorted(side_meshes[0]):
        (va, fa), (vb, fb) = side_meshes[0][key], side_meshes[1][key]
        elements[f"{key[0]}_{key[1]}"] = compare_mesh(va, fa, vb, fb, samples)
    sa, sb = ma["scan"], mb["scan"]
    ca, cb = ({int(k): v for k, v in s["classes"].items()} for s in (sa, sb))

    def per_class(x, y):
        return {c: [x["per_class"].get(c, 0), y["per_class"].get(c, 0)]
                for c in sorted(set(x["per_class"]) | set(y["per_class"]))}

    scan = {
        "points": [sa["points"], sb["points"]],
        "identical": all(sa[k] == sb[k] for k in ("points", "xyz", "label", "instance")),
        "stations_identical": sa["stations"] == sb["stations"],
        "stations": [len(a["stations"]), len(b["stations"])],
        "stations_max_shift_m": float(np.abs(a["stations"] - b["stations"]).max())
        if a["stations"].shape == b["stations"].shape else float("nan"),
        "plants_seen": [sa["plants_seen"], sb["plants_seen"]],
        "per_class": per_class(sa, sb),
    }
    if "control" in ma:  # the reference, and the reference with its faces reordered
        c = ma["control"]
        scan["control"] = {"points": [sa["points"], c["points"]], "plants_seen": [sa["plants_seen"], c["plants_seen"]],
                           "stations_identical": sa["stations"] == c["stations"], "per_class": per_class(sa, c)}
    if not scan["identical"]:
        scan["before_on_after"] = _scan_on_other(a["scan_xyz"], a["scan_label"], a["scan_instance"], ca, side_meshes[0], side_meshes[1])
        scan["after_on_before"] = _scan_on_other(b["scan_xyz"], b["scan_label"], b["scan_instance"], cb, side_meshes[1], side_meshes[0])
    templates = {}
    for k, t in enumerate(ma["templates"]):
        j = mb["templates"].index(t) if t in mb["templates"] else None
        if j is None:
            templates[t] = {"missing_after": True}
            continue
        ia, ib, ka, kb = a[f"timage{k}"], b[f"timage{j}"], a[f"tmask{k}"], b[f"tmask{j}"]
        same_shape = ia.shape == ib.shape
        templates[t] = {
            "shape": [list(ia.shape), list(ib.shape)],
            "image_pixels_differ": int((ia != ib).sum()) if same_shape else -1,
            "mask_pixels_differ": int((ka != kb).sum()) if same_shape else -1,
            "pixels": int(ia.size),
        }
    return {"preset": name, "seconds": [ma["seconds"], mb["seconds"]], "elements": elements, "scan": scan,
            "templates": templates}


def _class_rel_diff(per_class: dict) -> float:
    """Largest relative change of the point count of an element class (not ground or
    vegetation)."""
    return max((abs(n[1] - n[0]) / n[0] for c, n in per_class.items()
                if n[0] and c not in ("ground", "vegetation", "unlabeled")), default=0.0)


def summary(result: dict) -> dict:
    """One table row: the worst figures over a preset's elements."""
    e = result["elements"].values()
    t = result["templates"].values()
    vr = [x["volume_rel_diff"] for x in e if np.isfinite(x["volume_rel_diff"])]
    scan = result["scan"]
    on_other = [scan[k] for k in ("before_on_after", "after_on_before") if k in scan]
    return {
        "preset": result["preset"],
        "elements": len(result["elements"]),
        "identical": sum(x["identical"] for x in e),
        "same_triangles": sum(x["same_triangles"] for x in e),
        "vertices": [sum(x["vertices"][0] for x in e), sum(x["vertices"][1] for x in e)],
        "max_volume_rel_diff": max(vr) if vr else 0.0,
        "max_hausdorff_m": max(x["hausdorff_m"] for x in e),
        "max_vertex_gap_m": max(x["max_vertex_gap_m"] for x in e),
        "scan_identical": scan["identical"],
        "scan_points": scan["points"],
        "scan_checked": sum(o["checked"] for o in on_other),
        "scan_gap_max_m": max((o["max_abs_gap_m"] for o in on_other), default=0.0),
        "scan_gap_over_1um": sum(o["over_1um"] for o in on_other),
        "stations_identical": scan["stations_identical"],
        "stations": scan["stations"],
        "stations_max_shift_m": scan["stations_max_shift_m"],
        "plants_seen": scan["plants_seen"],
        "element_class_points_max_rel_diff": _class_rel_diff(scan["per_class"]),
        "control_points": scan["control"]["points"] if "control" in scan else None,
        "control_plants_seen": scan["control"]["plants_seen"] if "control" in scan else None,
        "control_class_points_max_rel_diff": _class_rel_diff(scan["control"]["per_class"]) if "control" in scan else None,
        "templates": len(result["templates"]),
        "template_pixels_differ": sum(max(x.get("image_pixels_differ", 0), 0) + max(x.get("mask_pixels_differ", 0), 0)
                                      for x in t),
    }


def _print(rows: list[dict]) -> None:
    from rich.console import Console
    from rich.table import Table

    console = Console(width=200)
    meshes = Table(title="truth meshes and templates, before -> after (worst element of each preset)")
    for c in ("preset", "elements", "identical", "same triangles", "vertices", "max |dV|/V", "max Hausdorff m",
              "max vertex gap m", "templates", "template px differ"):
        meshes.add_column(c, justify="left" if c == "preset" else "right")
    for r in rows:
        meshes.add_row(
            r["preset"], str(r["elements"]), str(r["identical"]), str(r["same_triangles"]),
            f"{r['vertices'][0]} -> {r['vertices'][1]}", f"{r['max_volume_rel_diff']:.1e}",
            f"{r['max_hausdorff_m']:.1e}", f"{r['max_vertex_gap_m']:.1e}", str(r["templates"]),
            str(r["template_pixels_differ"]),
        )
    console.print(meshes)
    scans = Table(title="simulated scans, before -> after; control = before with each mesh's faces reversed")
    for c in ("preset", "identical", "stations", "station shift m", "points", "plants seen", "class pts max rel", "labels checked",
              "label gap max m", "> 1 um", "control points", "control plants", "control class max rel"):
        scans.add_column(c, justify="left" if c == "preset" else "right")
    for r in rows:
        control = r["control_points"] is not None
        scans.add_row(
            r["preset"], str(r["scan_identical"]), f"{r['stations'][0]} -> {r['stations'][1]}",
            f"{r['stations_max_shift_m']:.1e}",
            f"{r['scan_points'][0]:,} -> {r['scan_points'][1]:,}",
            f"{r['plants_seen'][0]} -> {r['plants_seen'][1]}",
            f"{100 * r['element_class_points_max_rel_diff']:.2f} %", str(r["scan_checked"]),
            f"{r['scan_gap_max_m']:.1e}", str(r["scan_gap_over_1um"]),
            f"{r['control_points'][0]:,} -> {r['control_points'][1]:,}" if control else "",
            f"{r['control_plants_seen'][0]} -> {r['control_plants_seen'][1]}" if control else "",
            f"{100 * r['control_class_points_max_rel_diff']:.2f} %" if control else "",
        )
    console.print(scans)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--before", help="git revision of the reference")
    parser.add_argument("--after", help="git revision to compare; default: the working tree")
    parser.add_argument("--presets", nargs="+", default=DEFAULT_PRESETS)
    parser.add_argument("--samples", type=int, default=4000, help="surface samples per mesh for Hausdorff")
    parser.add_argument("--scan-samples", type=int, default=20000, help="scan points checked per side")
    parser.add_argument("--control", nargs="*", default=["demo", "curved-350", "skewed"],
                        help="presets whose reference is also scanned with its faces reordered")
    parser.add_argument("--show", action="store_true", help="print the tables of the last results JSON")
    parser.add_argument("--dump", type=Path, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.dump is not None:
        dump(args.presets, args.dump, args.scan_samples, args.control)
        return
    if args.show:
        _print(json.loads((RESULTS / "synth_truth.json").read_text())["summary"])
        return
    if not args.before:
        parser.error("--before REV is required")
    with tempfile.TemporaryDirectory(prefix="synth_truth_") as tmp:
        tmp = Path(tmp)
        sides = {}
        for side, rev in (("before", args.before), ("after", args.after)):
            if rev is None:
                src = ROOT / "src"
            else:
                (tmp / f"{side}_tree").mkdir()
                src = _export(rev, tmp / f"{side}_tree")
            print(f"{side}: {rev or 'working tree'} ({src})", flush=True)
            _run_side(src, args.presets, tmp / side, args.scan_samples, args.control if side == "before" else [])
            sides[side] = tmp / side
        results = [compare_preset(name, sides["before"], sides["after"], args.samples) for name in args.presets]
    rows = [summary(r) for r in results]
    _print(rows)
    head = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "HEAD"], capture_output=True, text=True).stdout.strip()
    out = RESULTS / "synth_truth.json"
    sys.path.insert(0, str(ROOT / "src"))
    from bridgetwin.io.atomic import atomic_path

    RESULTS.mkdir(parents=True, exist_ok=True)
    with atomic_path(out) as path:
        path.write_text(json.dumps({"before": args.before, "after": args.after or f"working tree at {head}",
                                    "summary": rows, "results": results}, indent=1))
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
