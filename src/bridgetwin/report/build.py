"""Assemble the report of a pipeline run from the files its stages wrote.

The report is written for the engineer who receives the model: chapters on what was
built, how well the points were sorted into elements (segmentation quality), how close the
element shapes are to the points and to the truth (geometry accuracy), whether the IFC
file is valid, and what the run cost in time and memory. Every count has one name and one
definition (:func:`counts`), and every path is relative to the project folder.
"""

from __future__ import annotations

import os
from collections import Counter
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from bridgetwin.core.run import RunProject, RunResult
from bridgetwin.report.figures import (
    ClassColours,
    MeshPart,
    View,
    cloud_figure,
    deviation_figure,
    model_figure,
    plan_figure,
    section_figure,
    timing_figure,
    volume_figure,
)
from bridgetwin.report.html import Figure, Report, Section, Table, write_report

#: The BridgeTwin paper's semi-automated workflow (8-core workstation), minutes per step.
PAPER_MINUTES = {"segment": 40.0, "mesh": 90.0, "build": 20.0}

#: Cross-sections shown with their mapping image and labeled points.
MAPPING_IMAGES = 4

#: Points of an element sampled for the deviation picture, and its colour limit (metres).
DEVIATION_SAMPLE = 3000
DEVIATION_LIMIT = 0.05


# --- inputs ---------------------------------------------------------------------------


def relative(path: str | Path | None, base: Path) -> str:
    """``path`` relative to the project folder ``base`` (``../`` where it lies outside),
    with forward slashes; "" for None."""
    if path is None:
        return ""
    return Path(os.path.relpath(Path(path).resolve(), base.resolve())).as_posix()


def relative_paths(value: Any, base: Path) -> Any:
    """``value`` (JSON-like) with every absolute path string made relative to ``base``."""
    if isinstance(value, dict):
        return {k: relative_paths(v, base) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [relative_paths(v, base) for v in value]
    if isinstance(value, Path) or (isinstance(value, str) and os.path.isabs(value) and "\n" not in value):
        return relative(value, base)
    return value


@dataclass(frozen=True)
class RunFiles:
    """What the report reads of a run, read once.

    cloud : the labeled PointCloud; sth : (N, 3) station, offset, height of its points
    (None without an axis); matching : the segment stage's matching table; sections :
    its section image index; meshes : the mesh index records with their ElementMesh
    (None for a failed instance)
    """

    cloud: Any
    sth: np.ndarray | None
    matching: dict
    sections: list[dict]
    instances: list[dict]
    meshes: list[tuple[dict, Any]]
    axis_points: np.ndarray | None

    @classmethod
    def read(cls, project: RunProject) -> RunFiles:
        from bridgetwin.axis.frame import axis_frame
        from bridgetwin.io import read_cloud
        from bridgetwin.io.axis import read_axis_csv

        segment, mesh = project.outputs.segment, project.outputs.mesh
        cloud = read_cloud(segment.labeled)
        sth = axis_points = None
        if project.axis_used.is_file():
            alignment = read_axis_csv(project.axis_used)
            axis_points = alignment.points
            sth = axis_frame(alignment).to_sth(cloud.xyz)
        matching = segment.read_matching()
        sections = segment.read_sections() if segment.section_index.is_file() else []
        instances = segment.read_instances() if segment.instances.is_file() else []
        meshes = mesh.read_meshes()
        return cls(cloud, sth, matching, sections, instances, meshes, axis_points)

    def names(self, pick: np.ndarray | slice = slice(None)) -> np.ndarray:
        """(n,) class name of the points ``pick``."""
        table = np.array([self.cloud.classes.get(k, f"class_{k}") for k in range(256)], dtype=object)
        return table[np.asarray(self.cloud.label)[pick].astype(np.int64)]


# --- counts -----------------------------------------------------------------------------


def counts(matching: dict, evaluation: dict | None) -> dict[str, dict[str, Any]]:
    """Every count the report gives, by one name each: value and what it counts.

    The segment stage's ``operations`` are template searches; the evaluation's
    ``operations`` are class checks against the truth; the matches are what the searches
    found. They measure different things and are never called by one name.
    """
    config = matching.get("inputs", {}).get("config", {})
    config = config.get("match", config)  # the thresholds' group; flat in older folders
    t1, t2 = config.get("t1", "t1"), config.get("t2", "t2")
    matches = matching.get("matches", [])
    status = Counter((m["status"], m["kept"]) for m in matches)
    sections = matching.get("cross_sections", {}) or {}
    skew = (sections.get("skew") or {}).get("degrees") or [0.0, 0.0]
    turned = "" if not any(skew) else f", turned {skew[0]:g} and {skew[1]:g} degrees off square at the two ends"
    out = {
        "cross-sections cut": {
            "value": sections.get("count", 0),
            "meaning": f"slices across the axis, {sections.get('thickness', 0)} m thick, from the first point to the "
                       f"last{turned}",
        },
        "template searches": {
            "value": matching.get("operations", 0),
            "meaning": "one template (each of its mirrored sides counted once) looked for in one section image "
                       "that holds points within the bridge's extent",
        },
        "matches": {
            "value": len(matches),
            "meaning": f"places where a template scored at least {t2} (the review threshold)",
        },
        "matches accepted automatically": {
            "value": status[("accepted", True)],
            "meaning": f"matches scoring above {t1} (the acceptance threshold)",
        },
        "uncertain matches": {
            "value": status[("uncertain", True)] + status[("uncertain", False)],
            "meaning": f"matches scoring from {t2} to {t1}, decided by a person or by the project's "
                       f"'uncertain' policy ({config.get('uncertain', 'accept')})",
        },
        "matches kept": {
            "value": sum(1 for m in matches if m["kept"]),
            "meaning": "matches whose element pixels label points: the accepted ones and the uncertain ones kept",
        },
    }
    if evaluation is not None:
        out["sections checked"] = {
            "value": evaluation["sections"],
            "meaning": "cross-sections holding at least one point",
        }
        out["class checks"] = {
            "value": evaluation["operations"],
            "meaning": "one element class judged in one section checked: present in the truth or not, "
                       "found by the segmentation or not",
        }
        out["right checks"] = {
            "value": evaluation["success"],
            "meaning": "class checks where the class is present and found at the right place, or absent and not found",
        }
        out["wrong checks"] = {
            "value": evaluation["failure"],
            "meaning": "class checks where the class is missed, found where it is absent, or found at the wrong place",
        }
    return out


# --- chapters ---------------------------------------------------------------------------


def _pct(value: float | None, digits: int = 1) -> str | float:
    return "" if value is None else round(100 * value, digits)


def _round(value: float | None, digits: int = 2) -> str | float:
    return "" if value is None else round(value, digits)


def _label(name: str) -> str:
    return name.replace("_", " ")


def _model_section(files: RunFiles, colours: ClassColours, view: View, validation: dict) -> Section:
    parts = [MeshPart(r["class"], m.vertices, m.faces) for r, m in files.meshes if m is not None]
    failed = [f"{r['class']}_{r['instance']}" for r, m in files.meshes if m is None]
    figures = [
        Figure("The model, from its element meshes", model_figure(parts, colours, view),
               "oblique view from above, one colour per element class (legend below the picture); "
               "the scale bar holds for lengths parallel to the picture"),
    ]
    pick = np.random.default_rng(0).choice(len(files.cloud), min(len(files.cloud), 200_000), replace=False)
    pick.sort()
    figures.append(Figure("The labeled point cloud", cloud_figure(files.cloud.xyz[pick], files.names(pick), colours, view),
                          f"the same view, a sample of {len(pick):,} of the {len(files.cloud):,} points, coloured by "
                          "the class the segmentation gave them; grey points belong to no element"))
    if files.axis_points is not None:
        origin = view.origin
        plan_pick = pick[:: max(1, len(pick) // 80_000)]  # a stride of the random sample is random too
        figures.append(Figure("Plan with the bridge axis",
                              plan_figure(files.cloud.xyz[plan_pick], files.axis_points, origin,
                                          names=files.names(plan_pick), colours=colours),
                              "seen from above; stations are measured along the red axis from its start"))
    per_class = Counter(r["class"] for r, m in files.meshes if m is not None)
    paragraphs = [
        f"The model holds {validation.get('elements', sum(per_class.values()))} elements: "
        + ", ".join(f"{_label(c)} ({n})" for c, n in per_class.items()) + ".",
    ]
    if failed:
        paragraphs.append(f"{len(failed)} element(s) could not be meshed and are missing from the model: {', '.join(failed)}.")
    return Section("The model and the labeled point cloud", paragraphs, [], figures)


def _chosen_sections(matching: dict, limit: int = MAPPING_IMAGES) -> list[int]:
    """Cross-sections to show: first, greedily, those adding the most element classes not
    yet shown (so a pier and an abutment appear); then, within ``limit``, one typical one
    (with the most common set of classes, as in a span) in the middle of the longest run
    of typical sections (mid-span of the longest span)."""
    classes: dict[int, frozenset[str]] = {}
    for m in matching.get("matches", []):
        if m["kept"] and m["view"] == "cross":
            classes[int(m["section"])] = classes.get(int(m["section"]), frozenset()) | {m["class"]}
    if not classes:
        return []
    chosen: list[int] = []
    shown: set[str] = set()

    def spread(k: int, ends: tuple[int, ...] = ()) -> int:
        return min((abs(k - c) for c in (*chosen, *ends)), default=0)

    while len(chosen) < limit:
        left = sorted(set(classes) - set(chosen))
        best = max(left, key=lambda k: (len(classes[k] - shown), spread(k)), default=None)
        if best is None or not classes[best] - shown:
            break
        chosen.append(best)
        shown |= classes[best]
    common = Counter(classes.values()).most_common(1)[0][0]
    typical = sorted(k for k, v in classes.items() if v == common)
    # the middle of the longest run of typical sections: farthest from every other one
    others = tuple(k for k, v in classes.items() if v != common) + (min(classes), max(classes))
    if len(chosen) < limit and set(typical) - set(chosen):
        chosen.append(max(sorted(set(typical) - set(chosen)), key=lambda k: spread(k, others)))
    return sorted(chosen)


def _section_figures(project: RunProject, files: RunFiles, colours: ClassColours) -> list[Figure]:
    import cv2

    if files.sth is None:
        return []
    index = {(r["view"], r["section"]): r for r in files.sections}
    figures = []
    for k in _chosen_sections(files.matching):
        record = index.get(("cross", k))
        if record is None:
            continue
        path = project.outputs.segment.section_image(record["file"], mapping=True)
        if not path.is_file():
            continue
        bgr = cv2.imread(str(path), cv2.IMREAD_COLOR)
        if bgr is None:
            continue
        rgb = bgr[:, :, ::-1]
        px, (h, w) = record["pixel_size"], rgb.shape[:2]
        extent = (record["t0"], record["t0"] + w * px, record["h0"] - h * px, record["h0"])
        half = 0.5 * float(record.get("thickness", files.matching.get("cross_sections", {}).get("thickness", 1.0)))
        inside = np.flatnonzero(np.abs(files.sth[:, 0] - record["station"]) < half)
        classes = sorted({m["class"] for m in files.matching["matches"]
                          if m["kept"] and m["view"] == "cross" and m["section"] == k})
        figures.append(Figure(
            f"Cross-section at station {record['station']:.1f} m",
            section_figure(rgb, extent, files.sth[inside][:, 1:], files.names(inside), colours),
            f"section {k}, {2 * half:g} m thick; matched here: {', '.join(_label(c) for c in classes)}. Left: the image "
            "the templates were matched on; right: its points coloured by the class they were given",
        ))
    return figures


def _segmentation_section(project: RunProject, files: RunFiles, colours: ClassColours,
                          evaluation: dict | None, numbers: dict) -> Section:
    matching = files.matching
    config = matching.get("inputs", {}).get("config", {})
    config = config.get("match", config)  # the thresholds' group; flat in older folders
    t1, t2 = config.get("t1"), config.get("t2")
    status = Counter((m["class"], m["status"], m["kept"]) for m in matching.get("matches", []))
    found = Counter(i["class"] for i in files.instances)
    columns = ["class", "matches accepted automatically", "uncertain, kept", "uncertain, rejected", "elements found"]
    if evaluation is not None:
        columns += ["elements in the truth", "points right [%]"]
    rows = []
    classes = list(matching.get("classes", []))
    if evaluation is not None:
        classes += [c for c in evaluation["iou"] if c not in classes]
    for name in classes:
        row = [_label(name), status[(name, "accepted", True)], status[(name, "uncertain", True)],
               status[(name, "uncertain", False)], found.get(name, 0)]
        if evaluation is not None:
            row += [evaluation["instances"].get(name, ["", ""])[1], _pct(evaluation["iou"].get(name))]
        rows.append(row)
    per_class = Table("What was found, per element class", columns, rows,
                      f"{numbers['template searches']['value']} template searches gave {numbers['matches']['value']} "
                      f"matches, of which {numbers['matches kept']['value']} were kept")
    terms = {
        "match": f"a place in a section image where a template of the element, with its surroundings, fits: "
                 f"its score (0 to 1, 1 = a perfect fit) is at least {t2}",
        "accepted automatically": f"a match scoring above {t1}; it labels the points under its element pixels",
        "uncertain": f"a match scoring from {t2} to {t1}: a person decides in `bridgetwin review`, or the project's "
                     f"policy (here: {config.get('uncertain', 'accept')}) does",
        "element found": "a separate instance (one pier, one bearing) formed from the labeled points",
    }
    paragraphs = [
        "The point cloud is cut into thin slices across the bridge axis. Each slice becomes an image, and "
        "templates of the element classes (a drawn cross-section of each element with its surroundings) are "
        "looked for in it. Where a template fits, the points under the element part of the template get its class.",
    ]
    tables = [per_class]
    if evaluation is not None:
        terms["points right"] = ("of the points that are truly of the class or were labeled as it, the share that "
                                 "is both (intersection over union, IoU; 100 % = every point right)")
        terms["class check"] = numbers["class checks"]["meaning"]
        share = evaluation["success"] / max(evaluation["operations"], 1)
        paragraphs.append(
            f"Against the ground truth, {100 * share:.1f} % of the {evaluation['operations']} class checks are right "
            f"(the BridgeTwin paper reports 99.0 % and 98.5 % on two 350-380 m box-girder bridges), and on average "
            f"{100 * evaluation['miou']:.1f} % of an element class's points are right."
        )
        truth_rows = [
            ["sections checked", evaluation["sections"]],
            ["class checks (sections checked x classes)", evaluation["operations"]],
            ["right: present and found at the right place", evaluation["tp"]],
            ["right: absent and not found", evaluation["tn"]],
            ["wrong: found where absent, or at the wrong place", evaluation["fp"]],
            ["wrong: present but missed", evaluation["fn"]],
            ["share of class checks right [%]", _pct(share)],
            ["points right, mean over the classes [%]", _pct(evaluation["miou"])],
        ]
        from bridgetwin.evaluate.segmentation import SegmentationEvalConfig

        rule = SegmentationEvalConfig()
        tables.append(Table("Checks against the ground truth", ["check", "count"], truth_rows,
                            f"a class is present in a section when at least {rule.min_points} of its true points lie "
                            f"there, and found when at least {rule.min_points} points there were labeled as it; found "
                            f"at the right place when at least {100 * rule.min_precision:g} % of those are truly of the class"))
    else:
        paragraphs.append("No ground truth was given ([project] truth), so the segmentation is not checked against one.")
    tables.append(Table("How things are counted", ["count", "value", "what it counts"],
                        [[name, c["value"], c["meaning"]] for name, c in numbers.items()]))
    return Section("Segmentation quality", paragraphs, tables, _section_figures(project, files, colours), terms)


def _deviation_picture(files: RunFiles) -> bytes | None:
    from bridgetwin.evaluate.mesh import point_mesh_distance
    from bridgetwin.mesh.objects import instances

    if files.sth is None:
        return None
    meshes = {f"{r['class']}_{r['instance']}": m for r, m in files.meshes if m is not None}
    rng = np.random.default_rng(0)
    sth, distance = [], []
    for name, number, members in instances(files.cloud):
        mesh = meshes.get(f"{name}_{number}")
        if mesh is None:
            continue
        pick = members if len(members) <= DEVIATION_SAMPLE else rng.choice(members, DEVIATION_SAMPLE, replace=False)
        # a coarse subdivision is enough for a picture and several times faster
        distance.append(point_mesh_distance(files.cloud.xyz[pick], mesh.vertices, mesh.faces, max_edge=0.5))
        sth.append(files.sth[pick])
    if not sth:
        return None
    return deviation_figure(np.concatenate(sth), np.concatenate(distance), DEVIATION_LIMIT)


def _geometry_section(files: RunFiles, rows, truth: bool) -> Section:
    deviation_columns = ["element", "method", "closed", "points", "mean distance [cm]", "95 % of points within [cm]"]
    if truth:
        deviation_columns += ["mesh to true surface, mean [cm]", "mesh to true surface, 95 % within [cm]"]
    deviation_columns += ["surface on points [%]", "surface from design [%]", "triangles", "problem"]
    body = []
    for r in rows:
        row = [f"{_label(r.class_name)} {r.instance}", r.method, r.watertight, r.points,
               _pct(r.mean_deviation, 2), _pct(r.p95_deviation, 2)]
        if truth:
            row += [_pct(r.truth_mean, 2), _pct(r.truth_p95, 2)]
        row += [_pct(r.surface_from_points, 0), _pct(r.surface_from_design, 0), r.triangles, r.error or ""]
        body.append(row)
    tables = [Table("Distance of the points from their element's mesh", deviation_columns, body,
                    "the BridgeTwin paper reports 7.5 cm mean deviation (Cyclone 3DR) and under 1 cm for planar elements")]
    terms = {
        "mesh": "the closed surface of one element, made from its points; the IFC model carries it",
        "closed": "the mesh encloses a volume without holes (watertight), so its volume is defined",
        "mean distance": "average distance from the element's points to its mesh (a sample of up to 3000 points)",
        "95 % of points within": "the distance that 95 % of those points do not exceed",
        "surface from design": "share of the mesh surface completed from the template's design section where no "
                               "point was seen (a box girder's cell, a pavement's underside, a bearing's hidden faces)",
    }
    paragraphs = ["Each element's shape is a closed mesh made from its points, by sweeping its cross-section along "
                  "the axis (sweep) or from its point cells (partition)."]
    figures = []
    picture = _deviation_picture(files)
    if picture is not None:
        figures.append(Figure("Distance of the points from their meshes", picture,
                              "all elements unrolled along the axis (station against height); colour bar: distance in cm, "
                              f"{100 * DEVIATION_LIMIT:g} cm and more in dark red"))
    with_truth = [r for r in rows if r.true_volume is not None]
    if truth and with_truth:
        terms["mesh to true surface"] = ("distance from points spread over the mesh to the surface of the true element "
                                         "of the same class and number; where the segmentation numbered the elements of "
                                         "a class in another order than the truth, it compares different "
                                         "elements and shows metres")
        terms["volume error"] = "(volume of the mesh - true volume) / true volume; negative = the mesh is too small"
        terms["part above the ground"] = ("the true element less what lies below the terrain; a scan never sees below "
                                          "the ground, so this is the fair comparison for piers and abutments")
        volume_rows = [[f"{_label(r.class_name)} {r.instance}", _round(r.volume), _round(r.true_volume), _pct(r.volume_error),
                        _round(r.true_volume_above_ground), _pct(r.volume_error_above_ground)] for r in with_truth]
        tables.append(Table("Volume per element",
                            ["element", "mesh volume [m3]", "true volume [m3]", "volume error [%]",
                             "true volume above the ground [m3]", "volume error above the ground [%]"],
                            volume_rows, "an empty cell: the mesh is not closed, or the truth has no such part"))
        figures.append(Figure("Volume error per element",
                              volume_figure([f"{r.class_name} {r.instance}" for r in with_truth],
                                            [r.volume_error for r in with_truth],
                                            [r.volume_error_above_ground for r in with_truth]),
                              "bars left of zero: the mesh holds less volume than the true element"))
        # elements standing in the ground end at its surface: a mesh is compared with the
        # true element's part above it (the whole element, for one clear of the ground)
        errors = [abs(r.volume_error if r.volume_error_above_ground is None else r.volume_error_above_ground)
                  for r in with_truth if r.volume_error is not None]
        if errors:
            paragraphs.append(f"Against the truth (its part above the ground, where it has one), the median volume "
                              f"error is {100 * float(np.median(errors)):.1f} % (largest {100 * max(errors):.1f} %).")
    elif not truth:
        paragraphs.append("No ground truth was given, so volumes are not compared with true ones.")
    return Section("Geometry accuracy", paragraphs, tables, figures, terms)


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
        "schema_identifier": model.schema_identifier,
        "schema_errors": len(errors),
        "express_rules": express_rules,
        "ids_specifications": len(specification.specifications),
        "ids_failed": failed,
        "elements": len(model.by_type("IfcElement")),
        "size_bytes": ifc_path.stat().st_size,
    }
    rows = [
        ["schema", model.schema_identifier],
        ["schema" + (" and rule" if express_rules else "") + " errors found by IfcOpenShell", len(errors)],
        ["bridgetwin's information requirements (IDS) met", f"{len(specification.specifications) - len(failed)} of {len(specification.specifications)}"],
        ["elements", result["elements"]],
        ["file size [MB]", round(result["size_bytes"] / 1e6, 2)],
    ]
    if failed:
        rows.append(["requirements not met", ", ".join(failed)])
    return Table("Validation of the IFC model", ["check", "result"], rows), result


def _time_section(result: RunResult) -> Section:
    from bridgetwin.evaluate.timing import METHODS

    rows = []
    for record in result.times.steps:
        paper = PAPER_MINUTES.get(record.name, "")
        rows.append([record.name, "reused" if record.reused else "ran", round(record.seconds, 2),
                     _round(record.peak_rss_mib, 0), _round(record.added_mib, 0), paper])
    rows.append(["total", "", round(result.times.total, 2), _round(result.times.peak_rss_mib, 0), "", sum(PAPER_MINUTES.values())])
    detail = result.summaries.get("segment", {}).get("timings", {})
    note = ("published reference: the BridgeTwin paper's semi-automated workflow took 2.5 h from point cloud to IFC on "
            "an 8-core workstation, of which 20 min partition meshing and over an hour of manual refinement")
    if detail:
        note = "segment in detail: " + ", ".join(f"{k} {v:.1f} s" for k, v in detail.items()) + ". " + note
    methods = sorted({r.method for r in result.times.steps})
    terms = {
        "seconds": "wall-clock time of the step; a reused step shows the time of the run that made its output",
        "peak memory": "the highest resident memory (RSS, the RAM the bridgetwin process holds) while the step ran, "
                       "including what earlier steps still hold",
        "added": "how far the step raised the memory above its level when the step began: what the step itself needed",
        "measured with": "; ".join(f"{m}: {METHODS[m]}" for m in methods),
    }
    table = Table("Time and memory per step",
                  ["step", "this run", "seconds", "peak memory [MiB]", "added by the step [MiB]", "published reference [min]"],
                  rows, note)
    figure = Figure("Time and memory per step", timing_figure(result.times.steps),
                    "left: seconds per step; right: peak resident memory during the step, and the part the step added")
    return Section("Time and memory", [
        "Time and memory of each step of this run, on this machine. The report itself is written after the steps "
        "and is not included.",
    ], [table], [figure], terms)


def _structural_section(project: RunProject, base: Path) -> Section | None:
    from bridgetwin.structural.folder import read_report_parts

    structural = read_report_parts(project.outputs.structural.folder)
    if structural is None:  # no `bridgetwin analyse` of this project yet
        return None
    facts, tables, figures = structural
    facts = relative_paths(facts, base)
    model = Table("Structural model", ["item", "value"], [[k, v] for k, v in facts.items()])
    return Section("Structural analysis", ["From the last `bridgetwin analyse` of this project."],
                   [model, *tables], list(figures))


def project_report(result: RunResult) -> Path:
    """Write ``report.html`` and ``report.json`` for a pipeline run; returns the HTML path."""
    from bridgetwin.evaluate.mesh import evaluate_folder

    project = result.project
    base = project.file.parent
    files = RunFiles.read(project)
    colours = ClassColours.from_table(files.cloud.classes)
    view = View.of_points(files.cloud.xyz[files.cloud.label > 0] if np.any(files.cloud.label > 0) else files.cloud.xyz)

    evaluation = None
    if project.truth is not None:
        from bridgetwin.evaluate.segmentation import evaluate_files

        evaluation = evaluate_files(project.labeled, project.prepared).to_dict()
    numbers = counts(files.matching, evaluation)
    deviation_rows = evaluate_folder(project.meshes, files.cloud, project.truth, sample=DEVIATION_SAMPLE)
    validation_table, validation = _validation(project.ifc, project.report_options.express_rules)

    sections = [
        _model_section(files, colours, view, validation),
        _segmentation_section(project, files, colours, evaluation, numbers),
        _geometry_section(files, deviation_rows, project.truth is not None),
        Section("IFC model checks", [f"The model is written in {validation['schema_identifier']} and checked against the schema "
                                     "and against bridgetwin's information requirements (IDS)."], [validation_table]),
        _time_section(result),
    ]
    structural = _structural_section(project, base)
    if structural is not None:
        sections.append(structural)

    data: dict[str, Any] = {
        "paths": "relative to the project folder (where project.toml lies)",
        "stages_run": result.ran,
        "stages_reused": result.reused,
        "summaries": relative_paths(result.summaries, base),
        "times": result.times.as_dict(),
        "counts": numbers,
        "meshes": [row.to_dict() for row in deviation_rows],
        "validation": validation,
    }
    if evaluation is not None:
        data["segmentation"] = evaluation
    facts = {
        "project": project.name,
        "input cloud": relative(project.cloud, base),
        "points prepared": len(files.cloud),
        "IFC model": relative(project.ifc, base),
        "stages run": ", ".join(result.ran) or "none (all reused)",
        "paths": "relative to the project folder",
    }
    report = Report(f"Bridge model report: {project.name}", facts, data=data, sections=sections)
    html_path, _ = write_report(report, project.report)
    return html_path
