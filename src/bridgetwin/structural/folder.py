"""The structural stage's output folder, ``OUT/structural/``, and its readers.

``StructuralOutput`` owns the folder's layout::

    structural/analysis.json       model summary, loads, results per combination, hand check
    structural/report.html         plots along the axis and tables (report.json beside it)
    structural/bridge.ifc          the IFC 4.3 model with its Structural Analysis View and results
    structural/bridge-ifc4.ifc     the same exported to IFC4
    structural/along-axis.png      moments, shear and deflection along the axis
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path


@dataclass(frozen=True)
class StructuralOutput:
    """Paths of the structural stage's outputs in ``folder``.

    >>> output = StructuralOutput(Path("out/structural"))
    >>> output.summary.as_posix(), output.ifc4.name
    ('out/structural/analysis.json', 'bridge-ifc4.ifc')
    """

    folder: Path

    @property
    def summary(self) -> Path:
        return self.folder / "analysis.json"

    @property
    def report(self) -> Path:
        return self.folder / "report.html"

    @property
    def ifc(self) -> Path:
        return self.folder / "bridge.ifc"

    @property
    def ifc4(self) -> Path:
        return self.folder / "bridge-ifc4.ifc"

    @property
    def figure(self) -> Path:
        return self.folder / "along-axis.png"


def read_report_parts(folder: str | Path):
    """(facts, tables, figures) of the last analysis written in ``folder`` (the project
    report shows them), or None when there is none.

    >>> import tempfile
    >>> read_report_parts(tempfile.mkdtemp()) is None  # no analysis written there yet
    True
    """
    output = StructuralOutput(Path(folder))
    if not output.summary.is_file() or not output.figure.is_file():
        return None
    try:
        summary = json.loads(output.summary.read_text(encoding="utf-8"))
        return report_parts(summary, output.figure.read_bytes())
    except (OSError, ValueError, KeyError):
        return None


def report_parts(summary: dict, png: bytes):
    """Facts, tables and figures of an analysis summary, for an HTML report.

    >>> facts, tables, figures = report_parts(json.loads(output.summary.read_text()), output.figure.read_bytes())  # doctest: +SKIP
    """
    from bridgetwin.report.html import Figure, Table
    model = summary["model"]
    facts = {
        "IFC model": summary["source"],
        "axis": summary["axis"],
        "curve members / point connections": f"{model['curve_members']} / {model['point_connections']}",
        "spans [m]": ", ".join(f"{v:.2f}" for v in model["spans"]),
        "carriageway [m] / lanes": f"{model['carriageway']:.2f} / {model['lanes']}",
        "self-weight [kN]": round(summary["loads"]["self-weight"] / 1e3, 1),
        "superimposed dead load [kN]": round(summary["loads"]["superimposed"] / 1e3, 1),
        "largest |sum of reactions - load| / load": f"{summary['max_relative_error']:.2e}",
        "IFC model to results [s]": round(summary["timings"]["ifc_to_results"], 2),
    }
    dl = summary["combinations"]["DL"]
    reactions = Table(
        "Support reactions under dead load (G)",
        ["support", "node", "FZ [kN]", "FX [kN]", "FY [kN]"],
        [[r["element"], r["node"], round(r["FZ"] / 1e3, 1), round(r["FX"] / 1e3, 1), round(r["FY"] / 1e3, 1)]
         for r in dl["reactions"]],
        f"sum {dl['reaction_sum'] / 1e3:.1f} kN against a load of {dl['total_load'] / 1e3:.1f} kN",
    )
    spans = Table(
        "Mid-span moments",
        ["span", "length [m]", "G, frame [MN m]", "G, hand continuous beam [MN m]", "difference", "G + LM1 [MN m]"],
        [[s["span"], round(s["length"], 2), round(s["moment_DL"] / 1e6, 2), round(s["hand_moment_DL"] / 1e6, 2),
          f"{100 * s['hand_relative_difference']:.1f} %", round((s["moment_DL_LM1"] or 0) / 1e6, 2)] for s in summary["spans"]],
        "hand model: " + summary["hand_model"]["what"],
    )
    piers = Table(
        "Pier axial forces at the foot [kN]",
        ["pier", *summary["combinations"].keys()],
        [[pier, *(round(c["pier_axial"].get(pier, 0.0) / 1e3, 1) for c in summary["combinations"].values())]
         for pier in dl["pier_axial"]],
    )
    bearings = Table(
        "Bearings", ["bearing", "type", "stands on", "k along / across / vertical [kN/mm]"],
        [[b["element"], b["condition"], b["stands_on"], " / ".join(f"{k / 1e6:.3g}" for k in b["stiffness"])]
         for b in model["bearings"]],
    )
    figure = Figure("Deck along the axis", png, "dead load and the G + LM1 envelope; dashed: support lines")
    return facts, [spans, reactions, piers, bearings], [figure]
