"""Outlier benchmark: plant 1 % stray points 0.3-3 m off the surfaces of a bridge scan and
measure how many the prepare stage removes and how many surface points it keeps.

    .venv/bin/python bench/outliers.py [SCAN.laz] [--spacing 0.05] [--seed 0]

Without a scan it uses ``bridgetwin synth curved-350`` when that command exists, else a
generated scan of boxes and planes (:func:`box_scene`). Surface points are those the
scan's truth labels mark as a class (label > 0); strays get label 0.
Prints a table and writes bench/results/outliers.json.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree

from bridgetwin.core.types import PointCloud
from bridgetwin.prepare import PrepareConfig, prepare_cloud

RESULTS = Path(__file__).resolve().parent / "results"

# (corner, edge u, edge v, class id): rectangles of a small box-girder bridge, metres
_RECTANGLES = []


def _box(lo, hi, label, faces=("x-", "x+", "y-", "y+", "z-", "z+")):
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    dx, dy, dz = hi - lo
    ex, ey, ez = np.array([dx, 0, 0]), np.array([0, dy, 0]), np.array([0, 0, dz])
    table = {
        "x-": (lo, ey, ez), "x+": (lo + ex, ey, ez),
        "y-": (lo, ex, ez), "y+": (lo + ey, ex, ez),
        "z-": (lo, ex, ey), "z+": (lo + ez, ex, ey),
    }
    return [(*table[f], label) for f in faces]


def bridge_rectangles(length: float = 120.0) -> list[tuple[np.ndarray, np.ndarray, np.ndarray, int]]:
    """Rectangles (corner, u, v, class id) of a straight box-girder bridge on piers over
    flat ground, metres: ground 9, box girder 1, piers 2, guardrails 5."""
    rects = []
    rects += _box((-10, -20, 0), (length + 10, 20, 0), 9, faces=("z+",))
    rects += _box((0, -6, 8), (length, 6, 10.5), 1)
    for x in np.linspace(length / 4, 3 * length / 4, 3):
        rects += _box((x - 1, -1.5, 0), (x + 1, 1.5, 8), 2, faces=("x-", "x+", "y-", "y+"))
    for y in (-5.8, 5.6):
        rects += _box((0, y, 10.5), (length, y + 0.2, 11.5), 5, faces=("y-", "y+", "z+"))
    return rects


def box_scene(
    n_points: int, seed: int = 0, length: float = 120.0, noise: float = 0.005
) -> PointCloud:
    """A laser-scan-like cloud of :func:`bridge_rectangles`: about ``n_points`` points
    whose density falls with the distance to scanner stations along the bridge (factor ~6
    between near and far), Gaussian range noise ``noise`` metres, labels = class ids."""
    rng = np.random.default_rng(seed)
    rects = bridge_rectangles(length)
    areas = np.array([np.linalg.norm(np.cross(u, v)) for _, u, v, _ in rects])
    stations = np.array([[x, y, 1.5] for x in np.linspace(0, length, 5) for y in (-14.0, 14.0)])
    parts, labels = [], []
    draw = int(n_points * 2.2)
    per_rect = rng.multinomial(draw, areas / areas.sum())
    for (corner, u, v, label), m in zip(rects, per_rect):
        a, b = rng.random((2, m))
        xyz = corner + a[:, None] * u + b[:, None] * v
        d = cKDTree(stations).query(xyz)[0]
        keep = rng.random(m) < 1.0 / (1.0 + (d / 15.0) ** 2) ** 0.5
        xyz = xyz[keep] + rng.normal(0, noise, (int(keep.sum()), 3))
        parts.append(xyz)
        labels.append(np.full(len(xyz), label, np.uint8))
    xyz = np.concatenate(parts)
    label = np.concatenate(labels)
    pick = rng.permutation(len(xyz))[:n_points]
    return PointCloud(xyz[pick], label=label[pick], intensity=rng.integers(0, 4000, len(pick)))


def inject_outliers(
    cloud: PointCloud, fraction: float = 0.01, near: float = 0.3, far: float = 3.0, seed: int = 1
) -> PointCloud:
    """``cloud`` plus ``fraction`` x N random points between ``near`` and ``far`` metres
    from the nearest point of ``cloud`` (label 0, intensity 0), shuffled in."""
    rng = np.random.default_rng(seed)
    want = int(round(fraction * len(cloud)))
    tree = cKDTree(cloud.xyz)
    lo, hi = cloud.xyz.min(axis=0) - far, cloud.xyz.max(axis=0) + far
    found = []
    total = 0
    while total < want:
        # candidates around random surface points so the strays hug the structure
        base = cloud.xyz[rng.integers(0, len(cloud), 4 * want)]
        direction = rng.normal(size=base.shape)
        direction /= np.linalg.norm(direction, axis=1, keepdims=True)
        candidate = base + direction * rng.uniform(near, far, (len(base), 1))
        candidate = candidate[((candidate >= lo) & (candidate <= hi)).all(axis=1)]
        d = tree.query(candidate, workers=-1)[0]
        candidate = candidate[(d >= near) & (d <= far)]
        found.append(candidate)
        total += len(candidate)
    strays = np.concatenate(found)[:want]
    n = len(strays)
    joined = PointCloud.concatenate(
        [
            cloud,
            PointCloud(
                strays,
                label=np.zeros(n, np.uint8),
                intensity=np.zeros(n, np.uint16) if cloud.intensity is not None else None,
                classes=cloud.classes,
            ),
        ]
    )
    return joined.subset(rng.permutation(len(joined)))


def outlier_scores(scan: PointCloud, config: PrepareConfig, seed: int = 1) -> dict:
    """Plant 1 % strays in ``scan`` (labels > 0 = surface), prepare it and measure.

    Strays are counted against the subsampled cloud too: a stray is removed when it is not
    in the output; surface points kept = surface points in the output / surface points
    the voxel subsampling kept (subsampling drops points on purpose, outlier tests must
    not)."""
    from bridgetwin.prepare import voxel_subsample

    surface = scan.subset(scan.label > 0)
    dirty = inject_outliers(surface, seed=seed)
    start = time.perf_counter()
    out, report = prepare_cloud(dirty, config)
    seconds = time.perf_counter() - start
    sub = voxel_subsample(dirty, config.spacing)
    strays_in = int((sub.label == 0).sum())
    surface_in = int((sub.label > 0).sum())
    return {
        "points": len(dirty),
        "strays_planted": int((dirty.label == 0).sum()),
        "strays_after_subsampling": strays_in,
        "strays_removed_share": 1.0 - int((out.label == 0).sum()) / max(strays_in, 1),
        "surface_kept_share": int((out.label > 0).sum()) / max(surface_in, 1),
        "statistical_flagged": report.statistical_outliers,
        "radius_flagged": report.radius_outliers,
        "sor_threshold_m": report.sor_threshold,
        "seconds": seconds,
    }


def clean_scores(scan: PointCloud, config: PrepareConfig) -> dict:
    """The same stage on the scan without planted strays: the share of surface points the
    outlier tests keep when there is nothing to remove."""
    surface = scan.subset(scan.label > 0)
    out, report = prepare_cloud(surface, config)
    return {
        "clean_surface_kept_share": report.points_out / report.points_subsampled,
        "clean_statistical_flagged": report.statistical_outliers,
        "clean_radius_flagged": report.radius_outliers,
        "clean_sor_threshold_m": report.sor_threshold,
    }


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scan", nargs="?", type=Path)
    parser.add_argument("--spacing", type=float, default=0.05)
    parser.add_argument("--points", type=int, default=3_000_000)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--skip-clean", action="store_true", help="skip the run without strays")
    args = parser.parse_args(argv)
    scan, source = load_scan(args.scan, args.points, args.seed)
    config = PrepareConfig(spacing=args.spacing)
    result = {"source": source, "config": repr(config), **outlier_scores(scan, config, args.seed + 1)}
    if not args.skip_clean:
        result.update(clean_scores(scan, config))
    _print(result)
    RESULTS.mkdir(parents=True, exist_ok=True)
    (RESULTS / "outliers.json").write_text(json.dumps(result, indent=2))
    return result


def load_scan(path: Path | None, n_points: int, seed: int) -> tuple[PointCloud, str]:
    """The scan to measure on: ``path``, else the synth curved-350 scan, else a box scene."""
    if path is not None:
        from bridgetwin.io import read_cloud

        return read_cloud(path), str(path)
    synth = synth_scan()
    if synth is not None:
        from bridgetwin.io import read_cloud

        return read_cloud(synth), str(synth)
    return box_scene(n_points, seed), f"box_scene({n_points}, seed={seed})"


def synth_scan() -> Path | None:
    """bench/results/data/curved-350/scan.laz (git-ignored), made with ``bridgetwin synth`` when available."""
    import subprocess

    target = Path(__file__).resolve().parent / "results" / "data" / "curved-350"
    scan = target / "scan.laz"
    if scan.is_file():
        return scan
    try:
        from bridgetwin.cli import app
        import typer.main

        names = {c.name for c in typer.main.get_command(app).commands.values()}
    except Exception as error:  # the CLI may be mid-edit; fall back to a generated scene
        print(f"(synth unavailable: {error})", file=sys.stderr)
        return None
    if "synth" not in names:
        return None
    run = subprocess.run(
        [sys.executable, "-m", "bridgetwin.cli", "synth", "curved-350", "-o", str(target)],
        capture_output=True,
        text=True,
    )
    if run.returncode != 0 or not scan.is_file():
        print(f"(synth failed: {run.stderr.strip()[:300]})", file=sys.stderr)
        return None
    return scan


def _print(result: dict) -> None:
    from rich.console import Console
    from rich.table import Table

    table = Table(title="outlier removal (1 % strays 0.3-3 m off the surfaces)")
    table.add_column("figure")
    table.add_column("value", justify="right")
    for key, value in result.items():
        table.add_row(key, f"{value:.6g}" if isinstance(value, float) else str(value))
    Console(width=120).print(table)


if __name__ == "__main__":
    main()
