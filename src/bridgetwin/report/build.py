"""Assemble the report of a pipeline run from the files its stages wrote."""

from __future__ import annotations

import json
from collections import Counter
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from bridgetwin.report.figures import deviation_figure, plan_figure, timing_figure
from bridgetwin.report.html import Figure, Report, Table, write_report

if TYPE_CHECKING:
    from bridgetwin.pipeline import RunResult

#: The paper's Table 2 (semi-automated point cloud-to-BIM, 8-core workstation), minutes.
PAPER_MINUTES = {"segment": 40.0, "mesh": 90.0, "build": 20.0}

#: Mapping images shown in the report.
MAPPING_IMAGES = 4


def _matching_table(matching: dict) -> Table:
    status = Counter((m["class"], m["status"], m["kept"]) for m in matching.get("matches", []))
    rows = []
    for name in matching.get("classes", []):
        accepted = status[(name, "accepted", True)]
        uncertain_kept = status[(name, "uncertain", True)]
        uncertain_dropped = status[(name, "uncertain", False)]
        rows.append([name, accepted, uncertain_kept, uncertain_dropped])
    sections = matching.get("cross_sections", {})
    return Table(
        "Matches per class",
        ["class", "accepted (score > t1)", "uncertain, kept", "uncertain, rejected"],
        rows,
        f"{sections.get('count', 0)} cross-sections of {sections.get('thickness', 0)} m; "
        f"{matching.get('operations', 0)} matching operations",
    )


def _segmentation_tables(evaluation) -> list[Table]:
    data = evaluation.to_dict()
    table1 = Table(
        "Segmentation against the truth (the paper's Table 1)",
        ["measure", "value"],
        [[key, data[key]] for key in ("sections", "operations", "success", "failure", "success_rate", "miou") if key in data],
        "paper: 99.0 % and 98.5 % success on two 350-380 m box-girder bridges",
    )
    iou = Table(
        "IoU per class and instances",
        ["class", "IoU", "instances found", "instances true"],
        [[name, value, *data["instances"].get(name, ["", ""])] for name, value in data["iou"].items()],
    )
    return [table1, iou]


def _percent(value) -> str | float:
    return "" if value is None else round(100 * value, 1)


def _deviation_table(rows) -> Table:
    body = [
        [
            f"{r.class_name}_{r.instance}",
            r.method,
            r.watertight,
            "" if r.mean_deviation is None else round(100 * r.mean_deviation, 2),
            "" if r.p95_deviation is None else round(100 * r.p95_deviation, 2),
            "" if r.volume is None else round(r.volume, 2),
            "" if r.true_volume is None else round(r.true_volume, 2),
            _percent(r.volume_error),
            "" if r.true_volume_above_ground is None else round(r.true_volume_above_ground, 2),
            _percent(r.volume_error_above_ground),
            _percent(r.surface_from_points),
            _percent(r.surface_from_design),
            r.triangles,
            r.error or "",
        ]
        for r in rows
    ]
    return Table(
        "Meshes: deviation of the points from their mesh",
        ["instance", "method", "watertight", "mean [cm]", "p95 [cm]", "volume [m3]", "true volume [m3]",
         "volume error [%]", "true volume above ground [m3]", "error above ground [%]",
         "surface from points [%]", "surface from design [%]", "triangles", "error"],
        body,
        "paper: 7.5 cm mean deviation (Cyclone 3DR), < 1 cm for planar elements; with truth, the volume "
        "against the whole true element and against its part above the ground surface (never scanned below)",
    )


def _timing_table(times) -> Table:
    rows = []
    for name, seconds, peak in times.steps:
        paper = PAPER_MINUTES.get(name)
        rows.append([name, round(seconds, 2), round(peak), "" if paper is None else paper])
    total = times.total
    rows.append(["total", round(total, 2), "", sum(PAPER_MINUTES.values())])
    return Table(
        "Time per step (the paper's Table 2)",
        ["step", "seconds", "peak memory [MiB]", "paper [min]"],
        rows,
        "paper: 2.5 h from point cloud to IFC, of which 20 min partition meshing and over an hour of manual refinement",
    )


def _validation(ifc_path: Path, express_rules: bool) -> tuple[Table, dict[str, Any]]:
    import ifcopenshell
    import ifcopenshell.validate
    from ifctester import ids

    model = ifcopenshell.open(str(ifc_path))
    logger = ifcopenshell.validate.json_logger()
    ifcopenshell.validate.validate(model, logger, express_rules=express_rules)
    errors = [s for s in logger.statements if s.get("level", "error") != "info"]
    specification = ids.open(str(Path(__file__).resolve().parents[1] / "data" / "ids" / "bridgetwin.ids"))
    specification.validate(model)
    failed = [s.name for s in specification.specifications if not s.status]
    result = {
        "schema": model.schema,
        "schema_errors": len(errors),
        "express_rules": express_rules,
        "ids_specifications": len(specification.specifications),
        "ids_failed": failed,
        "elements": len(model.by_type("IfcElement")),
        "size_bytes": ifc_path.stat().st_size,
    }
    rows = [
        ["schema", model.schema],
        ["schema" + (" and where-rule" if express_rules else "") + " errors (ifcopenshell.validate)", len(errors)],
        ["IDS specifications passed", f"{len(specification.specifications) - len(failed)} of {len(specification.specifications)}"],
        ["elements", result["elements"]],
        ["file size [MB]", round(result["size_bytes"] / 1e6, 2)],
    ]
    if failed:
        rows.append(["IDS failed", ", ".join(failed)])
    return Table("Validation of the IFC model", ["check", "result"], rows), result


def _deviation_picture(project, cloud, limit: float = 0.05) -> bytes | None:
    from bridgetwin.axis.frame import axis_frame
    from bridgetwin.evaluate.mesh import point_mesh_distance
    from bridgetwin.io.axis import read_axis_csv
    from bridgetwin.io.mesh import read_mesh
    from bridgetwin.mesh.stage import instances

    if not project.axis_used.is_file():
        return None
    frame = axis_frame(read_axis_csv(project.axis_used))
    rng = np.random.default_rng(0)
    sth, distance = [], []
    for name, number, members in instances(cloud):
        path = project.meshes / f"{name}_{number}.ply"
        if not path.is_file():
            continue
        mesh = read_mesh(path)
        pick = members if len(members) <= 3000 else rng.choice(members, 3000, replace=False)
        # a coarse subdivision is enough for a picture and several times faster
        distance.append(point_mesh_distance(cloud.xyz[pick], mesh.vertices, mesh.faces, max_edge=0.5))
        sth.append(frame.to_sth(cloud.xyz[pick]))
    if not sth:
        return None
    return deviation_figure(np.concatenate(sth), np.concatenate(distance), limit)


def project_report(result: RunResult) -> Path:
    """Write ``report.html`` and ``report.json`` for a pipeline run; returns the HTML path."""
    from bridgetwin.evaluate.mesh import evaluate_folder
    from bridgetwin.io import read_cloud
    from bridgetwin.io.axis import read_axis_csv

    project = result.project
    labeled = read_cloud(project.labeled)
    matching = json.loads((project.segmented / "matching.json").read_text())
    tables = [_timing_table(result.times), _matching_table(matching)]
    data: dict[str, Any] = {
        "stages_run": result.ran,
        "stages_reused": result.reused,
        "summaries": result.summaries,
        "times": result.times.as_dict(),
    }
    if project.truth is not None:
        from bridgetwin.evaluate.segmentation import evaluate_files

        evaluation = evaluate_files(project.labeled, project.prepared)
        tables.extend(_segmentation_tables(evaluation))
        data["segmentation"] = evaluation.to_dict()
    deviation_rows = evaluate_folder(project.meshes, labeled, project.truth, sample=3000)
    tables.append(_deviation_table(deviation_rows))
    data["meshes"] = [row.to_dict() for row in deviation_rows]
    validation_table, validation = _validation(project.ifc, project.report_options.express_rules)
    tables.append(validation_table)
    data["validation"] = validation

    figures = [Figure("Time per step", timing_figure([(n, s) for n, s, _ in result.times.steps]))]
    if project.axis_used.is_file():
        axis = read_axis_csv(project.axis_used).points
        figures.append(Figure("Axis in plan", plan_figure(labeled.xyz, axis, np.round(labeled.xyz.min(axis=0), -1)), "the estimated (or given) bridge axis over the prepared cloud"))
    picture = _deviation_picture(project, labeled)
    if picture is not None:
        figures.append(Figure("Deviation of the points from their meshes", picture, "unrolled along the axis; colour = distance, metres"))
    mappings = sorted((project.segmented / "sections").glob("*_mapping.png"))
    for path in mappings[:: max(1, len(mappings) // MAPPING_IMAGES)][:MAPPING_IMAGES]:
        figures.append(Figure(f"Mapping image {path.stem}", path.read_bytes(), "matched pixels in red"))

    facts = {
        "project": project.name,
        "input cloud": str(project.cloud),
        "points prepared": len(labeled),
        "IFC model": str(project.ifc),
        "stages run": ", ".join(result.ran) or "none (all reused)",
    }
    from bridgetwin.structural.files import read_report_parts

    structural = read_report_parts(project.output / "structural")
    if structural is not None:  # the last `bridgetwin analyse` of this project
        facts.update({f"structural: {key}": value for key, value in structural[0].items()})
        tables.extend(structural[1])
        figures.extend(structural[2])
    report = Report(f"bridgetwin report: {project.name}", facts, tables, figures, data)
    html_path, _ = write_report(report, project.report)
    return html_path
