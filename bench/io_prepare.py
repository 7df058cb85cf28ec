"""Read throughput and prepare time / peak memory, in memory and streamed, against Open3D.

    .venv/bin/python bench/io_prepare.py [SCAN.laz] [--copies 3] [--spacing 0.05]

SCAN defaults to the curved-350 scan of ``bridgetwin synth`` (made in bench/results/data/ on first
use) or, when that command is missing, to a generated scan of boxes and planes. Every
measured run is a separate subprocess, so its peak memory (``ru_maxrss`` from
``os.wait4``) is its own:

- read : iterate the file in chunks (points/s) and read it whole
- memory : read whole, prepare in memory (crop -> 5 cm voxels -> outlier tests), write
- stream : the same, tile by tile (``prepare_file(stream=True)``)
- open3d : read whole, Open3D ``voxel_down_sample`` + ``remove_statistical_outlier`` on
  the same points with the same k and ratio (Open3D averages the points of a voxel, ours
  keeps the real point nearest the centre and adds the radius test in the same query)
- stream on copies : the scan concatenated with 2 and 3 shifted copies of itself, to show
  that streamed peak memory does not grow with the file size

Prints a table and writes bench/results/io_prepare.json.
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
RESULTS = HERE / "results"
WORK = HERE / "results" / "data" / "io_prepare"


# --- workers (run in a child process each) ------------------------------------------------


def worker_read(path: str) -> dict:
    from bridgetwin.io import read_cloud
    from bridgetwin.io.las import iter_las_chunks

    start = time.perf_counter()
    n = sum(len(chunk) for chunk in iter_las_chunks(path))
    chunked = time.perf_counter() - start
    start = time.perf_counter()
    cloud = read_cloud(path)
    whole = time.perf_counter() - start
    return {"points": n, "chunked_s": chunked, "whole_s": whole, "whole_points": len(cloud)}


def worker_memory(path: str, out: str, spacing: float) -> dict:
    from bridgetwin.io import read_cloud, write_cloud
    from bridgetwin.prepare import PrepareConfig, prepare_cloud

    config = PrepareConfig(spacing=spacing)
    start = time.perf_counter()
    cloud = read_cloud(path)
    read_s = time.perf_counter() - start
    start = time.perf_counter()
    prepared, report = prepare_cloud(cloud, config)
    process_s = time.perf_counter() - start
    start = time.perf_counter()
    write_cloud(prepared, out)
    write_s = time.perf_counter() - start
    return {
        "points_in": report.points_in,
        "points_out": report.points_out,
        "read_s": read_s,
        "process_s": process_s,
        "write_s": write_s,
        "total_s": read_s + process_s + write_s,
    }


def worker_stream(path: str, out: str, spacing: float) -> dict:
    from bridgetwin.prepare import PrepareConfig, prepare_file

    start = time.perf_counter()
    report = prepare_file(path, out, PrepareConfig(spacing=spacing), stream=True)
    return {
        "points_in": report.points_in,
        "points_out": report.points_out,
        "tiles": report.tiles,
        "total_s": time.perf_counter() - start,
    }


def worker_open3d(path: str, spacing: float) -> dict:
    import numpy as np
    import open3d as o3d

    from bridgetwin.io import read_cloud
    from bridgetwin.prepare import PrepareConfig

    config = PrepareConfig(spacing=spacing)
    cloud = read_cloud(path)
    start = time.perf_counter()
    pcd = o3d.geometry.PointCloud()
    pcd.points = o3d.utility.Vector3dVector(cloud.xyz - cloud.xyz.min(axis=0))
    down = pcd.voxel_down_sample(voxel_size=spacing)
    kept, _ = down.remove_statistical_outlier(
        nb_neighbors=config.sor_k, std_ratio=config.sor_std_ratio
    )
    process_s = time.perf_counter() - start
    return {
        "points_in": len(cloud),
        "points_subsampled": len(down.points),
        "points_out": len(np.asarray(kept.points)),
        "process_s": process_s,
    }


WORKERS = {
    "read": worker_read,
    "memory": worker_memory,
    "stream": worker_stream,
    "open3d": worker_open3d,
}


def run_child(name: str, *args) -> dict:
    """Run worker ``name`` in a fresh interpreter; its result plus its own peak RSS, MiB."""
    import tempfile

    command = [sys.executable, str(Path(__file__).resolve()), "--worker", name, *map(str, args)]
    start = time.perf_counter()
    with tempfile.TemporaryFile("w+") as out, tempfile.TemporaryFile("w+") as err:
        child = subprocess.Popen(command, stdout=out, stderr=err, text=True)
        _, status, usage = os.wait4(child.pid, 0)  # this child's own rusage
        child.returncode = os.waitstatus_to_exitcode(status)
        wall = time.perf_counter() - start
        out.seek(0)
        err.seek(0)
        stdout, stderr = out.read(), err.read()
    if child.returncode != 0 or not stdout.strip():
        raise RuntimeError(f"worker {name} failed:\n{stderr[-2000:]}")
    result = json.loads(stdout.strip().splitlines()[-1])
    result["peak_rss_mib"] = usage.ru_maxrss / 1024.0  # Linux: kilobytes
    result["wall_s"] = wall
    return result


# --- input files ---------------------------------------------------------------------------


def default_scan() -> tuple[Path, str]:
    sys.path.insert(0, str(HERE))
    from outliers import box_scene, synth_scan

    scan = synth_scan()
    if scan is not None:
        return scan, "bridgetwin synth curved-350"
    path = WORK / "box_scene.laz"
    if not path.is_file():
        from bridgetwin.io import write_cloud

        write_cloud(box_scene(6_000_000, seed=0), path)
    return path, "box_scene(6e6)"


def shifted_copies(path: Path, copies: int) -> Path:
    """``path`` with ``copies - 1`` more copies of itself shifted in x beside it, written
    chunk by chunk (never in memory)."""
    from dataclasses import replace

    from bridgetwin.io.las import LasChunkWriter, iter_las_chunks, las_info

    target = WORK / f"{path.stem}_x{copies}{path.suffix}"
    if target.is_file():
        return target
    info = las_info(path)
    step = float(info.bounds[1, 0] - info.bounds[0, 0]) + 20.0
    with LasChunkWriter(target, info.classes, info.origin, info.crs, extra=info.attributes) as writer:
        for copy in range(copies):
            for chunk in iter_las_chunks(path):
                writer.write(replace(chunk, xyz=chunk.xyz + (copy * step, 0.0, 0.0)))
    return target


# --- main ------------------------------------------------------------------------------------


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scan", nargs="?", type=Path)
    parser.add_argument("--spacing", type=float, default=0.05)
    parser.add_argument("--copies", type=int, default=3, help="largest multiple of the scan streamed")
    parser.add_argument("--skip-open3d", action="store_true")
    args = parser.parse_args(argv)
    WORK.mkdir(parents=True, exist_ok=True)
    if args.scan is None:
        scan, source = default_scan()
    else:
        scan, source = args.scan, str(args.scan)
    out = WORK / "prepared.laz"
    results: dict = {"scan": str(scan), "source": source, "spacing": args.spacing}
    print(f"reading {scan} ...", file=sys.stderr)
    results["read"] = run_child("read", scan)
    print("preparing in memory ...", file=sys.stderr)
    results["memory"] = run_child("memory", scan, out, args.spacing)
    print("preparing streamed ...", file=sys.stderr)
    results["stream"] = run_child("stream", scan, WORK / "streamed.laz", args.spacing)
    if not args.skip_open3d:
        print("Open3D ...", file=sys.stderr)
        results["open3d"] = run_child("open3d", scan, args.spacing)
        results["ours_over_open3d_process"] = (
            results["memory"]["process_s"] / results["open3d"]["process_s"]
        )
    results["stream_copies"] = {"1": results["stream"]}
    for copies in range(2, args.copies + 1):
        print(f"streaming {copies} copies ...", file=sys.stderr)
        big = shifted_copies(scan, copies)
        results["stream_copies"][str(copies)] = run_child("stream", big, WORK / "streamed_big.laz", args.spacing)
        big.unlink()
    read = results["read"]
    read["chunked_points_per_s"] = read["points"] / read["chunked_s"]
    read["whole_points_per_s"] = read["points"] / read["whole_s"]
    print_table(results)
    RESULTS.mkdir(parents=True, exist_ok=True)
    (RESULTS / "io_prepare.json").write_text(json.dumps(results, indent=2))
    return results


def print_table(results: dict) -> None:
    from rich.console import Console
    from rich.table import Table

    table = Table(title=f"prepare on {results['source']} ({results['read']['points']:,} points, {results['spacing']:g} m voxels)")
    for column in ("run", "points in", "points out", "time s", "peak RSS MiB", "note"):
        table.add_column(column, justify="left" if column in ("run", "note") else "right")
    read = results["read"]
    table.add_row("read chunks", f"{read['points']:,}", "", f"{read['chunked_s']:.1f}", f"{read['peak_rss_mib']:.0f}",
                  f"{read['chunked_points_per_s'] / 1e6:.2f} M points/s (whole file: {read['whole_points_per_s'] / 1e6:.2f} M/s)")
    m = results["memory"]
    table.add_row("in memory", f"{m['points_in']:,}", f"{m['points_out']:,}", f"{m['total_s']:.1f}", f"{m['peak_rss_mib']:.0f}",
                  f"read {m['read_s']:.1f} + process {m['process_s']:.1f} + write {m['write_s']:.1f} s")
    for copies, s in results["stream_copies"].items():
        table.add_row(f"streamed x{copies}", f"{s['points_in']:,}", f"{s['points_out']:,}", f"{s['total_s']:.1f}",
                      f"{s['peak_rss_mib']:.0f}", f"{s['tiles']} tiles")
    if "open3d" in results:
        o = results["open3d"]
        table.add_row("Open3D", f"{o['points_in']:,}", f"{o['points_out']:,}", f"{o['process_s']:.1f}", f"{o['peak_rss_mib']:.0f}",
                      f"process only; ours/Open3D = {results['ours_over_open3d_process']:.2f}")
    Console(width=150).print(table)


if __name__ == "__main__":
    if len(sys.argv) > 2 and sys.argv[1] == "--worker":
        name, rest = sys.argv[2], sys.argv[3:]
        casts = {"spacing": float}
        function = WORKERS[name]
        import inspect

        params = list(inspect.signature(function).parameters)
        values = [casts.get(p, str)(v) for p, v in zip(params, rest)]
        print(json.dumps(function(*values)))
    else:
        main()
