"""Synthetic truth before and after a change: element meshes, scan labels and templates of
every preset, built by two versions of the code and compared.

    .venv/bin/python bench/synth_truth.py --before REV [--after REV] [--presets demo skewed]
        [--samples 4000] [--scan-samples 20000]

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
  counts per class, and for ``--scan-samples`` points of each side the distance to the
  *other* side's mesh of the element the point is labelled with (a point that lies on the
  other side's surface of its element has a label that side agrees with);
- templates: pixels that differ per template image and mask.

Prints a table and writes bench/results/synth_truth.json.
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


def dump(presets: list[str], out: Path, scan_samples: int) -> None:
    """Build every preset with the ``bridgetwin`` on the path; one npz and json each."""
    from bridgetwin.synth.run import synthesize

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
        pick = np.random.default_rng(1).choice(len(cloud), min(scan_samples, len(cloud)), replace=False)
        arrays["scan_xyz"], arrays["scan_label"], arrays["scan_instance"] = cloud.xyz[pick], label[pick], instance[pick]
        for k, t in enumerate(synthetic.templates):
            arrays[f"timage{k}"], arrays[f"tmask{k}"] = t.image, t.mask
        names, counts = np.unique(label, return_counts=True)
        meta = {
            "seconds": seconds,
            "elements": elements,
            "templates": [t.name for t in synthetic.templates],
            "scan": {
                "points": len(cloud),
                "xyz": _digest(cloud.xyz),
                "label": _digest(label),
                "instance": _digest(instance),
                "per_class": {cloud.classes[int(c)]: int(n) for c, n in zip(names, counts)},
                "classes": {str(k): v for k, v in cloud.classes.items()},
            },
        }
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


def _run_side(src: Path, presets: list[str], out: Path, scan_samples: int) -> None:
    out.mkdir(parents=True, exist_ok=True)
    env = {**os.environ, "PYTHONPATH": str(src)}
    command = [sys.executable, str(Path(__file__).resolve()), "--dump", str(out),
               "--scan-samples", str(scan_samples), "--presets", *presets]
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


def _scan_on_other(xyz, label, instance, classes, meshes) -> dict:
    """Distances of scan points (labelled class, instance) to ``meshes`` of the other side:
    {(class, instance): (V, F)}; points of classes without a mesh (clutter) are skipped."""
    import trimesh

    distances, skipped = [], 0
    for key in sorted(set(zip(label.tolist(), instance.tolist()))):
        pick = (label == key[0]) & (instance == key[1])
        element = (classes.get(key[0], ""), key[1])
        if element not in meshes:
            skipped += int(pick.sum())
            continue
        v, f = meshes[element]
        centre = v.mean(axis=0)
        _, d, _ = trimesh.proximity.closest_point(_trimesh(v - centre, f), xyz[pick] - centre)
        distances.append(d)
    d = np.concatenate(distances) if distances else np.zeros(0)
    return {
        "checked": int(len(d)),
        "skipped_clutter": skipped,
        "max_m": float(d.max()) if len(d) else 0.0,
        "over_1mm": int((d > 1e-3).sum()),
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
    scan = {
        "points": [sa["points"], sb["points"]],
        "identical": all(sa[k] == sb[k] for k in ("points", "xyz", "label", "instance")),
        "per_class": {c: [sa["per_class"].get(c, 0), sb["per_class"].get(c, 0)]
                      for c in sorted(set(sa["per_class"]) | set(sb["per_class"]))},
    }
    if not scan["identical"]:
        scan["before_on_after"] = _scan_on_other(a["scan_xyz"], a["scan_label"], a["scan_instance"], ca, side_meshes[1])
        scan["after_on_before"] = _scan_on_other(b["scan_xyz"], b["scan_label"], b["scan_instance"], cb, side_meshes[0])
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
        "scan_on_other_max_m": max((o["max_m"] for o in on_other), default=0.0),
        "scan_on_other_over_1mm": sum(o["over_1mm"] for o in on_other),
        "templates": len(result["templates"]),
        "template_pixels_differ": sum(max(x.get("image_pixels_differ", 0), 0) + max(x.get("mask_pixels_differ", 0), 0)
                                      for x in t),
    }


def _print(rows: list[dict]) -> None:
    from rich.console import Console
    from rich.table import Table

    table = Table(title="synthetic truth, before -> after")
    columns = ["preset", "elements", "identical", "same tris", "vertices", "max |dV|/V", "max Hausdorff m",
               "max vertex gap m", "scan identical", "scan points", "scan on other max m", ">1 mm",
               "templates", "px differ"]
    for c in columns:
        table.add_column(c, justify="left" if c == "preset" else "right")
    for r in rows:
        table.add_row(
            r["preset"], str(r["elements"]), str(r["identical"]), str(r["same_triangles"]),
            f"{r['vertices'][0]} -> {r['vertices'][1]}", f"{r['max_volume_rel_diff']:.1e}",
            f"{r['max_hausdorff_m']:.1e}", f"{r['max_vertex_gap_m']:.1e}", str(r["scan_identical"]),
            f"{r['scan_points'][0]:,} -> {r['scan_points'][1]:,}", f"{r['scan_on_other_max_m']:.1e}",
            str(r["scan_on_other_over_1mm"]), str(r["templates"]), str(r["template_pixels_differ"]),
        )
    Console(width=200).print(table)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--before", help="git revision of the reference")
    parser.add_argument("--after", help="git revision to compare; default: the working tree")
    parser.add_argument("--presets", nargs="+", default=DEFAULT_PRESETS)
    parser.add_argument("--samples", type=int, default=4000, help="surface samples per mesh for Hausdorff")
    parser.add_argument("--scan-samples", type=int, default=20000, help="scan points checked per side")
    parser.add_argument("--dump", type=Path, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.dump is not None:
        dump(args.presets, args.dump, args.scan_samples)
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
            _run_side(src, args.presets, tmp / side, args.scan_samples)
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
