"""The structural stage from files: a project (or its output folder, or an IFC model) ->
``OUT/structural/`` (its layout: :class:`bridgetwin.structural.folder.StructuralOutput`).

Example::

    result = analyse_project("bridgetwin-demo")
    result.summary["combinations"]["DL"]["relative_error"]
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from bridgetwin.core.errors import InputFileError, describe_error
from bridgetwin.io.atomic import atomic_path
from bridgetwin.structural.config import StructuralOptions
from bridgetwin.structural.folder import StructuralOutput, report_parts

PERMANENT = {"self-weight": 1.0, "superimposed": 1.0}


@dataclass(frozen=True)
class AnalysisInputs:
    """What ``analyse`` reads: the IFC model, the axis file (or None) and where to write."""

    ifc: Path
    axis: Path | None
    output: StructuralOutput
    ontology: Path | None = None


@dataclass
class AnalysisResult:
    """What :func:`analyse_project` wrote and found."""

    output: StructuralOutput
    summary: dict
    model: object
    results: object


def resolve_inputs(project: str | Path) -> AnalysisInputs:
    """PROJECT may be a project file, a folder holding ``project.toml``, a project's output
    folder (holding ``bridge.ifc``) or an IFC file.

    >>> import tempfile
    >>> from pathlib import Path
    >>> ifc = Path(tempfile.mkdtemp()) / "bridge.ifc"
    >>> _ = ifc.write_text("")
    >>> inputs = resolve_inputs(ifc)
    >>> inputs.ifc == ifc, inputs.axis, inputs.output.folder.name
    (True, None, 'structural')
    """
    from bridgetwin.pipeline import ProjectOutputs, load_project

    path = Path(project)
    if path.is_dir() and (path / "project.toml").is_file():
        path = path / "project.toml"
    if path.is_file() and path.suffix.lower() == ".toml":
        loaded = load_project(path)
        if not loaded.ifc.is_file():
            raise InputFileError(f"{loaded.ifc}: the project has no IFC model yet; run `bridgetwin run {path}` first")
        axis = loaded.axis_used if loaded.axis_used.is_file() else None
        return AnalysisInputs(loaded.ifc, axis, loaded.outputs.structural, loaded.ontology)
    outputs = ProjectOutputs(path)
    if path.is_dir() and outputs.model.ifc.is_file():
        axis = outputs.segment.axis
        return AnalysisInputs(outputs.model.ifc, axis if axis.is_file() else None, outputs.structural)
    if path.is_file() and path.suffix.lower() == ".ifc":
        return AnalysisInputs(path, None, StructuralOutput(path.parent / "structural"))
    raise InputFileError(
        f"{path}: not a project: give a project.toml, a folder holding one (e.g. bridgetwin-demo), "
        "a project output folder with bridge.ifc, or an IFC file"
    )


def analyse_project(project: str | Path, options: StructuralOptions | None = None, say=lambda _: None) -> AnalysisResult:
    """Derive the analytical model of the project's IFC model, compute it and write the
    outputs of :class:`StructuralOutput`.

    >>> result = analyse_project("bridgetwin-demo")  # doctest: +SKIP
    >>> result.output.report  # doctest: +SKIP
    PosixPath('bridgetwin-demo/out/structural/report.html')
    """
    inputs = resolve_inputs(project)
    return analyse_ifc(inputs.ifc, inputs.output.folder, inputs.axis, inputs.ontology, options, say)


def analyse_ifc(ifc_path: str | Path, folder: str | Path, axis: str | Path | None = None, ontology_path=None,
                options: StructuralOptions | None = None, say=lambda _: None) -> AnalysisResult:
    """The whole stage on one IFC model; ``axis`` a .csv/.ifc axis in the project CRS or None.

    >>> result = analyse_ifc("out/bridge.ifc", "out/structural", axis="out/segment/axis.csv")  # doctest: +SKIP
    >>> sorted(result.summary["combinations"])[:2]  # doctest: +SKIP
    ['DL', 'DL+LM1 ...']
    """
    import ifcopenshell

    from bridgetwin.axis.read import read_alignment
    from bridgetwin.model.objects import write_ifc
    from bridgetwin.model.ifc4 import to_ifc4
    from bridgetwin.model.ontology import load_ontology
    from bridgetwin.structural.ifc import write_analytical_model
    from bridgetwin.structural.objects import derive_from_ifc
    from bridgetwin.structural.solve import permanent_cases, solve, traffic_cases

    options = options or StructuralOptions()
    ifc_path = Path(ifc_path)
    output = StructuralOutput(Path(folder))
    start = time.perf_counter()
    if not ifc_path.is_file():
        raise InputFileError(f"{ifc_path}: IFC model not found")
    try:
        model_file = ifcopenshell.open(str(ifc_path))
    except (ifcopenshell.Error, RuntimeError, OSError) as error:
        raise InputFileError(
            f"{ifc_path}: not a readable IFC file ({describe_error(error)}); give the bridge.ifc of `bridgetwin build`"
        ) from None
    if not model_file.schema_identifier.startswith("IFC4X3"):
        raise InputFileError(f"{ifc_path}: is {model_file.schema_identifier}; analyse reads the IFC 4.3 model of `bridgetwin build`")
    ontology = load_ontology(ontology_path)
    alignment = read_alignment(axis) if axis is not None else None
    analytical = derive_from_ifc(model_file, ontology, alignment, options, source=ifc_path.name)
    derived = time.perf_counter()
    say(f"analyse: {len(analytical.members)} members, {len(analytical.nodes)} nodes, {len(analytical.bearings)} bearings")
    cases = permanent_cases(analytical) | traffic_cases(analytical, options.traffic)
    combos = {"DL": dict(PERMANENT)}
    for name in cases:
        if name.startswith("LM1"):
            combos[f"DL+{name}"] = {**PERMANENT, name: 1.0}
    results = solve(analytical, cases, combos)
    solved = time.perf_counter()
    write_analytical_model(model_file, analytical, cases, results)
    output.folder.mkdir(parents=True, exist_ok=True)
    write_ifc(model_file, output.ifc)
    ifc4, _ = to_ifc4(model_file)
    write_ifc(ifc4, output.ifc4)
    written = time.perf_counter()
    summary = summarise(analytical, results, cases, options, ifc_path, axis)
    summary["timings"] = {
        "derive": derived - start, "solve": solved - derived, "write_ifc": written - solved,
        "ifc_to_results": solved - start, "total": written - start,
    }
    summary["outputs"] = {"ifc": str(output.ifc), "ifc4": str(output.ifc4), "report": str(output.report)}
    _write_json(output.summary, summary)
    png = along_axis_figure(summary)
    with atomic_path(output.figure) as tmp:
        tmp.write_bytes(png)
    _write_report(output, summary, png)
    return AnalysisResult(output, summary, analytical, results)


# --- summary ------------------------------------------------------------------------------


def summarise(model, results, cases, options: StructuralOptions, source, axis) -> dict:
    """A JSON-ready account of the model, its loads and results, and the hand check.

    >>> summary = summarise(model, results, cases, StructuralOptions(), "bridge.ifc", "axis.csv")  # doctest: +SKIP
    >>> summary["combinations"]["DL"]["relative_error"] < 1e-6  # doctest: +SKIP
    True
    """
    from bridgetwin.structural.handcalc import continuous_beam

    members = [m for m in model.members if m.kind != "bearing"]
    ifc_members = len(members)
    summary: dict = {
        "source": str(source),
        "axis": str(axis) if axis is not None else "fitted to the deck",
        "model": {
            "curve_members": ifc_members,
            "point_connections": len(model.nodes) - len(model.bearings),
            "member_connections": 2 * ifc_members,
            "deck_members": len(model.deck_members),
            "column_members": sum(m.kind == "column" for m in model.members),
            "rigid_links": sum(m.kind == "link" for m in model.members),
            "sections": len({m.section for m in members if m.kind in ("deck", "column")}),
            "support_stations": model.support_stations.tolist(),
            "spans": model.span_lengths.tolist(),
            "carriageway": model.carriageway,
            "lanes": options.traffic.lanes(model.carriageway),
            "bearings": [
                {"element": b.element, "condition": b.condition, "stands_on": b.stands_on,
                 "stiffness": [b.longitudinal_stiffness, b.transverse_stiffness, b.vertical_stiffness]}
                for b in model.bearings
            ],
            "supports": [{"element": s.element, "node": model.nodes[s.node].name} for s in model.supports],
            "deck_sections": [
                {"stations": list(model.members[i].stations), **model.sections[model.members[i].section].as_dict()}
                for i in model.deck_members
            ],
            "materials": {
                name: {"E": m.youngs_modulus, "G": m.shear_modulus, "nu": m.poisson_ratio, "density": m.mass_density}
                for name, m in model.materials.items()
            },
            "notes": list(model.notes),
        },
        "loads": {
            "self-weight": cases["self-weight"].total(model),
            "superimposed": cases["superimposed"].total(model),
            "traffic": {
                "model": "EN 1991-2 LM1, alpha = 1",
                "line_udl": options.traffic.line_udl(model.carriageway),
                "tandem_axle": options.traffic.tandem_axle(model.carriageway),
                "axle_spacing": options.traffic.axle_spacing,
            },
        },
        "combinations": {},
    }
    for name, combo in results.combos.items():
        summary["combinations"][name] = {
            "factors": results.factors[name],
            "total_load": combo.total_load,
            "reaction_sum": combo.reaction_sum,
            "relative_error": combo.relative_error,
            "reactions": [
                {"element": model.supports[k].element, "node": model.nodes[model.supports[k].node].name,
                 "FX": v[0], "FY": v[1], "FZ": v[2], "MX": v[3], "MY": v[4], "MZ": v[5]}
                for k, v in combo.reactions.items()
            ],
            "deck": {
                "station": combo.deck_station.tolist(), "moment": combo.deck_moment.tolist(),
                "shear": combo.deck_shear.tolist(), "deflection": combo.deck_deflection.tolist(),
            },
            "pier_axial": combo.column_axial,
            "max_moment": float(combo.deck_moment.max()),
            "min_moment": float(combo.deck_moment.min()),
            "max_deflection": float(combo.deck_deflection.min()),
        }
    lines = model.support_stations
    deck_start = min(model.members[i].stations[0] for i in model.deck_members)
    deck_end = max(model.members[i].stations[1] for i in model.deck_members)
    deck_length = deck_end - deck_start
    w = (cases["self-weight"].total(model) - _column_and_bearing_weight(model)
         + cases["superimposed"].total(model)) / deck_length
    hand = continuous_beam(np.diff(lines), w, (lines[0] - deck_start, deck_end - lines[-1]))
    dl = results.combos["DL"]
    spans = []
    for k in range(len(lines) - 1):
        middle = 0.5 * (lines[k] + lines[k + 1])
        fe_mid = float(np.interp(middle, dl.deck_station, dl.deck_moment))
        traffic = results.combos.get(f"DL+LM1 span {k + 1}")
        spans.append({
            "span": k + 1, "length": float(lines[k + 1] - lines[k]), "mid_station": float(middle),
            "moment_DL": fe_mid, "hand_moment_DL": float(hand.mid_moments[k]),
            "hand_relative_difference": (fe_mid - hand.mid_moments[k]) / abs(hand.mid_moments[k]),
            "moment_DL_LM1": float(np.interp(middle, traffic.deck_station, traffic.deck_moment)) if traffic else None,
        })
    summary["spans"] = spans
    summary["hand_model"] = {
        "what": "continuous beam on rigid supports at the support lines, uniform deck dead load (three-moment equation)",
        "w": w, "support_moments": hand.support_moments.tolist(), "reactions": hand.reactions.tolist(),
    }
    summary["max_relative_error"] = max(c["relative_error"] for c in summary["combinations"].values())
    return summary


def _column_and_bearing_weight(model) -> float:
    total = sum(p.value for p in model.point_loads if p.case == "self-weight")
    for load in model.line_loads:
        if load.case == "self-weight" and model.members[load.member].kind != "deck":
            total += load.value * model.length(load.member)
    return total


def _write_json(path: Path, data: dict) -> None:
    with atomic_path(path) as tmp:
        tmp.write_text(json.dumps(data, indent=1, default=_jsonable), encoding="utf-8")


def _jsonable(value):
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    return str(value)


# --- report -------------------------------------------------------------------------------


def along_axis_figure(summary: dict) -> bytes:
    """Bending moment, shear and deflection of the deck along the axis: dead load, and the
    envelope of dead load + LM1 over the span placements.

    >>> png = along_axis_figure(result.summary)  # doctest: +SKIP
    >>> png[:4]  # doctest: +SKIP
    b'\\x89PNG'
    """
    from bridgetwin.report.figures import _png, _pyplot

    plt = _pyplot()
    combos = summary["combinations"]
    dl = combos["DL"]["deck"]
    traffic = [c["deck"] for name, c in combos.items() if name != "DL"]
    s = np.asarray(dl["station"])
    figure, axes = plt.subplots(3, 1, figsize=(8, 8), sharex=True)
    for ax, key, scale, unit in (
        (axes[0], "moment", 1e-6, "M [MN m]"), (axes[1], "shear", 1e-6, "V [MN]"), (axes[2], "deflection", 1e3, "w [mm]"),
    ):
        ax.plot(s, np.asarray(dl[key]) * scale, "k-", lw=1.5, label="dead load (G)")
        if traffic:
            values = np.asarray([t[key] for t in traffic]) * scale
            ax.fill_between(s, values.min(axis=0), values.max(axis=0), color="tab:orange", alpha=0.35, label="G + LM1 envelope")
        for line in summary["model"]["support_stations"]:
            ax.axvline(line, color="0.6", lw=0.8, ls="--")
        ax.set_ylabel(unit)
        ax.grid(alpha=0.3)
    axes[0].invert_yaxis()  # engineers draw sagging moments downwards
    axes[0].legend(loc="best", fontsize=8)
    axes[2].set_xlabel("station s [m]")
    figure.suptitle("Deck along the axis")
    return _png(figure)


def _write_report(output: StructuralOutput, summary: dict, png: bytes) -> None:
    from bridgetwin.report.html import Report, write_report

    facts, tables, figures = report_parts(summary, png)
    report = Report("Structural analysis", facts=facts, tables=tables, figures=figures,
                    data={"combinations": list(summary["combinations"])})
    write_report(report, output.report)
