"""Structural analysis: IFC model -> analytical model -> results, on pipeline outputs and on
the synthetic family built from its design meshes.

Run on demand:
    .venv/bin/python bench/structural.py [--projects bridgetwin-demo,curved] [--family]
        [--validate] [--work DIR]

--projects  project folders (or project.toml / output folders) already run by the pipeline:
            `bridgetwin analyse` on each (the reconstructed meshes of a scanned bridge)
--family    presets and overrides of the synthetic family (box, beam-slab and slab decks; 1
            to 8 spans; straight, curved, skewed; column, wall, bent and hammerhead piers),
            built from their design meshes (no scan) and analysed
--validate  run ../shared/tools/ifc-validate (or $IFC_VALIDATE) on the IFC 4.3 and IFC4 outputs

Prints a table and writes bench/results/structural.json: members, connections, time from
the IFC model to results, the reactions' sum against the total load, the mid-span moments
against a hand continuous-beam model, and the validation results.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import time
from pathlib import Path

from rich.console import Console
from rich.table import Table

RESULTS = Path(__file__).resolve().parent / "results"
def _validator() -> Path:
    """$IFC_VALIDATE, else shared/tools/ifc-validate beside the checkout or one level up."""
    if "IFC_VALIDATE" in os.environ:
        return Path(os.environ["IFC_VALIDATE"])
    here = Path(__file__).resolve().parents[1]
    for base in (here.parent, here.parent.parent):
        candidate = base / "shared" / "tools" / "ifc-validate"
        if candidate.is_file():
            return candidate
    return here.parent / "shared" / "tools" / "ifc-validate"


VALIDATOR = _validator()

FAMILY = {
    "demo (3 x 40 m, R 900 m)": ("demo", []),
    "curved-350 (7 x 50 m, R 600 m)": ("curved-350", []),
    "1 span, straight": ("demo", ["spans=1", "radius=inf"]),
    "2 spans x 30 m, circular piers": ("demo", ["spans=2", "span_length=30", "pier_shape=circular", "pier_width=3.0"]),
    "8 spans x 30 m, R 400 m": ("demo", ["spans=8", "span_length=30", "radius=400", "height=20"]),
    "beam-slab (bent piers, no bearings)": ("beam-slab", []),
    "slab-wall (skewed, wall piers)": ("slab-wall", []),
    "box-2cell (hammerhead piers)": ("box-2cell", []),
    "composite-curved (R 400 m, pier caps)": ("composite-curved", []),
    "box-column (round columns)": ("box-column", []),
}


def validate(path: Path) -> str:
    if not VALIDATOR.is_file():
        return "validator not found"
    done = subprocess.run([str(VALIDATOR), str(path)], capture_output=True, text=True, env={**os.environ, "IFCVAL_QUIET": "1"})
    lines = [line for line in done.stdout.splitlines() if line.startswith("RESULT")]
    return lines[-1].removeprefix("RESULT: ") if lines else f"exit {done.returncode}"


def record(name: str, summary: dict, folder: Path, check: bool) -> dict:
    model = summary["model"]
    spans = summary["spans"]
    row = {
        "bridge": name,
        "curve_members": model["curve_members"],
        "point_connections": model["point_connections"],
        "member_connections": model["member_connections"],
        "bearings": len(model["bearings"]),
        "spans": len(model["spans"]),
        "ifc_to_results_s": summary["timings"]["ifc_to_results"],
        "total_s": summary["timings"]["total"],
        "reaction_relative_error": summary["max_relative_error"],
        "mid_span_moments_MNm": [round(s["moment_DL"] / 1e6, 3) for s in spans],
        "hand_mid_span_moments_MNm": [round(s["hand_moment_DL"] / 1e6, 3) for s in spans],
        "hand_relative_difference": [round(s["hand_relative_difference"], 4) for s in spans],
        "outputs": str(folder),
    }
    if check:
        row["validation_ifc4x3"] = validate(folder / "bridge.ifc")
        row["validation_ifc4"] = validate(folder / "bridge-ifc4.ifc")
    return row


def family_model(preset: str, overrides: list[str], folder: Path) -> tuple[Path, Path]:
    """The IFC model and axis of a synthetic bridge built from its design meshes."""
    from bridgetwin.io.axis import write_axis_csv
    from bridgetwin.model import ModelSettings, build_model, load_ontology, write_ifc
    from bridgetwin.synth.run import synthesize

    made = synthesize(preset, overrides, scan=False)
    folder.mkdir(parents=True, exist_ok=True)
    model = build_model(list(made.bridge.elements), load_ontology(), ModelSettings(project_name=preset, epsg=2056))
    ifc = write_ifc(model, folder / "bridge.ifc")
    axis = write_axis_csv(made.bridge.alignment, folder / "axis.csv")
    return ifc, axis


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--projects", default="", help="comma-separated project folders already run")
    parser.add_argument("--family", action="store_true", help="analyse the synthetic family from design meshes")
    parser.add_argument("--validate", action="store_true", help="run ifc-validate on the outputs")
    parser.add_argument("--work", default="bench-structural", help="work folder for --family")
    args = parser.parse_args()
    from bridgetwin.structural.workflow import analyse_ifc, analyse_project

    rows = []
    for project in filter(None, args.projects.split(",")):
        start = time.perf_counter()
        result = analyse_project(project)
        row = record(f"{Path(project).name} (scanned, pipeline meshes)", result.summary, result.output.folder, args.validate)
        row["wall_s"] = time.perf_counter() - start
        rows.append(row)
    if args.family:
        for name, (preset, overrides) in FAMILY.items():
            folder = Path(args.work) / name.split(" (")[0].replace(" ", "_").replace(",", "")
            ifc, axis = family_model(preset, overrides, folder)
            result = analyse_ifc(ifc, folder / "structural", axis)
            rows.append(record(f"{name} (design meshes)", result.summary, result.output.folder, args.validate))
    table = Table(title="Structural analysis: IFC model -> results")
    for column in ("bridge", "members", "connections", "IFC->results [s]", "reactions rel. error",
                   "mid-span M, G [MN m]", "hand [MN m]", *(("IFC4X3", "IFC4") if args.validate else ())):
        table.add_column(column)
    for row in rows:
        table.add_row(
            row["bridge"], str(row["curve_members"]), str(row["point_connections"]),
            f"{row['ifc_to_results_s']:.1f}", f"{row['reaction_relative_error']:.1e}",
            ", ".join(f"{v:.2f}" for v in row["mid_span_moments_MNm"]),
            ", ".join(f"{v:.2f}" for v in row["hand_mid_span_moments_MNm"]),
            *((row["validation_ifc4x3"], row["validation_ifc4"]) if args.validate else ()),
        )
    Console().print(table)
    RESULTS.mkdir(exist_ok=True)
    path = RESULTS / "structural.json"
    path.write_text(json.dumps({"rows": rows}, indent=2))
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
