"""Render a :class:`Report` as one HTML file (figures inlined as PNG) plus a JSON twin."""

from __future__ import annotations

import base64
import html
import json
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from bridgetwin.io.atomic import atomic_path


@dataclass(frozen=True)
class Table:
    """A titled table: ``rows`` are lists of cells in the order of ``columns``."""

    title: str
    columns: list[str]
    rows: list[list[Any]]
    note: str = ""


@dataclass(frozen=True)
class Figure:
    """A titled PNG picture, stored inline in the HTML."""

    title: str
    png: bytes
    caption: str = ""


@dataclass(frozen=True)
class Report:
    """Everything a run reports: facts about the input, tables, figures and raw data."""

    title: str
    facts: dict[str, Any] = field(default_factory=dict)
    tables: list[Table] = field(default_factory=list)
    figures: list[Figure] = field(default_factory=list)
    data: dict[str, Any] = field(default_factory=dict)


def _cell(value: Any) -> str:
    if isinstance(value, float):
        return f"{value:.4g}" if abs(value) < 1e4 else f"{value:,.0f}"
    if isinstance(value, bool):
        return "yes" if value else "no"
    return html.escape(str(value))


def _table_html(table: Table) -> str:
    head = "".join(f"<th>{html.escape(c)}</th>" for c in table.columns)
    body = "".join("<tr>" + "".join(f"<td>{_cell(v)}</td>" for v in row) + "</tr>" for row in table.rows)
    note = f"<p class='note'>{html.escape(table.note)}</p>" if table.note else ""
    return f"<h2>{html.escape(table.title)}</h2><table><tr>{head}</tr>{body}</table>{note}"


def _figure_html(figure: Figure) -> str:
    data = base64.b64encode(figure.png).decode()
    caption = html.escape(figure.caption)
    return (
        f"<figure><h3>{html.escape(figure.title)}</h3>"
        f"<img src='data:image/png;base64,{data}' alt='{html.escape(figure.title)}'>"
        f"<figcaption>{caption}</figcaption></figure>"
    )


STYLE = """
body{font-family:system-ui,sans-serif;margin:2em auto;max-width:1100px;color:#222}
table{border-collapse:collapse;margin:.5em 0 1.5em}td,th{border:1px solid #ccc;padding:.25em .6em;text-align:right}
th{background:#eef}td:first-child,th:first-child{text-align:left}
figure{display:inline-block;margin:.5em;vertical-align:top;max-width:520px}img{max-width:100%;border:1px solid #ddd}
.note,figcaption{color:#666;font-size:.9em}dl{display:grid;grid-template-columns:max-content auto;gap:.2em 1em}dt{font-weight:600}
"""


def render_html(report: Report) -> str:
    """The report as a self-contained HTML page."""
    facts = "".join(f"<dt>{html.escape(k)}</dt><dd>{_cell(v)}</dd>" for k, v in report.facts.items())
    parts = [
        f"<!doctype html><html><head><meta charset='utf-8'><title>{html.escape(report.title)}</title>",
        f"<style>{STYLE}</style></head><body><h1>{html.escape(report.title)}</h1>",
        f"<dl>{facts}</dl>",
        *(_table_html(t) for t in report.tables),
        "<h2>Figures</h2>" if report.figures else "",
        *(_figure_html(f) for f in report.figures),
        "</body></html>",
    ]
    return "\n".join(parts)


def report_json(report: Report) -> dict[str, Any]:
    """The report's data without the pictures' pixels (their titles stay)."""
    return {
        "title": report.title,
        "facts": report.facts,
        "tables": [asdict(t) for t in report.tables],
        "figures": [{"title": f.title, "caption": f.caption} for f in report.figures],
        "data": report.data,
    }


def write_report(report: Report, html_path: str | Path) -> tuple[Path, Path]:
    """Write ``report.html`` and ``report.json`` beside it; returns both paths."""
    html_path = Path(html_path)
    json_path = html_path.with_suffix(".json")
    with atomic_path(html_path) as tmp:
        tmp.write_text(render_html(report), encoding="utf-8")
    with atomic_path(json_path) as tmp:
        tmp.write_text(json.dumps(report_json(report), indent=2, default=str), encoding="utf-8")
    return html_path, json_path
