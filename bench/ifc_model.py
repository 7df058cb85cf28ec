"""The built IFC model in the tools people open it with.

Run on demand (one model per run; a full pipeline run makes one, e.g. `bridgetwin demo`):
    .venv/bin/python bench/ifc_model.py MODEL.ifc [MORE.ifc ...] [--validate]

For each model:
- its size: bytes, elements, triangles, alignment segments, linear placements;
- IfcOpenShell: seconds to iterate every shape with ``ifcopenshell.geom.iterator``
  (world coordinates, one thread), with its default kernel (OpenCascade, which sews
  every closed face set into a solid: slow on meshes of thousands of triangles) and with
  ``hybrid-cgal-simple-opencascade``, and the triangles it produced;
- web-ifc (node, bench/webifc_stream.cjs): elements and triangles streamed, seconds,
  and the largest distance between the centre of an element's box as web-ifc places it
  and as IfcOpenShell does (web-ifc evaluates alignment arcs as polylines);
- with --validate: the result of the offline validator (shared/tools/ifc-validate).

Prints a table and writes bench/results/ifc_model.json.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
from rich.console import Console
from rich.table import Table

HERE = Path(__file__).resolve().parent
RESULTS = HERE / "results"
WEB_IFC = HERE.parent / "src" / "bridgetwin" / "web" / "vendor" / "node_modules" / "web-ifc"


def ifcopenshell_shapes(path: Path, library: str | None = None) -> tuple[float, dict[str, tuple[np.ndarray, np.ndarray]], int]:
    """(seconds, GlobalId -> (low, high) of the element's vertices, triangles) with the
    geometry ``library`` (None: IfcOpenShell's default)."""
    import ifcopenshell
    import ifcopenshell.geom

    from bridgetwin.model.alignment import quiet_kernel

    model = ifcopenshell.open(str(path))
    settings = ifcopenshell.geom.settings()
    settings.set("use-world-coords", True)
    boxes: dict[str, tuple[np.ndarray, np.ndarray]] = {}
    triangles = 0
    with quiet_kernel():
        started = time.perf_counter()
        extra = {"geometry_library": library} if library else {}
        iterator = ifcopenshell.geom.iterator(settings, model, 1, **extra)
        if iterator.initialize():
            while True:
                shape = iterator.get()
                if model.by_guid(shape.guid).is_a("IfcElement"):
                    verts = np.asarray(shape.geometry.verts, dtype=float).reshape(-1, 3)
                    boxes[shape.guid] = (verts.min(axis=0), verts.max(axis=0))
                    triangles += len(shape.geometry.faces) // 3
                if not iterator.next():
                    break
        seconds = time.perf_counter() - started
    return seconds, boxes, triangles


def web_ifc(path: Path) -> dict | None:
    if shutil.which("node") is None or not WEB_IFC.is_dir():
        return None
    run = subprocess.run(["node", str(HERE / "webifc_stream.cjs"), str(path), str(WEB_IFC)],
                         capture_output=True, text=True)
    if run.returncode != 0:
        return {"error": run.stderr.strip()}
    return json.loads(run.stdout)


def validate(path: Path) -> dict:
    tool = next((p for p in (HERE.parent.parent / "shared" / "tools" / "ifc-validate",
                             Path("/work/shared/tools/ifc-validate")) if p.exists()), None)
    if tool is None:
        return {"result": "validator not found"}
    started = time.perf_counter()
    run = subprocess.run([str(tool), str(path)], capture_output=True, text=True, env={**os.environ, "IFCVAL_QUIET": "1"})
    lines = [line.strip() for line in run.stdout.splitlines()]
    summary = next((line for line in lines if line.startswith("RESULT:")), "no RESULT line")
    schema = next((line for line in lines if line.startswith("[2] IFC schema")), "")
    return {"exit": run.returncode, "result": summary, "schema": schema, "seconds": time.perf_counter() - started}


def measure(path: Path, with_validation: bool) -> dict:
    import ifcopenshell

    model = ifcopenshell.open(str(path))
    elements = model.by_type("IfcElement")
    faces = sum(len(item.CoordIndex) for item in model.by_type("IfcTriangulatedFaceSet"))
    row: dict = {
        "file": str(path), "bytes": path.stat().st_size, "elements": len(elements), "triangles": faces,
        "alignment_segments": sum(1 for s in model.by_type("IfcAlignmentHorizontalSegment") if s.SegmentLength > 0),
        "linear_placements": sum(1 for e in elements if e.ObjectPlacement and e.ObjectPlacement.is_a("IfcLinearPlacement")),
    }
    seconds, boxes, triangles = ifcopenshell_shapes(path)
    row["ifcopenshell"] = {"seconds": seconds, "shapes": len(boxes), "triangles": triangles}
    cgal_seconds, _, _ = ifcopenshell_shapes(path, "hybrid-cgal-simple-opencascade")
    row["ifcopenshell"]["seconds_hybrid_cgal"] = cgal_seconds
    streamed = web_ifc(path)
    if streamed is not None and "error" not in streamed:
        worst = 0.0
        for guid, seen in streamed["by_element"].items():
            if guid in boxes:
                low, high = boxes[guid]
                centre = (np.asarray(seen["low"]) + np.asarray(seen["high"])) / 2
                worst = max(worst, float(np.abs(centre - (low + high) / 2).max()))
        row["web_ifc"] = {"elements": streamed["elements"], "triangles": streamed["triangles"],
                          "seconds": streamed["seconds"], "largest_offset_m": worst}
    else:
        row["web_ifc"] = streamed
    if with_validation:
        row["validation"] = validate(path)
    return row


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("models", nargs="+", type=Path)
    parser.add_argument("--validate", action="store_true", help="also run shared/tools/ifc-validate")
    args = parser.parse_args(argv)
    rows = [measure(path, args.validate) for path in args.models]
    table = Table(title="IFC model in IfcOpenShell and web-ifc")
    for column in ("model", "MB", "elements", "triangles", "align. seg.", "linear pl.", "IfcOpenShell s (OCC / CGAL)",
                   "web-ifc elements", "web-ifc triangles", "web-ifc s", "web-ifc offset m", "validation"):
        table.add_column(column)
    for row in rows:
        web = row.get("web_ifc") or {}
        table.add_row(
            Path(row["file"]).parent.name + "/" + Path(row["file"]).name, f"{row['bytes'] / 1e6:.2f}",
            str(row["elements"]), str(row["triangles"]), str(row["alignment_segments"]), str(row["linear_placements"]),
            f"{row['ifcopenshell']['seconds']:.2f} / {row['ifcopenshell']['seconds_hybrid_cgal']:.2f}",
            str(web.get("elements", "-")), str(web.get("triangles", "-")),
            f"{web['seconds']:.2f}" if "seconds" in web else "-",
            f"{web['largest_offset_m']:.3f}" if "largest_offset_m" in web else "-",
            row.get("validation", {}).get("result", "-"),
        )
    Console(width=200).print(table)
    RESULTS.mkdir(parents=True, exist_ok=True)
    (RESULTS / "ifc_model.json").write_text(json.dumps(rows, indent=1), encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())
