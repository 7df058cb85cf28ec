"""End to end: synthetic scan -> prepare -> segment -> mesh -> build -> report.

Run on demand:  .venv/bin/python bench/end_to_end.py [--presets demo,curved-350] [--work DIR]

For each preset the synthetic data set is made once (not timed as part of the pipeline),
then the whole pipeline runs in a fresh subprocess so its peak memory is its own. Prints
the time per step beside the paper's Table 2 and writes bench/results/end_to_end.json.
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import time
from pathlib import Path

from rich.console import Console
from rich.table import Table

RESULTS = Path(__file__).resolve().parent / "results"
PAPER_MINUTES = {"segment": 40, "mesh": 90, "build": 20, "total": 150}

CHILD = """
import json, sys, time
from bridgetwin.pipeline import load_project, run_project
start = time.perf_counter()
result = run_project(load_project(sys.argv[1]), force=True)
print(json.dumps({"steps": result.times.as_dict(), "wall_s": time.perf_counter() - start}))
"""


def make_data(preset: str, folder: Path) -> dict:
    from bridgetwin.pipeline import write_project_file
    from bridgetwin.synth.output import write_synth
    from bridgetwin.synth.run import synthesize

    start = time.perf_counter()
    if not (folder / "synth" / "scan.laz").is_file():
        made = synthesize(preset)
        write_synth(made.bridge, folder / "synth", made.cloud, made.templates)
    seconds = time.perf_counter() - start
    write_project_file(
        folder / "project.toml",
        {
            "project": {"name": preset, "cloud": "synth/scan.laz", "templates": "synth/templates",
                        "truth": "synth/truth", "epsg": 2056, "output": "out"},
            "prepare": {"spacing": 0.05},
            "segment": {"uncertain": "accept"},
            "mesh": {"method": "auto"},
        },
    )
    return {"synth_s": seconds}


def run_pipeline(folder: Path) -> dict:
    before = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    done = subprocess.run([sys.executable, "-c", CHILD, str(folder / "project.toml")],
                          capture_output=True, text=True, check=True)
    peak_kib = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    record = json.loads(done.stdout.strip().splitlines()[-1])
    # each step resets the kernel's peak counter (bridgetwin.evaluate.timing), so the
    # child's own peak is the largest of its steps' peaks
    steps = [step.get("peak_rss_mib") or 0.0 for step in record["steps"].values()]
    record["peak_rss_mib"] = max([max(peak_kib, before) / 1024.0, *steps])
    return record


def model_figures(folder: Path) -> dict:
    import ifcopenshell

    report = json.loads((folder / "out" / "report.json").read_text())
    model = ifcopenshell.open(str(folder / "out" / "bridge.ifc"))
    triangles = {}
    for element in model.by_type("IfcElement"):
        faces = [item for rep in element.Representation.Representations for item in rep.Items
                 if item.is_a("IfcTriangulatedFaceSet")]
        triangles[element.Name] = sum(len(face.CoordIndex) for face in faces)
    points = report["facts"]["points prepared"]
    return {
        "points_prepared": points,
        "validation": report["data"]["validation"],
        "segmentation": {k: report["data"].get("segmentation", {}).get(k) for k in ("success_rate", "miou")},
        "ifc_size_mb": (folder / "out" / "bridge.ifc").stat().st_size / 1e6,
        "triangles_per_element": triangles,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--presets", default="demo,curved-350")
    parser.add_argument("--work", type=Path, default=RESULTS / "data" / "end_to_end")
    args = parser.parse_args()
    console = Console()
    results = {}
    for preset in args.presets.split(","):
        folder = args.work / preset
        folder.mkdir(parents=True, exist_ok=True)
        record = make_data(preset, folder)
        record.update(run_pipeline(folder))
        record.update(model_figures(folder))
        results[preset] = record

    table = Table(title="bridgetwin end to end (seconds) beside the paper's Table 2 (minutes)")
    table.add_column("step")
    for preset in results:
        table.add_column(preset, justify="right")
    table.add_column("paper [min]", justify="right")
    steps = ["prepare", "segment", "mesh", "build", "report"]
    for step in steps:
        table.add_row(step, *[f"{results[p]['steps'].get(step, {}).get('seconds', 0):.1f}" for p in results],
                      str(PAPER_MINUTES.get(step, "")))
    table.add_row("total (wall)", *[f"{results[p]['wall_s']:.1f}" for p in results], str(PAPER_MINUTES["total"]))
    table.add_row("peak memory [MiB]", *[f"{results[p]['peak_rss_mib']:.0f}" for p in results], "")
    table.add_row("points prepared", *[f"{results[p]['points_prepared']:,}" for p in results], "")
    table.add_row("IFC size [MB]", *[f"{results[p]['ifc_size_mb']:.2f}" for p in results], "")
    table.add_row("schema errors", *[str(results[p]["validation"]["schema_errors"]) for p in results], "")
    table.add_row("IDS failed", *[str(len(results[p]["validation"]["ids_failed"])) for p in results], "")
    table.add_row("success rate", *[f"{results[p]['segmentation']['success_rate'] or 0:.3f}" for p in results], "")
    table.add_row("mIoU", *[f"{results[p]['segmentation']['miou'] or 0:.3f}" for p in results], "")
    console.print(table)
    RESULTS.mkdir(parents=True, exist_ok=True)
    (RESULTS / "end_to_end.json").write_text(json.dumps(results, indent=2))
    console.print(f"wrote {RESULTS / 'end_to_end.json'}")


if __name__ == "__main__":
    main()
